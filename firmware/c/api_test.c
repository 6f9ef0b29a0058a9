/* Every entry point of twip_firmware.h called with good and bad arguments: NULL, NaN and
   infinite readings and amplitudes, codes out of range, a header of another build, use before
   init. Each status and each output is checked, and a refused call must leave the state as it
   was. Built with -fsanitize=address,undefined against the host's static library
   (tests/it/export.rs), so a read or write out of bounds is a report, not a pass.

   Each entry point's checks are in one CASE(name) block: tests/it/export.rs fails when the
   header has a prototype that no CASE names. The constants come from `twip export --format c`
   (twip_constants.h, which includes the API header). */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "twip_constants.h"

static int failures = 0;
#define CHECK(cond)                                                                 \
    do {                                                                            \
        if (!(cond)) {                                                              \
            printf("FAILED %s:%d: %s\n", __FILE__, __LINE__, #cond);                \
            failures++;                                                             \
        }                                                                           \
    } while (0)
#define CASE(name) printf("case %s\n", #name);

int main(void) {
    const double y[3] = {0.1, 0.2, 0.3}, seen[2] = {0.0, 0.0}, ex2[2] = {0.5, -0.5};
    const double nan_y[3] = {0.1, NAN, 0.3}, inf_seen[2] = {INFINITY, 0.0};
    const float y32[3] = {0.1f, 0.2f, 0.3f}, seen32[2] = {0.0f, 0.0f}, ex32v[2] = {0.5f, -0.5f};
    const float nan_y32[3] = {0.1f, NAN, 0.3f};
    double u[2] = {7.0, 7.0};
    float v[2] = {7.0f, 7.0f};

    CASE(twip_controller_init) {
        twip_controller ctl;
        twip_constants c = TWIP_CONSTANTS;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_init(NULL, &c, TWIP_ABI) == TWIP_ERROR_NULL);
        CHECK(twip_controller_init(&ctl, NULL, TWIP_ABI) == TWIP_ERROR_NULL);
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI + 1u) == TWIP_ERROR_ABI);
        c.law = 99u;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_LAW);
        c = TWIP_CONSTANTS;
        c.switching = 3u;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_SWITCHING);
        c = TWIP_CONSTANTS;
        c.k[1][4] = NAN;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_VALUE);
        c = TWIP_CONSTANTS;
        c.period = 0.0;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_VALUE);
        c = TWIP_CONSTANTS;
        c.delta = 0.0;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_VALUE);
        c.delta = -0.1;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_VALUE);
        c = TWIP_CONSTANTS;
        c.torque_limit = INFINITY;
        CHECK(twip_controller_init(&ctl, &c, TWIP_ABI) == TWIP_OK);
        /* A refused init wrote nothing: a controller never made stays unready. */
        twip_controller fresh;
        memset(&fresh, 0, sizeof fresh);
        c.law = 99u;
        CHECK(twip_controller_init(&fresh, &c, TWIP_ABI) == TWIP_ERROR_LAW);
        CHECK(twip_controller_update(&fresh, y, seen, u) == TWIP_ERROR_NOT_READY);
    }
    CASE(twip_controller_start) {
        twip_controller ctl;
        memset(&ctl, 0, sizeof ctl);
        CHECK(twip_controller_start(&ctl, y) == TWIP_ERROR_NOT_READY);
        CHECK(twip_controller_init(&ctl, &TWIP_CONSTANTS, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_start(NULL, y) == TWIP_ERROR_NULL);
        CHECK(twip_controller_start(&ctl, NULL) == TWIP_ERROR_NULL);
        CHECK(twip_controller_start(&ctl, nan_y) == TWIP_ERROR_VALUE);
        CHECK(twip_controller_start(&ctl, y) == TWIP_OK);
    }
    CASE(twip_controller_reset) {
        twip_controller a, b;
        CHECK(twip_controller_reset(NULL) == TWIP_ERROR_NULL);
        memset(&a, 0, sizeof a);
        CHECK(twip_controller_reset(&a) == TWIP_ERROR_NOT_READY);
        CHECK(twip_controller_init(&a, &TWIP_CONSTANTS, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_init(&b, &TWIP_CONSTANTS, TWIP_ABI) == TWIP_OK);
        double ua[2], ub[2];
        for (int k = 0; k < 5; k++) CHECK(twip_controller_update(&a, y, seen, ua) == TWIP_OK);
        CHECK(twip_controller_reset(&a) == TWIP_OK);
        /* Reset, it is a fresh controller again. */
        CHECK(twip_controller_update(&a, y, seen, ua) == TWIP_OK);
        CHECK(twip_controller_update(&b, y, seen, ub) == TWIP_OK);
        CHECK(ua[0] == ub[0] && ua[1] == ub[1]);
    }
    CASE(twip_controller_update) {
        twip_controller a, b;
        CHECK(twip_controller_init(&a, &TWIP_CONSTANTS, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_init(&b, &TWIP_CONSTANTS, TWIP_ABI) == TWIP_OK);
        double ua[2] = {7.0, 7.0}, ub[2];
        CHECK(twip_controller_update(NULL, y, seen, ua) == TWIP_ERROR_NULL);
        CHECK(twip_controller_update(&a, NULL, seen, ua) == TWIP_ERROR_NULL);
        CHECK(twip_controller_update(&a, y, NULL, ua) == TWIP_ERROR_NULL);
        CHECK(twip_controller_update(&a, y, seen, NULL) == TWIP_ERROR_NULL);
        /* A NaN reading and an infinite disturbance are refused, the state untouched. */
        CHECK(twip_controller_update(&a, nan_y, seen, ua) == TWIP_ERROR_VALUE);
        CHECK(twip_controller_update(&a, y, inf_seen, ua) == TWIP_ERROR_VALUE);
        CHECK(ua[0] == 7.0 && ua[1] == 7.0);
        for (int k = 0; k < 20; k++) {
            CHECK(twip_controller_update(&a, y, seen, ua) == TWIP_OK);
            CHECK(twip_controller_update(&a, nan_y, seen, u) == TWIP_ERROR_VALUE);
            CHECK(twip_controller_update(&b, y, seen, ub) == TWIP_OK);
            CHECK(ua[0] == ub[0] && ua[1] == ub[1] && isfinite(ua[0]) && isfinite(ua[1]));
        }
    }
    CASE(twip_controller_update_with) {
        twip_controller a, b;
        CHECK(twip_controller_init(&a, &TWIP_CONSTANTS, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_init(&b, &TWIP_CONSTANTS, TWIP_ABI) == TWIP_OK);
        double ua[2], ub[2];
        /* Readings near upright, so that no command reaches the torque limit. */
        const double small[3] = {1e-3, 1e-3, 1e-3};
        const double zero[2] = {0.0, 0.0}, bad[2] = {NAN, 0.0};
        CHECK(twip_controller_update_with(&a, y, seen, NULL, ua) == TWIP_ERROR_NULL);
        CHECK(twip_controller_update_with(&a, y, seen, bad, ua) == TWIP_ERROR_VALUE);
        CHECK(twip_controller_update_with(NULL, y, seen, zero, ua) == TWIP_ERROR_NULL);
        /* A zero excitation is an update; another moves the command. */
        CHECK(twip_controller_update_with(&a, small, seen, zero, ua) == TWIP_OK);
        CHECK(twip_controller_update(&b, small, seen, ub) == TWIP_OK);
        CHECK(ua[0] == ub[0] && ua[1] == ub[1]);
        CHECK(twip_controller_update_with(&a, small, seen, ex2, ua) == TWIP_OK);
        CHECK(twip_controller_update(&b, small, seen, ub) == TWIP_OK);
        CHECK(fabs(ua[0] - ub[0] - ex2[0]) < 1e-9 && fabs(ua[1] - ub[1] - ex2[1]) < 1e-9);
    }
    CASE(twip_controller_f32_init) {
        twip_controller_f32 ctl;
        twip_constants_f32 c = TWIP_CONSTANTS_F32;
        CHECK(twip_controller_f32_init(&ctl, &c, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_f32_init(NULL, &c, TWIP_ABI) == TWIP_ERROR_NULL);
        CHECK(twip_controller_f32_init(&ctl, NULL, TWIP_ABI) == TWIP_ERROR_NULL);
        CHECK(twip_controller_f32_init(&ctl, &c, 0u) == TWIP_ERROR_ABI);
        c.law = 5u;
        CHECK(twip_controller_f32_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_LAW);
        c = TWIP_CONSTANTS_F32;
        c.mu = NAN;
        CHECK(twip_controller_f32_init(&ctl, &c, TWIP_ABI) == TWIP_ERROR_VALUE);
    }
    CASE(twip_controller_f32_start) {
        twip_controller_f32 ctl;
        memset(&ctl, 0, sizeof ctl);
        CHECK(twip_controller_f32_start(&ctl, y32) == TWIP_ERROR_NOT_READY);
        CHECK(twip_controller_f32_init(&ctl, &TWIP_CONSTANTS_F32, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_f32_start(&ctl, NULL) == TWIP_ERROR_NULL);
        CHECK(twip_controller_f32_start(&ctl, nan_y32) == TWIP_ERROR_VALUE);
        CHECK(twip_controller_f32_start(&ctl, y32) == TWIP_OK);
    }
    CASE(twip_controller_f32_reset) {
        twip_controller_f32 ctl;
        CHECK(twip_controller_f32_reset(NULL) == TWIP_ERROR_NULL);
        CHECK(twip_controller_f32_init(&ctl, &TWIP_CONSTANTS_F32, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_f32_reset(&ctl) == TWIP_OK);
    }
    CASE(twip_controller_f32_update) {
        twip_controller_f32 ctl;
        CHECK(twip_controller_f32_init(&ctl, &TWIP_CONSTANTS_F32, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_f32_update(&ctl, nan_y32, seen32, v) == TWIP_ERROR_VALUE);
        CHECK(v[0] == 7.0f && v[1] == 7.0f);
        CHECK(twip_controller_f32_update(&ctl, y32, seen32, NULL) == TWIP_ERROR_NULL);
        CHECK(twip_controller_f32_update(&ctl, y32, seen32, v) == TWIP_OK);
        CHECK(isfinite(v[0]) && isfinite(v[1]));
    }
    CASE(twip_controller_f32_update_with) {
        twip_controller_f32 ctl;
        float w[2];
        CHECK(twip_controller_f32_init(&ctl, &TWIP_CONSTANTS_F32, TWIP_ABI) == TWIP_OK);
        CHECK(twip_controller_f32_update_with(&ctl, y32, seen32, NULL, w) == TWIP_ERROR_NULL);
        CHECK(twip_controller_f32_update_with(&ctl, y32, seen32, ex32v, w) == TWIP_OK);
        CHECK(isfinite(w[0]) && isfinite(w[1]));
    }
    CASE(twip_excitation_init) {
        twip_excitation ex;
        twip_excitation_spec spec = {1.0, 0.5, 25, 5};
        CHECK(twip_excitation_init(&ex, &spec, TWIP_ABI) == TWIP_OK);
        CHECK(twip_excitation_init(NULL, &spec, TWIP_ABI) == TWIP_ERROR_NULL);
        CHECK(twip_excitation_init(&ex, NULL, TWIP_ABI) == TWIP_ERROR_NULL);
        CHECK(twip_excitation_init(&ex, &spec, TWIP_ABI ^ 1u) == TWIP_ERROR_ABI);
        twip_excitation_spec bad = spec;
        bad.sum = NAN;
        CHECK(twip_excitation_init(&ex, &bad, TWIP_ABI) == TWIP_ERROR_VALUE);
        bad = spec;
        bad.difference = -INFINITY;
        CHECK(twip_excitation_init(&ex, &bad, TWIP_ABI) == TWIP_ERROR_VALUE);
        bad = spec;
        bad.sum = -1.0;
        CHECK(twip_excitation_init(&ex, &bad, TWIP_ABI) == TWIP_ERROR_VALUE);
        bad = spec;
        bad.hold_ticks = 0;
        CHECK(twip_excitation_init(&ex, &bad, TWIP_ABI) == TWIP_ERROR_VALUE);
    }
    CASE(twip_excitation_next) {
        twip_excitation ex;
        memset(&ex, 0, sizeof ex);
        CHECK(twip_excitation_next(&ex, u) == TWIP_ERROR_NOT_READY);
        CHECK(twip_excitation_next(NULL, u) == TWIP_ERROR_NULL);
        twip_excitation_spec spec = {1.0, 0.5, 2, 5};
        CHECK(twip_excitation_init(&ex, &spec, TWIP_ABI) == TWIP_OK);
        CHECK(twip_excitation_next(&ex, NULL) == TWIP_ERROR_NULL);
        CHECK(twip_excitation_next(&ex, u) == TWIP_OK);
        /* [s + d, s - d] with |s| = 1, |d| = 0.5. */
        CHECK(fabs(u[0] + u[1]) == 2.0 && fabs(u[0] - u[1]) == 1.0);
    }
    CASE(twip_excitation_reset) {
        twip_excitation ex;
        twip_excitation_spec spec = {1.0, 0.5, 1, 9};
        double first[2], again[2];
        CHECK(twip_excitation_reset(NULL) == TWIP_ERROR_NULL);
        CHECK(twip_excitation_init(&ex, &spec, TWIP_ABI) == TWIP_OK);
        CHECK(twip_excitation_next(&ex, first) == TWIP_OK);
        for (int k = 0; k < 10; k++) CHECK(twip_excitation_next(&ex, u) == TWIP_OK);
        CHECK(twip_excitation_reset(&ex) == TWIP_OK);
        CHECK(twip_excitation_next(&ex, again) == TWIP_OK);
        CHECK(first[0] == again[0] && first[1] == again[1]);
    }
    CASE(twip_excitation_f32_init) {
        twip_excitation_f32 ex;
        twip_excitation_spec_f32 spec = {1.0f, 0.5f, 25, 5};
        CHECK(twip_excitation_f32_init(&ex, &spec, TWIP_ABI) == TWIP_OK);
        CHECK(twip_excitation_f32_init(&ex, NULL, TWIP_ABI) == TWIP_ERROR_NULL);
        spec.sum = INFINITY;
        CHECK(twip_excitation_f32_init(&ex, &spec, TWIP_ABI) == TWIP_ERROR_VALUE);
    }
    CASE(twip_excitation_f32_next) {
        twip_excitation_f32 ex;
        twip_excitation_spec_f32 spec = {1.0f, 0.5f, 25, 5};
        CHECK(twip_excitation_f32_init(&ex, &spec, TWIP_ABI) == TWIP_OK);
        CHECK(twip_excitation_f32_next(&ex, NULL) == TWIP_ERROR_NULL);
        CHECK(twip_excitation_f32_next(&ex, v) == TWIP_OK);
        CHECK(fabsf(v[0] + v[1]) == 2.0f);
    }
    CASE(twip_excitation_f32_reset) {
        twip_excitation_f32 ex;
        memset(&ex, 0, sizeof ex);
        CHECK(twip_excitation_f32_reset(&ex) == TWIP_ERROR_NOT_READY);
        twip_excitation_spec_f32 spec = {1.0f, 0.5f, 25, 5};
        CHECK(twip_excitation_f32_init(&ex, &spec, TWIP_ABI) == TWIP_OK);
        CHECK(twip_excitation_f32_reset(&ex) == TWIP_OK);
    }
    printf("%s: %d failures\n", failures ? "FAILED" : "passed", failures);
    return failures ? 1 : 0;
}
