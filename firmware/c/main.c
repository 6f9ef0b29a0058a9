/* The f32 law from C: twip_controller_f32_init (its status checked), then an update per
   period on the readings y = (x1, x3, x5); the first update starts the law. It prints each
   command's bits, so that run.sh can compare the Cortex-M4F's with the host's. */
#include <stdint.h>
#include <string.h>
#include "twip_constants.h"
void semihost_puts(const char *s);
static void hex(char *out, uint32_t v) {
    for (int i = 7; i >= 0; i--) { out[i] = "0123456789abcdef"[v & 15]; v >>= 4; }
}
int main(void) {
    static twip_controller_f32 ctl;
    if (twip_controller_f32_init(&ctl, &TWIP_CONSTANTS_F32, TWIP_ABI) != TWIP_OK) return 1;
    char line[19] = {0};
    for (int k = 0; k < 1000; k++) {
        float a = 1.0f - (float)k / 1000.0f;
        float y[3] = {0.1f * a, 0.2f * a * a - 0.05f, 0.3f * a * a * a}, seen[2] = {0.0f, 0.0f}, u[2];
        if (twip_controller_f32_update(&ctl, y, seen, u) != TWIP_OK) return 2;
        uint32_t b[2]; memcpy(b, u, 8);
        hex(line, b[0]); line[8] = ' '; hex(line + 9, b[1]); line[17] = '\n';
        semihost_puts(line);
    }
    return 0;
}
