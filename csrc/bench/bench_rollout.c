/* The region-of-attraction workload of `twr bench` through one batch kernel, for counting
 * instructions with callgrind (and quick timings): the paper's robot and LFB law, n
 * members on the grid theta in [-85, 85] deg x theta' in [-2, 2] rad/s, dt = 1 ms; a kernel
 * name ending in "-reaction" runs the reaction plant with its own LFB law instead (the gains
 * of twr.controllers.lfb_reaction.design_lfb_reaction(paper, 89 deg), as in the vectors).
 * Usage: bench_rollout exact|fast|scalar[-reaction] [n] [steps] [states]. Prints "kernel
 * state_steps_per_s", and with a fourth argument also each member's status and final state
 * (one line a member, 17 significant digits). */
#define _POSIX_C_SOURCE 200112L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "twr/twr.h"
#include "twr/twr_reaction.h"

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
    const char *kernel = argc > 1 ? argv[1] : "fast";
    long n = argc > 2 ? atol(argv[2]) : 1000, steps = argc > 3 ? atol(argv[3]) : 10000, i;
    long n_rate, n_theta;
    twr_params p;
    twr_lfb lfb;
    twr_controller c;
    twr_lfb_gains g = {205.50905538585954, 61.031585221225896, 1.0, 0.29618353426345456};
    twr_lfb_gains gr = {1.1887113881785962, 0.4020236757781213, 1.0, 0.08469068549318359};
    twr_lfb_reaction lfbr;
    char name[32];
    const char *dash = strchr(kernel, '-');
    int reaction = dash != NULL && !strcmp(dash, "-reaction");
    twr_rollout_config cfg = {(twr_real)1e-3, 0, 0, 0, 0, 0, (twr_real)1.5707963267948966, TWR_PLANT_PAPER};
    twr_real *x0, *fin;
    int *status, err;
    long *end;
    double t0, t1;
    if (n < 1 || steps < 1) return 2;
    cfg.n_steps = cfg.record_every = steps;
    twr_params_init(&p, 43.0, 2.8, 0.09, 1.3, 0.19, 0.2, 9.81);
    twr_lfb_init(&lfb, &p, &g, TWR_LFB_CORRECTED, (twr_real)1e-3);
    twr_controller_lfb(&c, &lfb);
    if (reaction) {
        if (twr_lfb_reaction_init(&lfbr, &p, &gr, (twr_real)1e-3) != TWR_OK) return 2;
        twr_controller_lfb_reaction(&c, &lfbr);
        cfg.plant = TWR_PLANT_REACTION;
    }
    if (strlen(kernel) >= sizeof name) return 2;
    strcpy(name, kernel);
    if (dash) name[dash - kernel] = 0;
    x0 = calloc((size_t)n * 4, sizeof *x0);
    fin = calloc((size_t)n * 4, sizeof *fin);
    status = calloc((size_t)n, sizeof *status);
    end = calloc((size_t)n, sizeof *end);
    if (!x0 || !fin || !status || !end) return 2;
    n_rate = (long)sqrt((double)n / 4.0);
    n_rate = n_rate < 1 ? 1 : n_rate;
    n_theta = (n + n_rate - 1) / n_rate;
    for (i = 0; i < n; i++) {
        long a = i % n_theta, b = i / n_theta;
        x0[i * 4 + 2] = (twr_real)((-85.0 + 170.0 * (double)a / (double)(n_theta > 1 ? n_theta - 1 : 1)) *
                                   3.141592653589793 / 180.0);
        x0[i * 4 + 3] = (twr_real)(n_rate > 1 ? -2.0 + 4.0 * (double)b / (double)(n_rate - 1) : -2.0);
    }
    {
        twr_rollout_output out = {NULL, NULL, NULL, status, end, fin, NULL, NULL};
        t0 = now();
        if (!strcmp(name, "exact")) err = twr_rollout(&p, &c, &cfg, (size_t)n, x0, &out);
        else if (!strcmp(name, "fast")) err = twr_rollout_fast(&p, &c, &cfg, (size_t)n, x0, &out);
        else if (!strcmp(name, "scalar")) err = twr_rollout_scalar(&p, &c, &cfg, (size_t)n, x0, &out);
        else return 2;
        t1 = now();
    }
    printf("%s %.6g\n", kernel, (double)n * (double)steps / (t1 - t0));
    for (i = 0; argc > 4 && i < n; i++)
        printf("%d %.17g %.17g %.17g %.17g\n", status[i], (double)fin[i * 4],
               (double)fin[i * 4 + 1], (double)fin[i * 4 + 2], (double)fin[i * 4 + 3]);
    free(x0);
    free(fin);
    free(status);
    free(end);
    return err != TWR_OK;
}
