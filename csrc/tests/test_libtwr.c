/*
 * Tests of libtwr: the shared vectors of tests/vectors (written by tools/gen_vectors.py
 * from the Python reference), the precision of the build, the batch kernel against the
 * plain scalar loop and the threaded driver, error codes, and a randomised property test
 * that feeds the laws arbitrary doubles (NaN, +-inf, huge, subnormal).
 *
 * Usage: test_libtwr VECTOR_DIR TOL MAX_COND GROWTH FAST SINCOS
 *   TOL       relative tolerance against Python (scaled by max(1, cond) of each case)
 *   MAX_COND  cases whose condition estimate exceeds this are checked in double only
 *   GROWTH    factor on TOL for the final states of the rollout vectors
 *   FAST      relative tolerance of the fast kernel's final states (double build)
 *   SINCOS    max abs error of the float build's own sin/cos
 * Compile with -DTWR_EXPECT_BITS=64 (or 32 with -DTWR_USE_FLOAT).
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "twr/twr.h"
/* the internal sin/cos, to measure its error */
#include "../src/twr_internal.h"
#include "twr/twr_reaction.h"
#include "twr/twr_sensed.h"

#ifndef TWR_EXPECT_BITS
#error "compile with -DTWR_EXPECT_BITS=64 or 32"
#endif

#define MAXV 40

static int n_pass, n_fail;
static double tol = 1e-12, max_cond = 1e300, growth = 1e3, fast_tol = 1e-10, sincos_tol = 1.2e-7;
static int is_float;
static int setup_ok = 1; /* see compared() */

static void check(int ok, const char *what, const char *file, int line) {
    if (ok) {
        n_pass++;
    } else {
        n_fail++;
        if (n_fail <= 40) fprintf(stderr, "FAIL %s (%s line %d)\n", what, file, line);
    }
}

/* |got - want| <= tol * max(1, cond) * max(1, |want|); NaN matches NaN, inf matches inf. */
static int close_to(double got, double want, double cond) {
    double scale = fabs(want) > 1.0 ? fabs(want) : 1.0;
    double c = cond > 1.0 ? cond : 1.0;
    if (isnan(want)) return isnan(got);
    if (isinf(want)) return got == want;
    return fabs(got - want) <= tol * c * scale;
}

typedef struct reader {
    FILE *f;
    const char *name;
    int line;
    char key[16];
    double v[MAXV];
    int n;
} reader;

static int open_vectors(reader *r, const char *dir, const char *name) {
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    r->f = fopen(path, "r");
    r->name = name;
    r->line = 0;
    if (!r->f) fprintf(stderr, "cannot open %s\n", path);
    check(r->f != NULL, "vector file exists", name, 0);
    return r->f != NULL;
}

/* Next record: keyword in r->key, numbers in r->v[0..n). Returns 0 at the end. */
static int next_record(reader *r) {
    char buf[4096];
    while (fgets(buf, sizeof buf, r->f)) {
        char *tok = strtok(buf, " \t\r\n");
        r->line++;
        if (!tok || tok[0] == '#') continue;
        strncpy(r->key, tok, sizeof r->key - 1);
        r->key[sizeof r->key - 1] = '\0';
        r->n = 0;
        while ((tok = strtok(NULL, " \t\r\n")) && r->n < MAXV) r->v[r->n++] = strtod(tok, NULL);
        return 1;
    }
    fclose(r->f);
    return 0;
}

static void to_real(const double *in, twr_real *out, int n) {
    int i;
    for (i = 0; i < n; i++) out[i] = (twr_real)in[i];
}

static int robot_from(const reader *r, twr_params *p) {
    int err = twr_params_init(p, (twr_real)r->v[0], (twr_real)r->v[1], (twr_real)r->v[2],
                              (twr_real)r->v[3], (twr_real)r->v[4], (twr_real)r->v[5],
                              (twr_real)r->v[6]);
    check(err == TWR_OK, "robot parameters accepted", r->name, r->line);
    return err;
}

/* The gains k1 kd kv kw of a record's first four numbers. */
static twr_lfb_gains gains_from(const reader *r) {
    twr_lfb_gains g;
    g.k1 = (twr_real)r->v[0];
    g.kd = (twr_real)r->v[1];
    g.kv = (twr_real)r->v[2];
    g.kw = (twr_real)r->v[3];
    return g;
}

static void lfb_from(const reader *r, const twr_params *p, twr_lfb *c) {
    twr_lfb_gains g = gains_from(r);
    check(twr_lfb_init(c, p, &g, (int)r->v[4], (twr_real)r->v[5]) == TWR_OK, "lfb init",
          r->name, r->line);
    setup_ok = fabs((double)g.k1 - r->v[0]) <= tol * (r->v[0] - 1.0);
}

static void lqr_from(const reader *r, twr_lqr *c) {
    twr_real K[4];
    to_real(r->v, K, 4);
    check(twr_lqr_init(c, K, (int)r->v[4]) == TWR_OK, "lqr init", r->name, r->line);
}

/* In the float build a case is compared only if it is well conditioned, its numbers fit
 * a float and its law's k1 - 1 survives rounding k1 to float (setup_ok). */
static int compared(double cond, const double *v, int n) {
    int i;
    if (!is_float) return 1;
    for (i = 0; i < n; i++)
        if (isfinite(v[i]) && fabs(v[i]) > 3.0e38) return 0;
    return setup_ok && cond <= max_cond;
}

static void test_lfb_vectors(const char *dir) {
    reader r;
    twr_params p;
    twr_lfb c;
    int skipped = 0;
    if (!open_vectors(&r, dir, "lfb.txt")) return;
    while (next_record(&r)) {
        if (!strcmp(r.key, "robot")) robot_from(&r, &p);
        else if (!strcmp(r.key, "lfb")) lfb_from(&r, &p, &c);
        else if (!strcmp(r.key, "case")) {
            twr_real s[4], torque, n[4];
            double cond = r.v[10];
            int status;
            to_real(r.v, s, 4);
            if (!compared(cond, r.v, 10)) {
                skipped++;
                continue;
            }
            status = twr_lfb_control(&c, s, (twr_real)r.v[4], &torque);
            check(status == (int)r.v[6], "lfb status", r.name, r.line);
            check(close_to(torque, r.v[5], cond), "lfb torque", r.name, r.line);
            check(isfinite(torque), "lfb torque finite", r.name, r.line);
            if ((int)r.v[6] == TWR_CTRL_OK) { /* inside the guard v is rounding noise */
                twr_to_normalised_state(&c.params, s, n);
                check(close_to(twr_lfb_v(&c, n, (twr_real)r.v[4] / c.params.speed_scale),
                               r.v[7], cond), "lfb v", r.name, r.line);
            }
            check(close_to(twr_lfb_v1(&c, s, (twr_real)r.v[4]), r.v[8], cond), "V1", r.name,
                  r.line);
            check(twr_lfb_in_region(&c, s, (twr_real)r.v[4]) == (int)r.v[9], "in_region",
                  r.name, r.line);
        }
    }
    if (skipped) printf("lfb.txt: %d ill-conditioned cases checked in double only\n", skipped);
}

static void test_lqr_vectors(const char *dir) {
    reader r;
    twr_params p;
    twr_lqr c;
    if (!open_vectors(&r, dir, "lqr.txt")) return;
    while (next_record(&r)) {
        if (!strcmp(r.key, "robot")) robot_from(&r, &p);
        else if (!strcmp(r.key, "lqr")) {
            lqr_from(&r, &c);
            setup_ok = 1;
        }
        else if (!strcmp(r.key, "case")) {
            twr_real s[4], torque;
            int status;
            if (!compared(r.v[7], r.v, 7)) continue;
            to_real(r.v, s, 4);
            status = twr_lqr_control(&c, s, (twr_real)r.v[4], &torque);
            check(status == (int)r.v[6], "lqr status", r.name, r.line);
            check(close_to(torque, r.v[5], r.v[7]), "lqr torque", r.name, r.line);
        }
    }
}

/* A plant's vector file: its dynamics and one RK4 step (torque held) at each case. */
typedef void (*plant_fn)(const twr_params *, const twr_real *, twr_real, twr_real *);
typedef void (*step_fn)(const twr_params *, const twr_real *, twr_real, twr_real, twr_real *);

static void test_plant_vectors(const char *dir, const char *name, plant_fn dyn, step_fn step) {
    reader r;
    twr_params p;
    if (!open_vectors(&r, dir, name)) return;
    while (next_record(&r)) {
        if (!strcmp(r.key, "robot")) robot_from(&r, &p);
        else if (!strcmp(r.key, "case")) {
            twr_real s[4], d[4], x1[4];
            double cond = r.v[14];
            int i;
            if (!compared(cond, r.v, 14)) continue;
            to_real(r.v, s, 4);
            dyn(&p, s, (twr_real)r.v[4], d);
            step(&p, s, (twr_real)r.v[4], (twr_real)r.v[5], x1);
            for (i = 0; i < 4; i++) {
                check(close_to(d[i], r.v[6 + i], cond), "dynamics", r.name, r.line);
                check(close_to(x1[i], r.v[10 + i], cond), "rk4 step", r.name, r.line);
            }
        }
    }
}

/* The fast kernel on a rollout vector: in double every member's status and end step, and
 * the final states of the members that complete to FAST; in float the converging members
 * as the exact kernel (FLOAT_BUILD times MAX_COND). */
static void check_fast_rollout(const twr_params *p, const twr_controller *ctrl,
                               const twr_rollout_config *cfg, int n, const twr_real *x0,
                               double want[][7], const char *name, int line) {
    enum { NMAX = 64 };
    twr_real fin[NMAX * 4];
    int status[NMAX], i, q;
    long end[NMAX];
    twr_rollout_output out = {NULL, NULL, NULL, status, end, fin, NULL, NULL};
    check(twr_rollout_fast(p, ctrl, cfg, (size_t)n, x0, &out) == TWR_OK, "fast rollout runs",
          name, line);
    for (i = 0; i < n; i++) {
        int completed = (int)want[i][0] == TWR_SIM_COMPLETED;
        if (is_float && !completed) continue;
        if (!is_float) {
            check(status[i] == (int)want[i][0], "fast rollout status", name, line);
            check(end[i] == (long)want[i][1], "fast rollout end step", name, line);
        }
        if (!completed) continue;
        for (q = 0; q < 4; q++) {
            double w = want[i][2 + q], s = fabs(w) > 1.0 ? fabs(w) : 1.0;
            double lim = is_float ? tol * max_cond * s : fast_tol * s;
            check(fabs((double)fin[i * 4 + q] - w) <= lim, "fast rollout final state", name,
                  line);
        }
    }
}

static void test_dynamics_vectors(const char *dir) {
    test_plant_vectors(dir, "dynamics.txt", twr_dynamics, twr_rk4_step);
}

/* An 'lfbr k1 kd kv kw guard' record: the reaction plant's LFB law on robot p. */
static void lfbr_from(const reader *r, const twr_params *p, twr_lfb_reaction *c) {
    twr_lfb_gains g = gains_from(r);
    check(twr_lfb_reaction_init(c, p, &g, (twr_real)r->v[4]) == TWR_OK, "reaction lfb init",
          r->name, r->line);
    setup_ok = fabs((double)g.k1 - r->v[0]) <= tol * (r->v[0] - 1.0);
}

/* The reaction plant (twr/twr_reaction.h): its dynamics and RK4 step, and its LFB law. */
static void test_reaction_vectors(const char *dir) {
    reader r;
    twr_params p;
    twr_lfb_reaction c;
    test_plant_vectors(dir, "reaction_dynamics.txt", twr_reaction_dynamics,
                       twr_reaction_rk4_step);
    if (!open_vectors(&r, dir, "reaction_lfb.txt")) return;
    while (next_record(&r)) {
        if (!strcmp(r.key, "robot")) robot_from(&r, &p);
        else if (!strcmp(r.key, "lfbr")) lfbr_from(&r, &p, &c);
        else if (!strcmp(r.key, "case")) {
            twr_real s[4], torque;
            double cond = r.v[9];
            int status;
            if (!compared(cond, r.v, 9)) continue;
            to_real(r.v, s, 4);
            status = twr_lfb_reaction_control(&c, s, (twr_real)r.v[4], &torque);
            check(status == (int)r.v[6], "reaction lfb status", r.name, r.line);
            check(close_to(torque, r.v[5], cond), "reaction lfb torque", r.name, r.line);
            check(close_to(twr_lfb_reaction_v1(&c, s, (twr_real)r.v[4]), r.v[7], cond),
                  "reaction V1", r.name, r.line);
            check(twr_lfb_reaction_in_region(&c, s, (twr_real)r.v[4]) == (int)r.v[8],
                  "reaction in_region", r.name, r.line);
        }
    }
}

/* Rollout vectors: in double every member (status, end step, final state to tol times
 * growth over the horizon); in float the converging members only. */
/* What the records of a rollout block set up: the robot, the plant, the law, the settings. */
typedef struct rollout_setup {
    twr_params p;
    twr_controller ctrl;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_lfb_reaction lfbr;
    twr_rollout_config cfg;
    twr_plant_kind plant;
    int have_cfg;
} rollout_setup;

/* Apply a setup record to s; returns 0 when r is not one (a case or another record). */
static int setup_record(const reader *r, rollout_setup *s) {
    if (!strcmp(r->key, "robot")) robot_from(r, &s->p);
    else if (!strcmp(r->key, "plant")) s->plant = (twr_plant_kind)(int)r->v[0];
    else if (!strcmp(r->key, "lfb")) {
        lfb_from(r, &s->p, &s->lfb);
        twr_controller_lfb(&s->ctrl, &s->lfb);
    } else if (!strcmp(r->key, "lfbr")) {
        lfbr_from(r, &s->p, &s->lfbr);
        twr_controller_lfb_reaction(&s->ctrl, &s->lfbr);
    } else if (!strcmp(r->key, "lqr")) {
        lqr_from(r, &s->lqr);
        twr_controller_lqr(&s->ctrl, &s->lqr);
    } else if (!strcmp(r->key, "lqrP")) {
        twr_real P[16];
        to_real(r->v, P, r->n < 16 ? r->n : 16);
        check(twr_controller_lqr_cost(&s->ctrl, P) == TWR_OK, "lqr cost matrix", r->name,
              r->line);
    } else if (!strcmp(r->key, "config")) {
        s->cfg.dt = (twr_real)r->v[0];
        s->cfg.n_steps = (long)r->v[1];
        s->cfg.speed_ref = (twr_real)r->v[2];
        s->cfg.torque_limit = (twr_real)r->v[3];
        s->cfg.hold_steps = (long)r->v[4];
        s->cfg.record_every = (long)r->v[5];
        s->cfg.fall_angle = (twr_real)r->v[6];
        s->cfg.plant = s->plant;
        s->have_cfg = 1;
    } else {
        return 0;
    }
    return 1;
}

/* The ends of a block's n members against the file's (status, end step, final state):
 * in double every member; in float the converging ones (unless skip_float). */
static void check_ends(const reader *r, const char *what, int n, const int *status,
                       const long *end, const twr_real *fin, double want[][7], int skip_float) {
    char label[64];
    int i, q;
    for (i = 0; i < n; i++) {
        int converging = (int)want[i][0] == TWR_SIM_COMPLETED;
        if (is_float && (!converging || skip_float)) continue;
        if (!is_float) {
            snprintf(label, sizeof label, "%s status", what);
            check(status[i] == (int)want[i][0], label, r->name, r->line);
            snprintf(label, sizeof label, "%s end step", what);
            check(end[i] == (long)want[i][1], label, r->name, r->line);
        }
        snprintf(label, sizeof label, "%s final state", what);
        for (q = 0; q < 4; q++)
            check(close_to(fin[i * 4 + q], want[i][2 + q], is_float ? max_cond : growth), label,
                  r->name, r->line);
    }
}

/* An output with the ends only (status, end step, final state). */
static twr_rollout_output ends_output(int *status, long *end, twr_real *fin) {
    twr_rollout_output out;
    memset(&out, 0, sizeof out);
    out.status = status;
    out.end_step = end;
    out.final_state = fin;
    return out;
}

/* A case record into slot n of x0 and want (unless full); returns the cases added. */
static int case_record(const reader *r, twr_real *x0, double want[][7], int n, int nmax) {
    int q;
    if (n >= nmax) return 0;
    to_real(r->v, &x0[n * 4], 4);
    for (q = 0; q < 6; q++) want[n][q] = r->v[4 + q];
    return 1;
}

static void test_rollout_vectors(const char *dir, const char *name) {
    enum { NMAX = 64 };
    reader r;
    static rollout_setup s;
    twr_real x0[NMAX * 4], fin[NMAX * 4];
    double want[NMAX][7];
    int status[NMAX], n = 0;
    long end[NMAX];
    memset(&s, 0, sizeof s);
    if (!open_vectors(&r, dir, name)) return;
    for (;;) {
        int more = next_record(&r);
        if (s.have_cfg && n > 0 && (!more || strcmp(r.key, "case"))) {
            twr_rollout_output out = ends_output(status, end, fin);
            check(twr_rollout(&s.p, &s.ctrl, &s.cfg, (size_t)n, x0, &out) == TWR_OK,
                  "rollout runs", r.name, r.line);
            check_fast_rollout(&s.p, &s.ctrl, &s.cfg, n, x0, want, r.name, r.line);
            check_ends(&r, "rollout", n, status, end, fin, want, 0);
            n = 0;
        }
        if (!more) break;
        if (setup_record(&r, &s)) continue;
        if (!strcmp(r.key, "case")) {
            n += case_record(&r, x0, want, n, NMAX);
        }
    }
}

/* The step metrics of metrics_rollout.txt: each block's cases through the lane kernel, the
 * scalar loop and the fast kernel (which a metrics array hands to the lane kernel) with a
 * metrics array (and, on the lane kernel, a carry row, zeroed: the same as none). In double every
 * member's status, end step and its TWR_METRIC_* against the numpy engine's (the rollouts'
 * GROWTH of C_VS_PYTHON; the blow-up block ends NUMERICAL by the kernels' own stiffness count);
 * in float the members that complete, to FLOAT_BUILD times MAX_COND, but their settling
 * times, a step of dt apart where a band's crossing moves with the rounding. */
static void check_metrics_block(const reader *r, const rollout_setup *s, int n,
                                const twr_real *x0, double want[][TWR_N_METRICS + 2]) {
    enum { NMAX = 16 };
    static twr_real m[NMAX * TWR_N_METRICS], carry[NMAX * TWR_N_CARRY];
    int status[NMAX], i, q, kernel;
    long end[NMAX];
    char label[96];
    for (kernel = 0; kernel < 3; kernel++) {
        const char *name = kernel == 0   ? "metrics, lane kernel"
                           : kernel == 1 ? "metrics, scalar loop"
                                         : "metrics, fast kernel (runs the lane kernel)";
        int err;
        twr_rollout_output out;
        memset(&out, 0, sizeof out);
        memset(carry, 0, sizeof carry);
        out.status = status;
        out.end_step = end;
        out.metrics = m;
        out.metrics_carry = kernel ? NULL : carry;
        err = kernel == 0   ? twr_rollout(&s->p, &s->ctrl, &s->cfg, (size_t)n, x0, &out)
              : kernel == 1 ? twr_rollout_scalar(&s->p, &s->ctrl, &s->cfg, (size_t)n, x0, &out)
                            : twr_rollout_fast(&s->p, &s->ctrl, &s->cfg, (size_t)n, x0, &out);
        check(err == TWR_OK, name, r->name, r->line);
        for (i = 0; i < n; i++) {
            int completed = (int)want[i][0] == TWR_SIM_COMPLETED;
            if (is_float && !completed) continue;
            if (!is_float) {
                snprintf(label, sizeof label, "%s: status", name);
                check(status[i] == (int)want[i][0], label, r->name, r->line);
                snprintf(label, sizeof label, "%s: end step", name);
                check(end[i] == (long)want[i][1], label, r->name, r->line);
            }
            for (q = 0; q < TWR_METRIC_STIFF_STEPS; q++) {
                int settling = q == TWR_METRIC_SETTLING_PITCH || q == TWR_METRIC_SETTLING_SPEED ||
                               q == TWR_METRIC_SETTLING_SPEED_ABS;
                if (is_float && settling) continue;
                snprintf(label, sizeof label, "%s: metric %d", name, q);
                check(close_to(m[i * TWR_N_METRICS + q], want[i][2 + q],
                               is_float ? max_cond : growth),
                      label, r->name, r->line);
            }
        }
    }
}

static void test_metrics_vectors(const char *dir) {
    enum { NMAX = 16 };
    reader r;
    static rollout_setup s;
    twr_real x0[NMAX * 4];
    double want[NMAX][TWR_N_METRICS + 2];
    int n = 0, q;
    memset(&s, 0, sizeof s);
    if (!open_vectors(&r, dir, "metrics_rollout.txt")) return;
    for (;;) {
        int more = next_record(&r);
        if (s.have_cfg && n > 0 && (!more || strcmp(r.key, "case"))) {
            check_metrics_block(&r, &s, n, x0, want);
            n = 0;
        }
        if (!more) break;
        if (setup_record(&r, &s)) continue;
        if (!strcmp(r.key, "case") && n < NMAX) {
            check(r.n == 4 + 2 + TWR_METRIC_STIFF_STEPS, "metrics case columns", r.name, r.line);
            to_real(r.v, &x0[n * 4], 4);
            for (q = 0; q < 2 + TWR_METRIC_STIFF_STEPS; q++) want[n][q] = r.v[4 + q];
            n++;
        }
    }
}

/* The sampled loop with the hardware (sensed_rollout.txt): a block's records set the
 * feedback path, motor and random numbers; its cases are run by twr_rollout_sensed() and
 * compared like the rollout vectors. */
typedef struct sensed_block {
    twr_sensed ss;
    twr_motor motor;
    twr_real numbers[8 * 64 * 4], line[3 * 8];
    int n_numbers;
} sensed_block;

static void sensed_record(const reader *r, sensed_block *b) {
    int q;
    twr_real *kal = NULL;
    if (!strcmp(r->key, "sensed")) {
        b->ss.n_samples = (long)r->v[0];
        b->ss.delay_periods = (long)r->v[1];
        b->ss.delay_line = b->ss.delay_periods > 0 ? b->line : NULL;
        b->ss.estimator = (int)r->v[2];
        b->ss.instruments.accel_height = (twr_real)r->v[3];
        b->ss.instruments.encoder_step = (twr_real)r->v[4];
        check(b->ss.delay_periods <= 8, "sensed block fits", r->name, r->line);
    } else if (!strcmp(r->key, "motor")) { /* the fields of twr_motor, in order */
        twr_motor *m = &b->motor;
        twr_real *f[] = {&m->torque_per_amp, &m->emf_per_speed, &m->resistance,
                         &m->current_limit, &m->supply_voltage};
        for (q = 0; q < 5; q++) *f[q] = (twr_real)r->v[q];
        m->inductive = (int)r->v[5];
        m->decay = (twr_real)r->v[6];
        b->ss.motor = m;
    } else if (!strcmp(r->key, "cf")) { /* the fields of twr_complementary_config */
        twr_complementary_config *c = &b->ss.complementary;
        twr_real *f[] = {&c->period, &c->radius, &c->height, &c->blend, &c->speed_blend,
                         &c->bias_gain};
        for (q = 0; q < 6; q++) *f[q] = (twr_real)r->v[q];
        c->compensate = (int)r->v[6];
    } else if (!strcmp(r->key, "noise") || !strcmp(r->key, "draw")) {
        int full = b->n_numbers + 4 > (int)(sizeof b->numbers / sizeof b->numbers[0]);
        check(!full, "sensed numbers fit", r->name, r->line);
        if (full) return;
        to_real(r->v, b->numbers + b->n_numbers, 4);
        b->n_numbers += 4;
        if (r->key[0] == 'n') b->ss.noise = b->numbers;
        else b->ss.draws = b->numbers;
    } else if (!strcmp(r->key, "kalr")) {
        b->ss.kalman.radius = (twr_real)r->v[0];
    } else if (!strncmp(r->key, "kal", 3)) {
        switch (r->key[3]) {
        case 'A': kal = &b->ss.kalman.A[0][0]; break;
        case 'B': kal = b->ss.kalman.B; break;
        case 'C': kal = &b->ss.kalman.C[0][0]; break;
        case 'D': kal = b->ss.kalman.D; break;
        default: kal = &b->ss.kalman.K[0][0]; break;
        }
        for (q = 0; q < r->n; q++) kal[q] = (twr_real)r->v[q];
    }
}

/* Bits equal, NaN equal to NaN. */
static int same_reals(const twr_real *a, const twr_real *b, size_t n) {
    size_t i;
    for (i = 0; i < n; i++)
        if (!(a[i] == b[i] || (a[i] != a[i] && b[i] != b[i])) ||
            (a[i] == 0 && b[i] == 0 && signbit(a[i]) != signbit(b[i])))
            return 0;
    return 1;
}

/* The lanes of twr_rollout_sensed() against the plain loop twr_rollout_sensed_scalar() on a
 * block's settings, with more members than lanes (some fall, one starts fallen, one is not
 * finite) and every output: the same bits. */
static void check_sensed_lanes(const rollout_setup *s, const sensed_block *b, const twr_real *x0,
                               int n, const reader *r) {
    enum { N = 37, SAMPLES = 64, REC = 512 };
    static twr_real numbers[N * SAMPLES * 4], xs[N * 4], st[2][N * REC * 4], tq[2][N * REC];
    static twr_real met[2][N * TWR_N_METRICS], fin[2][N * 4];
    static unsigned char sat[2][N * REC];
    int status[2][N], i, q, k, same = 1;
    long end[2][N], n_rec = twr_rollout_n_records(&s->cfg);
    twr_sensed ss = b->ss;
    size_t per = (size_t)b->ss.n_samples * 4;
    if (n < 1 || n_rec > REC || b->ss.n_samples > SAMPLES) {
        check(0, "sensed lanes: the block fits", r->name, r->line);
        return;
    }
    for (i = 0; i < N; i++) {
        twr_real grow = (twr_real)(1.0 + 0.15 * (double)(i / n));
        for (q = 0; q < 4; q++) xs[i * 4 + q] = x0[(i % n) * 4 + q];
        xs[i * 4 + TWR_THETA] *= grow;
        for (q = 0; q < (int)per && (b->ss.noise || b->ss.draws); q++) {
            const twr_real *from = b->ss.noise ? b->ss.noise : b->ss.draws;
            numbers[(size_t)i * per + (size_t)q] = from[(size_t)(i % n) * per + (size_t)q] * grow;
        }
    }
    xs[5 * 4 + TWR_THETA] = (twr_real)2.0; /* fallen at step 0 */
    xs[9 * 4 + TWR_XDOT] = (twr_real)NAN;  /* not finite at step 0 */
    if (ss.noise) ss.noise = numbers;
    if (ss.draws) ss.draws = numbers;
    for (k = 0; k < 2; k++) {
        twr_rollout_output out = {st[k], tq[k], sat[k], status[k], end[k], fin[k], met[k], NULL};
        int err = k == 0 ? twr_rollout_sensed(&s->p, &s->ctrl, &s->cfg, &ss, N, xs, &out)
                         : twr_rollout_sensed_scalar(&s->p, &s->ctrl, &s->cfg, &ss, N, xs, &out);
        check(err == TWR_OK, "sensed lanes: both run", r->name, r->line);
    }
    same &= same_reals(st[0], st[1], (size_t)N * (size_t)n_rec * 4);
    same &= same_reals(tq[0], tq[1], (size_t)N * (size_t)n_rec);
    same &= same_reals(met[0], met[1], (size_t)N * TWR_N_METRICS);
    same &= same_reals(fin[0], fin[1], (size_t)N * 4);
    same &= !memcmp(sat[0], sat[1], (size_t)N * (size_t)n_rec);
    same &= !memcmp(status[0], status[1], sizeof status[0]) && !memcmp(end[0], end[1], sizeof end[0]);
    check(same, "sensed lanes = the plain loop, bit for bit", r->name, r->line);
}

static void test_sensed_vectors(const char *dir) {
    enum { NMAX = 8 };
    static sensed_block b;
    static rollout_setup s;
    reader r;
    twr_real x0[NMAX * 4], fin[NMAX * 4];
    double want[NMAX][7];
    int status[NMAX], n = 0, blocks = 0;
    long end[NMAX];
    memset(&s, 0, sizeof s);
    if (!open_vectors(&r, dir, "sensed_rollout.txt")) return;
    for (;;) {
        int more = next_record(&r);
        if (s.have_cfg && n > 0 && (!more || strcmp(r.key, "case"))) {
            twr_rollout_output out = ends_output(status, end, fin);
            check(twr_rollout_sensed(&s.p, &s.ctrl, &s.cfg, &b.ss, (size_t)n, x0, &out) ==
                      TWR_OK,
                  "sensed rollout runs", r.name, r.line);
            /* float: not with counting encoders (a count flips where float rounding moves a
             * reading across a count's edge) */
            check_ends(&r, "sensed", n, status, end, fin, want,
                       b.ss.instruments.encoder_step > 0);
            check_sensed_lanes(&s, &b, x0, n, &r);
            n = 0;
            s.have_cfg = 0;
            blocks++;
        }
        if (!more) break;
        if (!strcmp(r.key, "config")) memset(&b, 0, sizeof b);
        if (setup_record(&r, &s)) continue;
        if (!strcmp(r.key, "case")) {
            n += case_record(&r, x0, want, n, NMAX);
        } else {
            sensed_record(&r, &b);
        }
    }
    check(blocks == 6, "sensed vectors: every block run", "sensed_rollout.txt", blocks);
}

static void test_precision(void) {
    check(twr_precision_bits() == TWR_EXPECT_BITS, "precision of the build", "build", 0);
    check(sizeof(twr_real) * 8 == TWR_EXPECT_BITS, "sizeof twr_real", "build", 0);
    printf("libtwr built in %s precision (%d bits)\n", TWR_EXPECT_BITS == 64 ? "double" : "float",
           twr_precision_bits());
}

static void paper_setup(twr_params *p, twr_lfb *lfb, twr_lqr *lqr) {
    twr_lfb_gains g = {205.50905538585954, 61.031585221225896, 1.0, 0.29618353426345456};
    twr_real K[3] = {-10.0, -400.0, -60.0};
    twr_params_init(p, 43.0, 2.8, 0.09, 1.3, 0.19, 0.2, 9.81);
    twr_lfb_init(lfb, p, &g, TWR_LFB_CORRECTED, (twr_real)1e-3);
    twr_lqr_init(lqr, K, 0);
}

/* n starts at rest in position, pitches spread evenly over [lo, lo + width], speeds and
 * pitch rates cycling over a few values. */
static void spread_starts(twr_real *x0, int n, double lo, double width) {
    int i;
    for (i = 0; i < n; i++) {
        x0[i * 4 + 0] = 0;
        x0[i * 4 + 1] = (twr_real)(0.05 * (i % 7) - 0.15);
        x0[i * 4 + 2] = (twr_real)(lo + width * i / (n - 1));
        x0[i * 4 + 3] = (twr_real)(0.4 * (i % 5) - 0.8);
    }
}

/* The lane kernel, the scalar loop and the threaded driver agree bit for bit. */
static void test_rollout_consistency(void) {
    enum { N = 61, REC = 3, STEPS = 400 };
    static twr_real x0[N * 4], sa[3][N * (STEPS / REC + 1) * 4], ta[3][N * (STEPS / REC + 1)];
    static unsigned char sat[3][N * (STEPS / REC + 1)];
    static twr_real ma[3][N * TWR_N_METRICS];
    int st[3][N], k, c, variant;
    long end[3][N];
    twr_params p;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_controller ctrl;
    twr_lfb_reaction lfbr;
    twr_lfb_gains gr = {20.0, 5.0, 1.0, 0.5};
    twr_rollout_config cfg = {(twr_real)1e-3, STEPS, (twr_real)0.1, 0, 0, REC,
                              (twr_real)1.5707963267948966, TWR_PLANT_PAPER};
    paper_setup(&p, &lfb, &lqr);
    check(twr_lfb_reaction_init(&lfbr, &p, &gr, (twr_real)1e-3) == TWR_OK, "reaction law",
          "consistency", 0);
    spread_starts(x0, N, -1.55, 3.1);
    x0[5 * 4 + 3] = (twr_real)NAN;
    /* variants 0-5 on the paper's plant, 6-9 on the reaction plant (8, 9: its own law) */
    for (variant = 0; variant < 10; variant++) {
        int same = 1;
        size_t n_rec = (size_t)twr_rollout_n_records(&cfg);
        if (variant % 2) twr_controller_lqr(&ctrl, &lqr);
        else if (variant >= 8) twr_controller_lfb_reaction(&ctrl, &lfbr);
        else twr_controller_lfb(&ctrl, &lfb);
        cfg.plant = variant >= 6 ? TWR_PLANT_REACTION : TWR_PLANT_PAPER;
        cfg.torque_limit = (variant >= 2 && variant < 6) || variant == 9 ? (twr_real)150 : 0;
        cfg.hold_steps = (variant >= 4 && variant < 6) || variant == 7 ? 4 : 0;
        for (c = 0; c < 3; c++) {
            twr_rollout_output out = {sa[c], ta[c], sat[c], st[c], end[c], NULL, ma[c], NULL};
            int err = c == 0   ? twr_rollout(&p, &ctrl, &cfg, N, x0, &out)
                      : c == 1 ? twr_rollout_scalar(&p, &ctrl, &cfg, N, x0, &out)
                               : twr_rollout_parallel(&p, &ctrl, &cfg, N, x0, &out, 3);
            check(err == TWR_OK, "rollout returns OK", "consistency", variant);
        }
        for (c = 1; c < 3; c++) {
            same &= !memcmp(st[0], st[c], sizeof st[0]) && !memcmp(end[0], end[c], sizeof end[0]);
            same &= !memcmp(sat[0], sat[c], N * n_rec);
            for (k = 0; k < (int)(N * n_rec * 4); k++)
                same &= (sa[0][k] == sa[c][k]) || (isnan(sa[0][k]) && isnan(sa[c][k]));
            for (k = 0; k < (int)(N * n_rec); k++)
                same &= (ta[0][k] == ta[c][k]) || (isnan(ta[0][k]) && isnan(ta[c][k]));
            for (k = 0; k < N * TWR_N_METRICS; k++)
                same &= (ma[0][k] == ma[c][k]) || (isnan(ma[0][k]) && isnan(ma[c][k]));
        }
        check(same, "lane kernel = scalar loop = threads, bit for bit", "consistency", variant);
        check(st[0][5] == TWR_SIM_NONFINITE && end[0][5] == 0, "NaN start ends at step 0",
              "consistency", variant);
    }
}

/* Kernel c of the rollout: the lane kernel, the scalar loop, the lane kernel on 3 threads. */
static int carry_run(int c, const twr_params *p, const twr_controller *ctrl,
                     const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                     twr_rollout_output *out) {
    if (c == 0) return twr_rollout(p, ctrl, cfg, n, x0, out);
    if (c == 1) return twr_rollout_scalar(p, ctrl, cfg, n, x0, out);
    return twr_rollout_parallel(p, ctrl, cfg, n, x0, out, 3);
}

/* A run in two calls, the second continuing the first's members from their final states and
 * metrics_carry rows, gives the metrics of one call bit for bit (settling times and the
 * excursion past upright included), on the lane kernel, the scalar loop and the threads. */
static void test_metrics_carry(void) {
    enum { N = 29, STEPS = 2400, HALF = 1200 };
    static twr_real x0[N * 4], x1[N * 4], one[N * TWR_N_METRICS], two[N * TWR_N_METRICS];
    static twr_real carry[N * TWR_N_CARRY];
    int st[N], st1[N], i, k, c, variant, n_settled = 0, n_past = 0;
    long end[N], end1[N];
    twr_params p;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_controller ctrl;
    twr_rollout_config cfg = {(twr_real)1e-3, STEPS, (twr_real)0.1, 0, 0, 100,
                              (twr_real)1.5707963267948966, TWR_PLANT_PAPER};
    paper_setup(&p, &lfb, &lqr);
    spread_starts(x0, N, -1.5, 3.0);
    for (variant = 0; variant < 4; variant++) {
        if (variant % 2) twr_controller_lqr(&ctrl, &lqr);
        else twr_controller_lfb(&ctrl, &lfb);
        cfg.hold_steps = variant >= 2 ? 4 : 0;
        cfg.torque_limit = variant >= 2 ? (twr_real)150 : 0;
        for (c = 0; c < 3; c++) {
            int same = 1, settled = 0, past = 0, continued = 0;
            twr_rollout_output out = {NULL, NULL, NULL, st, end, NULL, one, NULL};
            twr_rollout_output half = {NULL, NULL, NULL, st1, end1, x1, two, carry};
            cfg.n_steps = STEPS;
            check(carry_run(c, &p, &ctrl, &cfg, N, x0, &out) == TWR_OK, "one call", "carry",
                  variant);
            memset(carry, 0, sizeof carry); /* zero rows: every member starts afresh */
            cfg.n_steps = HALF;
            check(carry_run(c, &p, &ctrl, &cfg, N, x0, &half) == TWR_OK, "first half", "carry",
                  variant);
            {
                static twr_real first[N * TWR_N_METRICS];
                static int ran_on[N];
                for (i = 0; i < N; i++) /* the others ended: their metrics are the first call's */
                    ran_on[i] = st1[i] == TWR_SIM_COMPLETED && end1[i] == HALF;
                memcpy(first, two, sizeof first);
                check(carry_run(c, &p, &ctrl, &cfg, N, x1, &half) == TWR_OK, "second half",
                      "carry", variant);
                for (i = 0; i < N; i++) {
                    const twr_real *want = one + i * TWR_N_METRICS;
                    const twr_real *got = (ran_on[i] ? two : first) + i * TWR_N_METRICS;
                    continued += ran_on[i];
                    for (k = 0; k < TWR_N_METRICS; k++)
                        same &= want[k] == got[k] || (isnan(want[k]) && isnan(got[k]));
                    settled += ran_on[i] && want[TWR_METRIC_SETTLING_PITCH] > (twr_real)0.1;
                    past += ran_on[i] && want[TWR_METRIC_PITCH_PAST] > 0;
                }
            }
            check(same, "two calls with metrics_carry = one call, bit for bit", "carry", variant);
            check(continued > 5, "members run on into the second call", "carry", variant);
            n_settled += settled;
            n_past += past;
        }
    }
    /* the LQR's members settle (the LFB of these gains is too slow) and both overshoot */
    check(n_settled > 0 && n_past > 0, "carried members settle and overshoot", "carry", 0);
}

/* The fast kernel over threads equals the fast kernel on one thread, bit for bit, and its
 * sampled, saturated and decimated runs agree with the exact kernel to FAST x GROWTH. */
static void test_fast_consistency(void) {
    enum { N = 61, REC = 3, STEPS = 400, NR = STEPS / REC + 1 };
    static twr_real x0[N * 4], sa[3][N * NR * 4], ta[3][N * NR];
    static unsigned char sat[3][N * NR];
    int st[3][N], i, c, variant;
    long end[3][N];
    twr_params p;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_lfb_reaction lfbr;
    twr_controller ctrl;
    twr_rollout_config cfg = {(twr_real)1e-3, STEPS, (twr_real)0.1, 0, 0, REC,
                              (twr_real)1.5707963267948966, TWR_PLANT_PAPER};
    /* the reaction plant's law of the vectors (design_lfb_reaction at 89 deg) */
    twr_lfb_gains gr = {1.1887113881785962, 0.4020236757781213, 1.0, 0.08469068549318359};
    paper_setup(&p, &lfb, &lqr);
    twr_lfb_reaction_init(&lfbr, &p, &gr, (twr_real)1e-3);
    for (i = 0; i < N; i++) {
        x0[i * 4 + 0] = 0;
        x0[i * 4 + 1] = 0;
        x0[i * 4 + 2] = (twr_real)(-1.0 + 2.0 * i / (N - 1));
        x0[i * 4 + 3] = (twr_real)(0.5 * ((i % 5) - 2));
    }
    /* each law (the paper's LFB, the LQR, the reaction plant's LFB) on each plant, with and
     * without a torque limit, continuous and sampled */
    for (variant = 0; variant < 24; variant++) {
        int same = 1, close = 1;
        if (variant % 3 == 1) twr_controller_lqr(&ctrl, &lqr);
        else if (variant % 3 == 2) twr_controller_lfb_reaction(&ctrl, &lfbr);
        else twr_controller_lfb(&ctrl, &lfb);
        cfg.torque_limit = (variant / 3) % 2 ? (twr_real)150 : 0;
        cfg.hold_steps = (variant / 6) % 2 ? 4 : 0;
        cfg.plant = variant >= 12 ? TWR_PLANT_REACTION : TWR_PLANT_PAPER;
        for (c = 0; c < 3; c++) {
            twr_rollout_output out = {sa[c], ta[c], sat[c], st[c], end[c], NULL, NULL, NULL};
            int err = c == 0   ? twr_rollout_fast(&p, &ctrl, &cfg, N, x0, &out)
                      : c == 1 ? twr_rollout_threads(&p, &ctrl, &cfg, N, x0, &out, 3,
                                                     TWR_KERNEL_FAST)
                               : twr_rollout(&p, &ctrl, &cfg, N, x0, &out);
            check(err == TWR_OK, "rollout returns OK", "fast consistency", variant);
        }
        same = !memcmp(sa[0], sa[1], sizeof sa[0]) && !memcmp(ta[0], ta[1], sizeof ta[0]) &&
               !memcmp(st[0], st[1], sizeof st[0]) && !memcmp(end[0], end[1], sizeof end[0]);
        check(same, "fast kernel = fast kernel over threads, bit for bit", "fast consistency",
              variant);
        for (i = 0; i < N; i++) {
            int j;
            close &= st[0][i] == st[2][i] && end[0][i] == end[2][i];
            if (st[2][i] != TWR_SIM_COMPLETED) continue;
            for (j = 0; j < NR * 4; j++) {
                double a = sa[0][i * NR * 4 + j], b = sa[2][i * NR * 4 + j];
                double s = fabs(b) > 1.0 ? fabs(b) : 1.0;
                close &= fabs(a - b) <= fast_tol * growth * s;
            }
            for (j = 0; j < NR; j++) close &= sat[0][i * NR + j] == sat[2][i * NR + j];
        }
        if (!is_float)
            check(close, "fast kernel = exact kernel to FAST", "fast consistency", variant);
    }
}

/* The float build's own sin/cos: max abs error against double sin/cos over |x| < 1000,
 * and round-to-nearest, which its reduction needs. */
static void test_sincos(void) {
    double worst = 0;
    long i;
    check(FLT_ROUNDS == 1, "round-to-nearest (the sin/cos reduction needs it)", "build", 0);
    for (i = -2000000; i <= 2000000; i++) {
        twr_real x = (twr_real)((double)i * 5e-4), s, c;
        double e;
        twr__sincos(x, &s, &c);
        e = fabs((double)s - sin((double)x));
        worst = e > worst ? e : worst;
        e = fabs((double)c - cos((double)x));
        worst = e > worst ? e : worst;
    }
    if (is_float) check(worst <= sincos_tol, "own float sin/cos max error", "sincos", 0);
    printf("sin/cos max abs error over |x| < 1000: %.3g\n", worst);
}

static void test_errors(void) {
    twr_params p;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_controller ctrl;
    twr_lfb_gains g = {2.0, 1.0, 1.0, 1.0};
    twr_real K[3] = {1, (twr_real)INFINITY, 1}, x0[4] = {0, 0, 0, 0};
    twr_rollout_config cfg = {(twr_real)1e-3, 10, 0, 0, 0, 1, 1, TWR_PLANT_PAPER};
    twr_rollout_output out = {NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
    check(twr_params_init(&p, -1, 1, 1, 1, 1, 1, 1) == TWR_ERR_PARAM, "negative mass", "err", 0);
    check(twr_params_init(&p, 1, 1, 1, 1, 1, 1, (twr_real)NAN) == TWR_ERR_PARAM, "NaN g", "err", 0);
    check(twr_params_init(NULL, 1, 1, 1, 1, 1, 1, 1) == TWR_ERR_NULL, "NULL params", "err", 0);
    paper_setup(&p, &lfb, &lqr);
    check(twr_lfb_init(&lfb, &p, &g, 0, (twr_real)1.5) == TWR_ERR_GUARD, "guard >= k1-1", "err", 0);
    g.k1 = 1;
    check(twr_lfb_init(&lfb, &p, &g, 0, (twr_real)1e-3) == TWR_ERR_GAIN, "k1 = 1", "err", 0);
    g.k1 = 2;
    check(twr_lfb_init(&lfb, &p, &g, 7, (twr_real)1e-3) == TWR_ERR_VARIANT, "variant", "err", 0);
    check(twr_lqr_init(&lqr, K, 0) == TWR_ERR_GAIN, "infinite gain", "err", 0);
    twr_controller_lfb(&ctrl, &lfb);
    cfg.dt = 0;
    check(twr_rollout(&p, &ctrl, &cfg, 1, x0, &out) == TWR_ERR_CONFIG, "dt = 0", "err", 0);
    cfg.dt = (twr_real)1e-3;
    cfg.record_every = 0;
    check(twr_rollout(&p, &ctrl, &cfg, 1, x0, &out) == TWR_ERR_CONFIG, "record 0", "err", 0);
    check(twr_rollout_n_records(&cfg) == 0, "n_records of a bad config", "err", 0);
    cfg.record_every = 1;
    cfg.plant = (twr_plant_kind)2;
    check(twr_rollout(&p, &ctrl, &cfg, 1, x0, &out) == TWR_ERR_CONFIG, "unknown plant", "err", 0);
    check(twr_rollout_fast(&p, &ctrl, &cfg, 1, x0, &out) == TWR_ERR_CONFIG, "unknown plant, fast",
          "err", 0);
    cfg.plant = TWR_PLANT_PAPER;
    check(twr_controller_lfb_reaction(&ctrl, NULL) == TWR_ERR_NULL, "NULL reaction law", "err", 0);
    check(twr_rollout_parallel(&p, &ctrl, &cfg, 1, x0, &out, 0) == TWR_ERR_CONFIG, "0 threads",
          "err", 0);
    check(strcmp(twr_error_message(TWR_ERR_GUARD), "unknown error code") != 0, "messages", "err", 0);
    check(strcmp(twr_error_message(99), "unknown error code") == 0, "unknown code", "err", 0);
    check(strcmp(twr_sim_status_message(TWR_SIM_FELL), twr_sim_status_message(9)) != 0,
          "sim messages", "err", 0);
    check(strcmp(twr_ctrl_status_message(TWR_CTRL_OK), twr_ctrl_status_message(5)) != 0,
          "ctrl messages", "err", 0);
}

/* xorshift64*: the fuzz input, seeded, reproducible. */
static unsigned long long rng_state = 0x9E3779B97F4A7C15ULL;
static unsigned long long next_u64(void) {
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ULL;
}

/* An arbitrary double: raw bit patterns (NaN, inf, subnormal, huge) or interesting values. */
static double any_double(void) {
    static const double special[] = {0.0, -0.0, 1e-320, 1e300, -1e300, 1.5707963267948966,
                                     1.5009831567151235, 3.141592653589793, 1e16, -7.0};
    unsigned long long u = next_u64();
    double d;
    switch (u % 4) {
    case 0: memcpy(&d, &u, sizeof d); return d;
    case 1: return special[(u >> 8) % (sizeof special / sizeof special[0])] * ((u >> 40) % 2 ? -1 : 1);
    case 2: return ((double)(u >> 11) / 9007199254740992.0 - 0.5) * 6.0;
    default: return (u >> 20) % 3 == 0 ? NAN : ((u >> 20) % 3 == 1 ? INFINITY : -INFINITY);
    }
}

/* Every law returns a status in range and a finite torque (0 unless OK), whatever the
 * input; the plant and the rollout never crash (the sanitizers watch for UB). */
static void test_fuzz(int rounds) {
    twr_params p;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_controller ctrl;
    int i, q, ok_status = 1, ok_torque = 1, ok_roll = 1;
    paper_setup(&p, &lfb, &lqr);
    for (i = 0; i < rounds; i++) {
        twr_real s[4], d[4], torque = 1, ref = (twr_real)(i % 3 ? any_double() : 0.0);
        int st;
        for (q = 0; q < 4; q++) s[q] = (twr_real)any_double();
        st = twr_lfb_control(&lfb, s, ref, &torque);
        ok_status &= st >= 0 && st <= 2;
        ok_torque &= isfinite(torque) && (st == TWR_CTRL_OK || torque == 0);
        st = twr_lqr_control(&lqr, s, ref, &torque);
        ok_status &= st == 0 || st == 2;
        ok_torque &= isfinite(torque) && (st == TWR_CTRL_OK || torque == 0);
        (void)twr_lfb_v1(&lfb, s, ref);
        st = twr_lfb_in_region(&lfb, s, ref);
        ok_status &= st == 0 || st == 1;
        twr_dynamics(&p, s, (twr_real)any_double(), d);
        twr_rk4_step(&p, s, (twr_real)any_double(), (twr_real)1e-3, d);
        if (i % 64 == 0) {
            int status[3];
            long end[3];
            twr_real x0[12], fin[12];
            twr_rollout_config cfg = {(twr_real)1e-3, 50, 0, 0, 0, 1, (twr_real)1.5707963267948966,
                                      TWR_PLANT_PAPER};
            twr_rollout_output out = {NULL, NULL, NULL, status, end, fin, NULL, NULL};
            for (q = 0; q < 12; q++) x0[q] = (twr_real)any_double();
            cfg.torque_limit = (twr_real)(i % 128 ? 0.0 : 50.0);
            cfg.hold_steps = i % 192 ? 0 : 3;
            twr_controller_lfb(&ctrl, &lfb);
            ok_roll &= twr_rollout(&p, &ctrl, &cfg, 3, x0, &out) == TWR_OK;
            for (q = 0; q < 3; q++) ok_roll &= status[q] >= 0 && status[q] <= 3;
        }
    }
    check(ok_status, "fuzz: statuses in range", "fuzz", rounds);
    check(ok_torque, "fuzz: finite torque, 0 unless OK", "fuzz", rounds);
    check(ok_roll, "fuzz: rollouts end with a status", "fuzz", rounds);
}

/* twr_rollout_sensed's refusals, and arbitrary states, noise and draws through every
 * estimator and a motor end with a status (the sanitizers watch for UB). */
static void test_sensed_errors(void) {
    twr_params p;
    twr_lfb lfb;
    twr_lqr lqr;
    twr_controller ctrl;
    static twr_real numbers[3 * 11 * 4];
    twr_real x0[12], line[6], fin[12], fin_lanes[12];
    twr_rollout_config cfg = {(twr_real)1e-3, 50, 0, 0, 5, 1, (twr_real)1.5707963267948966,
                              TWR_PLANT_PAPER};
    int status[3], status_lanes[3], i, q, ok = 1, same = 1;
    long end[3], end_lanes[3];
    twr_rollout_output out = {NULL, NULL, NULL, status, end, fin, NULL, NULL};
    twr_sensed ss;
    twr_motor m = {(twr_real)0.5, (twr_real)0.33, (twr_real)2.2, (twr_real)5.5, 12, 0, 0};
    paper_setup(&p, &lfb, &lqr);
    twr_controller_lfb(&ctrl, &lfb);
    memset(&ss, 0, sizeof ss);
    for (q = 0; q < 12; q++) x0[q] = 0;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, NULL, 1, x0, &out) == TWR_ERR_NULL, "NULL sensed",
          "sensed-err", 0);
    check(twr_rollout_sensed_scalar(&p, &ctrl, &cfg, NULL, 1, x0, &out) == TWR_ERR_NULL,
          "NULL sensed, plain loop", "sensed-err", 0);
    ss.estimator = 7;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_VARIANT,
          "unknown estimator", "sensed-err", 0);
    check(twr_rollout_sensed_scalar(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_VARIANT,
          "unknown estimator, plain loop", "sensed-err", 0);
    ss.estimator = TWR_ESTIMATOR_KALMAN;
    ss.n_samples = 11;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_CONFIG,
          "estimator without draws", "sensed-err", 0);
    ss.estimator = TWR_ESTIMATOR_NONE;
    ss.noise = numbers;
    ss.n_samples = 10;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_CONFIG,
          "too few samples", "sensed-err", 0);
    ss.n_samples = 11;
    cfg.hold_steps = 0;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_CONFIG,
          "noise without sampling", "sensed-err", 0);
    cfg.hold_steps = 5;
    ss.delay_periods = 2;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_CONFIG,
          "delay without its line", "sensed-err", 0);
    ss.delay_line = line;
    m.resistance = 0;
    ss.motor = &m;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_CONFIG,
          "motor without resistance", "sensed-err", 0);
    m.resistance = (twr_real)2.2;
    out.metrics_carry = numbers;
    check(twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 1, x0, &out) == TWR_ERR_CONFIG,
          "no chunks", "sensed-err", 0);
    out.metrics_carry = NULL;
    ss.draws = numbers;
    ss.instruments.encoder_step = (twr_real)0.003;
    ss.complementary.period = (twr_real)5e-3;
    ss.complementary.radius = (twr_real)0.2;
    ss.complementary.blend = (twr_real)0.01;
    ss.kalman.C[1][2] = -10;
    ss.kalman.radius = (twr_real)0.2;
    for (i = 0; i < 300; i++) {
        for (q = 0; q < 12; q++) x0[q] = (twr_real)any_double();
        for (q = 0; q < 3 * 11 * 4; q++) numbers[q] = (twr_real)any_double();
        ss.estimator = i % 3;
        ss.motor = i % 2 ? &m : NULL;
        m.inductive = i % 4 == 1;
        m.decay = (twr_real)0.1;
        ok &= twr_rollout_sensed(&p, &ctrl, &cfg, &ss, 3, x0, &out) == TWR_OK;
        for (q = 0; q < 3; q++) ok &= status[q] >= 0 && status[q] <= 3;
        for (q = 0; q < 3; q++) status_lanes[q] = status[q], end_lanes[q] = end[q];
        for (q = 0; q < 12; q++) fin_lanes[q] = fin[q];
        ok &= twr_rollout_sensed_scalar(&p, &ctrl, &cfg, &ss, 3, x0, &out) == TWR_OK;
        same &= !memcmp(status, status_lanes, sizeof status) &&
                !memcmp(end, end_lanes, sizeof end) && same_reals(fin, fin_lanes, 12);
    }
    check(ok, "sensed fuzz: rollouts end with a status", "sensed-fuzz", 300);
    check(same, "sensed fuzz: the lanes = the plain loop, bit for bit", "sensed-fuzz", 300);
}

int main(int argc, char **argv) {
    const char *dir = argc > 1 ? argv[1] : "../tests/vectors";
    if (argc > 2) tol = strtod(argv[2], NULL);
    if (argc > 3) max_cond = strtod(argv[3], NULL);
    if (argc > 4) growth = strtod(argv[4], NULL);
    if (argc > 5) fast_tol = strtod(argv[5], NULL);
    if (argc > 6) sincos_tol = strtod(argv[6], NULL);
    is_float = TWR_EXPECT_BITS == 32;
    test_precision();
    test_lfb_vectors(dir);
    test_lqr_vectors(dir);
    test_dynamics_vectors(dir);
    test_rollout_vectors(dir, "rollout.txt");
    test_reaction_vectors(dir);
    test_rollout_vectors(dir, "reaction_rollout.txt");
    test_metrics_vectors(dir);
    test_sensed_vectors(dir);
    test_rollout_consistency();
    test_metrics_carry();
    test_fast_consistency();
    test_sincos();
    test_errors();
    test_fuzz(200000);
    test_sensed_errors();
#ifndef TWR_TEST_NAME
#define TWR_TEST_NAME "double"
#endif
    printf("libtwr-%s: %d passed, %d failed\n", is_float ? "float" : TWR_TEST_NAME, n_pass,
           n_fail);
    return n_fail ? 1 : 0;
}
