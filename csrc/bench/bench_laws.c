/* ns per call of the LFB and LQR laws (and of the dynamics), in the build's precision.
 * Usage: bench_laws [calls]. Prints "name ns_per_call" lines. */
#define _POSIX_C_SOURCE 200112L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "twr/twr.h"

#define NS 1024

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
    long calls = argc > 1 ? atol(argv[1]) : 20000000L, i;
    static twr_real s[NS][4];
    twr_params p;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_lfb_gains g = {205.50905538585954, 61.031585221225896, 1.0, 0.29618353426345456};
    twr_real K[3] = {-10.0, -400.0, -60.0}, torque, d[4];
    volatile twr_real sink = 0;
    double t0, t1, t2, t3;
    twr_params_init(&p, 43.0, 2.8, 0.09, 1.3, 0.19, 0.2, 9.81);
    twr_lfb_init(&lfb, &p, &g, TWR_LFB_CORRECTED, (twr_real)1e-3);
    twr_lqr_init(&lqr, K, 0);
    for (i = 0; i < NS; i++) {
        s[i][0] = 0;
        s[i][1] = (twr_real)(0.001 * (double)(i % 17));
        s[i][2] = (twr_real)(-1.4 + 2.8 * (double)i / NS);
        s[i][3] = (twr_real)(0.01 * (double)(i % 13) - 0.06);
    }
    t0 = now();
    for (i = 0; i < calls; i++) {
        twr_lfb_control(&lfb, s[i % NS], 0, &torque);
        sink += torque;
    }
    t1 = now();
    for (i = 0; i < calls; i++) {
        twr_lqr_control(&lqr, s[i % NS], 0, &torque);
        sink += torque;
    }
    t2 = now();
    for (i = 0; i < calls; i++) {
        twr_dynamics(&p, s[i % NS], (twr_real)1.0, d);
        sink += d[1];
    }
    t3 = now();
    printf("lfb %.3f\nlqr %.3f\ndynamics %.3f\n", 1e9 * (t1 - t0) / (double)calls,
           1e9 * (t2 - t1) / (double)calls, 1e9 * (t3 - t2) / (double)calls);
    return sink == 12345.0;
}
