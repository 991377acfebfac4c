/* The sampled loop with the hardware through one of its two kernels, for counting
 * instructions with callgrind (and quick timings): the hobby robot with the Kalman filter and
 * its motors, as the first block of tests/vectors/sensed_rollout.txt with a Kalman filter and
 * a motor sets them (robot, law, control period, instruments, filter design, motor; Python
 * writes that file), on the plant given, n members from pitch -20 to 20 deg, the block's
 * random numbers reused member after member, step metrics accumulated (as the Python engine
 * asks for them). Usage: bench_sensed VECTORS lanes|scalar [n] [steps] [plant 0|1] [states].
 * Prints "kernel member_steps_per_s", and with a sixth argument also each member's status and
 * final state (one line a member, 17 significant digits). */
#define _POSIX_C_SOURCE 200112L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "twr/twr_sensed.h"

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The settings of one block of sensed_rollout.txt (its records "key v1 v2 ..."). */
typedef struct block {
    double robot[7], lfb[6], config[7], sensed[5], motor[7], kal[5][25], kalr;
    double *draws;
    long n_draws;
    int has_motor, has_lfb;
} block;

/* Read the first block with a Kalman filter (sensed record: estimator 2) and a motor. */
static int read_block(const char *path, block *b) {
    static char line[8192];
    FILE *f = fopen(path, "r");
    int found = 0;
    long cap = 0;
    if (!f) return 0;
    memset(b, 0, sizeof *b);
    while (fgets(line, sizeof line, f)) {
        char *p = line, *key = strtok(p, " \n");
        double v[32];
        int n = 0;
        char *tok;
        if (!key || key[0] == '#') continue;
        while (n < 32 && (tok = strtok(NULL, " \n"))) v[n++] = strtod(tok, NULL);
        if (!strcmp(key, "robot")) {
            if (found) break; /* the block is complete */
            free(b->draws);
            memset(b, 0, sizeof *b);
            cap = 0;
            memcpy(b->robot, v, sizeof b->robot);
        } else if (!strcmp(key, "lfb")) {
            memcpy(b->lfb, v, sizeof b->lfb), b->has_lfb = 1;
        } else if (!strcmp(key, "config")) {
            memcpy(b->config, v, sizeof b->config);
        } else if (!strcmp(key, "sensed")) {
            memcpy(b->sensed, v, sizeof b->sensed);
        } else if (!strcmp(key, "motor")) {
            memcpy(b->motor, v, sizeof b->motor), b->has_motor = 1;
        } else if (!strcmp(key, "kalr")) {
            b->kalr = v[0];
        } else if (!strncmp(key, "kal", 3) && strchr("ABCDK", key[3])) {
            memcpy(b->kal[strchr("ABCDK", key[3]) - "ABCDK"], v, (size_t)n * sizeof v[0]);
        } else if (!strcmp(key, "draw")) {
            if (b->n_draws + 4 > cap) {
                cap = 2 * cap + 64;
                b->draws = realloc(b->draws, (size_t)cap * sizeof *b->draws);
                if (!b->draws) return 0;
            }
            memcpy(b->draws + b->n_draws, v, 4 * sizeof v[0]);
            b->n_draws += 4;
        } else if (!strcmp(key, "case")) {
            found = b->sensed[2] == TWR_ESTIMATOR_KALMAN && b->has_motor && b->has_lfb;
        }
    }
    fclose(f);
    return found && b->n_draws > 0;
}

int main(int argc, char **argv) {
    const char *kernel = argc > 2 ? argv[2] : "lanes";
    long n = argc > 3 ? atol(argv[3]) : 64, steps = argc > 4 ? atol(argv[4]) : 10000, i, j;
    int plant = argc > 5 ? atoi(argv[5]) : 1, q, err;
    block b;
    twr_params p;
    twr_lfb lfb;
    twr_lfb_gains g;
    twr_controller c;
    twr_rollout_config cfg;
    twr_sensed ss;
    twr_motor m;
    twr_real *x0, *fin, *draws, *metrics;
    int *status;
    long *end, n_samples;
    double t0, t1;
    if (argc < 2 || n < 1 || steps < 1 || !read_block(argv[1], &b)) return 2;
    twr_params_init(&p, b.robot[0], b.robot[1], b.robot[2], b.robot[3], b.robot[4], b.robot[5],
                    b.robot[6]);
    g.k1 = b.lfb[0], g.kd = b.lfb[1], g.kv = b.lfb[2], g.kw = b.lfb[3];
    if (twr_lfb_init(&lfb, &p, &g, (twr_lfb_variant)(int)b.lfb[4], b.lfb[5]) != TWR_OK) return 2;
    twr_controller_lfb(&c, &lfb);
    memset(&cfg, 0, sizeof cfg);
    cfg.dt = b.config[0], cfg.n_steps = steps, cfg.speed_ref = b.config[2];
    cfg.torque_limit = b.config[3], cfg.hold_steps = (long)b.config[4];
    cfg.record_every = steps, cfg.fall_angle = b.config[6];
    cfg.plant = plant ? TWR_PLANT_REACTION : TWR_PLANT_PAPER;
    memset(&ss, 0, sizeof ss);
    n_samples = steps / cfg.hold_steps + 1;
    ss.n_samples = n_samples;
    ss.estimator = TWR_ESTIMATOR_KALMAN;
    ss.instruments.accel_height = b.sensed[3], ss.instruments.encoder_step = b.sensed[4];
    for (q = 0; q < 25; q++) ss.kalman.A[q / 5][q % 5] = b.kal[0][q];
    for (q = 0; q < 5; q++) ss.kalman.B[q] = b.kal[1][q];
    for (q = 0; q < 15; q++) ss.kalman.C[q / 5][q % 5] = b.kal[2][q];
    for (q = 0; q < 3; q++) ss.kalman.D[q] = b.kal[3][q];
    for (q = 0; q < 15; q++) ss.kalman.K[q / 3][q % 3] = b.kal[4][q];
    ss.kalman.radius = b.kalr;
    m.torque_per_amp = b.motor[0], m.emf_per_speed = b.motor[1], m.resistance = b.motor[2];
    m.current_limit = b.motor[3], m.supply_voltage = b.motor[4];
    m.inductive = (int)b.motor[5], m.decay = b.motor[6];
    ss.motor = &m;
    x0 = calloc((size_t)n * 4, sizeof *x0);
    fin = calloc((size_t)n * 4, sizeof *fin);
    draws = malloc((size_t)n * (size_t)n_samples * 4 * sizeof *draws);
    metrics = malloc((size_t)n * TWR_N_METRICS * sizeof *metrics);
    status = calloc((size_t)n, sizeof *status);
    end = calloc((size_t)n, sizeof *end);
    if (!x0 || !fin || !draws || !metrics || !status || !end) return 2;
    for (i = 0; i < n; i++) {
        x0[i * 4 + 2] = (twr_real)((-20.0 + 40.0 * (double)i / (double)(n > 1 ? n - 1 : 1)) *
                                   3.141592653589793 / 180.0);
        for (j = 0; j < n_samples * 4; j++)
            draws[(size_t)i * (size_t)n_samples * 4 + (size_t)j] =
                (twr_real)b.draws[((size_t)i * (size_t)n_samples * 4 + (size_t)j) %
                                  (size_t)b.n_draws];
    }
    ss.draws = draws;
    {
        twr_rollout_output out = {NULL, NULL, NULL, status, end, fin, metrics, NULL};
        t0 = now();
        if (!strcmp(kernel, "lanes")) err = twr_rollout_sensed(&p, &c, &cfg, &ss, (size_t)n, x0, &out);
        else if (!strcmp(kernel, "scalar"))
            err = twr_rollout_sensed_scalar(&p, &c, &cfg, &ss, (size_t)n, x0, &out);
        else return 2;
        t1 = now();
    }
    printf("%s %.6g\n", kernel, (double)n * (double)steps / (t1 - t0));
    for (i = 0; argc > 6 && i < n; i++)
        printf("%d %.17g %.17g %.17g %.17g\n", status[i], (double)fin[i * 4],
               (double)fin[i * 4 + 1], (double)fin[i * 4 + 2], (double)fin[i * 4 + 3]);
    free(x0), free(fin), free(draws), free(metrics), free(status), free(end), free(b.draws);
    return err != TWR_OK;
}
