/* The regulation closed loop in plain C: twip's speed yardstick, written for this project.
 *
 * The loop state is X = (x, q, z): the plant (6), the reduced-order observer (3, Eq. 63) and
 * the ISMC integral (2, Eq. 48). At every RK4 stage the controller is evaluated on that
 * stage's state:
 *
 *   y = (x1, x3, x5),   xh = FY*y + F1*q                          (Eq. 65)
 *   uc = -K*xh,  s = G*xh + z,  z' = -(GA*xh + GB*uc)              (Eqs. 45-48)
 *   (the three maps from (y, q) are folded into one 6x6 product at start, as a C engineer
 *   would: xh itself is never formed)
 *   u = uc - GB_INV*(MU*s/(|s| + DELTA) + KS*s)                    (Eqs. 50-52, boundary layer)
 *   x' = f(x, u) (Eqs. 1-14),   q' = AQ*q + BQ*u + LQ*y
 *
 * The numbers come from twip_loop.h, written by `cargo run --release --example c_anchor`;
 * this file holds the equations. Build: gcc -O3 -I DIR loop.c -lm (DIR holding the header).
 *
 *   ./loop check          steps to t = 10 s and prints the largest |X - twip's X|; exits 1
 *                         above 1e-12, or above 1e-9 of the largest state
 *   ./loop seg N          N steps, restarting from x0 every 10 s; prints ns/iter
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "twip_loop.h"

enum { NX = 11 };

/* The accelerations (x2', x4', x6') of Eqs. (2), (4), (6) for torques (tl, tr). */
static void accelerations(const double *x, double tl, double tr, double *a) {
    const double s = sin(x[2]), c = cos(x[2]);
    const double s2 = s * s, w = x[3], r = x[5], r2 = r * r;
    const double eta1 = P[1] + P[2] * s2, eta2 = P[3] + P[4] * s2;
    const double sum = tl + tr, diff = tl - tr;
    const double a2 = s * (P[5] * c + P[6] * w * w + P[7] * r2 + P[8] * c * c * r2);
    const double a4 = s * (P[9] + P[10] * w * w * c + P[11] * c * r2);
    const double a6 = s * (P[12] * w * r * c + P[13] * x[1] * r);
    a[0] = (a2 + (P[14] * c + P[15]) * sum) / eta1;
    a[1] = (a4 + B4_FACTOR * (P[16] * c + P[17]) * sum) / eta1;
    a[2] = (a6 + P[18] * diff) / eta2;
}

/* The controller's maps from (y, q), folded once at start (xh never needs forming):
 * uc = UY*y + UQ*q, s - z = SY*y + SQ*q, z' = ZY*y + ZQ*q. */
static double UY[6], UQ[6], SY[6], SQ[6], ZY[6], ZQ[6];

static void fold(void) {
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 3; j++) {
            double uy = 0, uq = 0, sy = 0, sq = 0, ay = 0, aq = 0;
            for (int m = 0; m < 6; m++) {
                uy -= K[6 * i + m] * FY[3 * m + j];
                uq -= K[6 * i + m] * F1[3 * m + j];
                sy += G[6 * i + m] * FY[3 * m + j];
                sq += G[6 * i + m] * F1[3 * m + j];
                ay += GA[6 * i + m] * FY[3 * m + j];
                aq += GA[6 * i + m] * F1[3 * m + j];
            }
            UY[3 * i + j] = uy;
            UQ[3 * i + j] = uq;
            SY[3 * i + j] = sy;
            SQ[3 * i + j] = sq;
            ZY[3 * i + j] = -ay;
            ZQ[3 * i + j] = -aq;
        }
    /* z' = -(GA*xh + GB*uc): add -GB times the uc maps. */
    double gy[6], gq[6];
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 3; j++) {
            gy[3 * i + j] = GB[2 * i] * UY[j] + GB[2 * i + 1] * UY[3 + j];
            gq[3 * i + j] = GB[2 * i] * UQ[j] + GB[2 * i + 1] * UQ[3 + j];
        }
    for (int i = 0; i < 6; i++) {
        ZY[i] -= gy[i];
        ZQ[i] -= gq[i];
    }
}

/* X' at X. */
static void deriv(const double *X, double *dX) {
    const double *x = X, *q = X + 6, *z = X + 9;
    const double y[3] = {x[0], x[2], x[4]};
    double uc[2], s[2], u[2], a[3];
    for (int i = 0; i < 2; i++) {
        double vu = 0.0, vs = z[i], vz = 0.0;
        for (int j = 0; j < 3; j++) {
            vu += UY[3 * i + j] * y[j] + UQ[3 * i + j] * q[j];
            vs += SY[3 * i + j] * y[j] + SQ[3 * i + j] * q[j];
            vz += ZY[3 * i + j] * y[j] + ZQ[3 * i + j] * q[j];
        }
        uc[i] = vu;
        s[i] = vs;
        dX[9 + i] = vz;
    }
    for (int i = 0; i < 2; i++) {
        double v = 0.0;
        for (int j = 0; j < 2; j++)
            v += GB_INV[2 * i + j] * (MU * s[j] / (fabs(s[j]) + DELTA) + KS * s[j]);
        u[i] = uc[i] - v;
    }
    accelerations(x, u[0], u[1], a);
    dX[0] = x[1];
    dX[1] = a[0];
    dX[2] = x[3];
    dX[3] = a[1];
    dX[4] = x[5];
    dX[5] = a[2];
    for (int i = 0; i < 3; i++) {
        double v = 0.0;
        for (int j = 0; j < 3; j++) v += AQ[3 * i + j] * q[j] + LQ[3 * i + j] * y[j];
        for (int j = 0; j < 2; j++) v += BQ[2 * i + j] * u[j];
        dX[6 + i] = v;
    }
}

/* One classical RK4 step of DT. */
static void step(double *X) {
    double k1[NX], k2[NX], k3[NX], k4[NX], w[NX];
    deriv(X, k1);
    for (int i = 0; i < NX; i++) w[i] = X[i] + 0.5 * DT * k1[i];
    deriv(w, k2);
    for (int i = 0; i < NX; i++) w[i] = X[i] + 0.5 * DT * k2[i];
    deriv(w, k3);
    for (int i = 0; i < NX; i++) w[i] = X[i] + DT * k3[i];
    deriv(w, k4);
    for (int i = 0; i < NX; i++) X[i] += DT / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* X(0): x0, q(0) = -L1*y0 (unknown rates), z(0) = -G*xh(0) so that s(0) = 0. */
static void start(double *X) {
    const double y[3] = {X0[0], X0[2], X0[4]};
    double xh[6];
    memcpy(X, X0, 6 * sizeof(double));
    for (int i = 0; i < 3; i++) {
        X[6 + i] = 0.0;
        for (int j = 0; j < 3; j++) X[6 + i] -= L1[3 * i + j] * y[j];
    }
    for (int i = 0; i < 6; i++) {
        xh[i] = 0.0;
        for (int j = 0; j < 3; j++) xh[i] += FY[3 * i + j] * y[j] + F1[3 * i + j] * X[6 + j];
    }
    for (int i = 0; i < 2; i++) {
        X[9 + i] = 0.0;
        for (int j = 0; j < 6; j++) X[9 + i] -= G[6 * i + j] * xh[j];
    }
}

int main(int argc, char **argv) {
    double X[NX];
    fold();
    if (argc >= 2 && strcmp(argv[1], "check") == 0) {
        start(X);
        for (int k = 0; k < STEPS_TO_REF; k++) step(X);
        double worst = 0.0, scale = 0.0;
        for (int i = 0; i < NX; i++) {
            const double d = fabs(X[i] - TWIP_REF[i]);
            if (d > worst || d != d) worst = d;
            if (fabs(TWIP_REF[i]) > scale) scale = fabs(TWIP_REF[i]);
        }
        /* The state has decayed to ~1e-5 by then: the gap is judged against that too. */
        const double rel = worst / scale;
        printf("t = 10 s: largest |X_C - X_twip| over the 11 loop states = %.3e, %.3e of the "
               "largest state = %.3e\n", worst, rel, scale);
        return worst <= 1e-12 && rel <= 1e-9 ? 0 : 1;
    }
    if (argc >= 3 && strcmp(argv[1], "seg") == 0) {
        const long n = atol(argv[2]);
        struct timespec a, b;
        double sink = 0.0;
        start(X);
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (long k = 0; k < n; k++) {
            if (k % STEPS_TO_REF == 0) {
                sink += X[0];
                start(X);
            }
            step(X);
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        const double ns = (b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec);
        printf("%ld steps (check %g): %.1f ns/iter\n", n, sink + X[0], ns / n);
        return 0;
    }
    fprintf(stderr, "usage: %s check | seg N\n", argv[0]);
    return 2;
}
