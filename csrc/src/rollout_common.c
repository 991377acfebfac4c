/* Bookkeeping shared by the rollout kernels (see rollout_internal.h). */
#include <math.h>

#include "rollout_internal.h"

long twr_rollout_n_records(const twr_rollout_config *cfg) {
    if (cfg == NULL || cfg->n_steps < 1 || cfg->record_every < 1) return 0;
    return cfg->n_steps / cfg->record_every + 1;
}

int twr__rollout_check(const twr_params *plant, const twr_controller *ctrl,
                       const twr_rollout_config *cfg, const twr_real *x0, size_t n,
                       twr_rollout_output *out) {
    if (plant == NULL || ctrl == NULL || cfg == NULL || out == NULL || (x0 == NULL && n > 0))
        return TWR_ERR_NULL;
    if (ctrl->kind != TWR_CONTROLLER_LFB && ctrl->kind != TWR_CONTROLLER_LQR &&
        ctrl->kind != TWR_CONTROLLER_LFB_REACTION)
        return TWR_ERR_VARIANT;
    if (cfg->plant != TWR_PLANT_PAPER && cfg->plant != TWR_PLANT_REACTION) return TWR_ERR_CONFIG;
    if (!(twr__finite(cfg->dt) && cfg->dt > 0 && cfg->n_steps >= 1 && cfg->record_every >= 1 &&
          cfg->hold_steps >= 0 && twr__finite(cfg->speed_ref) && twr__finite(cfg->torque_limit) &&
          cfg->torque_limit >= 0 && twr__finite(cfg->fall_angle) && cfg->fall_angle > 0))
        return TWR_ERR_CONFIG;
    return TWR_OK;
}

twr__sink twr__make_sink(const twr_rollout_config *cfg, twr_rollout_output *out,
                         const twr_params *plant, const twr_controller *ctrl) {
    twr__sink s;
    s.out = out;
    s.n_rec = twr_rollout_n_records(cfg);
    s.rec = cfg->record_every;
    s.hold = cfg->hold_steps;
    s.n_steps = cfg->n_steps;
    s.limit = cfg->torque_limit;
    s.fall = cfg->fall_angle;
    s.dt = cfg->dt;
    s.ref = cfg->speed_ref;
    s.plant = plant;
    s.ctrl = ctrl;
    s.reaction = cfg->plant == TWR_PLANT_REACTION;
    return s;
}

/* ------------------------------------------------ metrics accumulated at every step */

void twr__acc_init(twr__acc *a) {
    twr__trap z = {0, 0, 0, 0};
    twr__settle e = {0, 0, (twr_real)NAN, 0};
    a->ise_pitch = a->ise_speed = a->energy = z;
    a->pitch = a->speed = e;
    a->peak_pitch = a->peak_speed = a->peak_err = a->peak_torque = a->past = 0;
    a->sign = 0;
    a->span = 0;
    a->v_start = a->v_prev = a->v_max = (twr_real)NAN;
    a->v_rise = -(twr_real)INFINITY;
    a->demand = a->normal_min = a->liftoff = (twr_real)NAN;
    a->torque_prev = (twr_real)NAN;
    a->variation = 0;
    a->speed_abs = (twr_real)NAN;
    a->stiff = 0;
    a->last = -1;
    a->has_state = 0;
    a->base = 0;
}

/* The carry row's slots: the steps run, then the accumulator's fields in a fixed order. */
enum {
    C_STEPS, C_HAS, C_SIGN, C_SPAN, C_PEAKS, C_PAST = C_PEAKS + 4, C_TRAPS,
    C_SETTLES = C_TRAPS + 12, /* three trapezoids of 4, then two settling bands of 4 */
    C_EXTRAS = C_SETTLES + 8, /* the extras: N_EXTRAS values, then the last step counted */
    N_EXTRAS = 11
};

static void trap_io(twr__trap *r, twr_real *c, int out) {
    if (out) {
        c[0] = r->sum, c[1] = r->t, c[2] = r->f, c[3] = (twr_real)r->has;
    } else {
        r->sum = c[0], r->t = c[1], r->f = c[2], r->has = c[3] != 0;
    }
}

static void settle_io(twr__settle *e, twr_real *c, int out) {
    if (out) {
        c[0] = e->first, c[1] = e->peak, c[2] = e->when, c[3] = (twr_real)e->has;
    } else {
        e->first = c[0], e->peak = c[1], e->when = c[2], e->has = c[3] != 0;
    }
}

/* Member i's accumulator to (out) or from its carry row; steps: the steps run in all. */
static void acc_io(const twr__sink *s, size_t i, twr__acc *a, int out, long steps) {
    twr_real *c = s->out->metrics_carry + i * TWR_N_CARRY, *pk[4], *ex[N_EXTRAS];
    int q;
    pk[0] = &a->peak_pitch, pk[1] = &a->peak_speed, pk[2] = &a->peak_err, pk[3] = &a->peak_torque;
    ex[0] = &a->v_start, ex[1] = &a->v_prev, ex[2] = &a->v_max, ex[3] = &a->v_rise;
    ex[4] = &a->demand, ex[5] = &a->normal_min, ex[6] = &a->liftoff;
    ex[7] = &a->torque_prev, ex[8] = &a->variation, ex[9] = &a->speed_abs, ex[10] = &a->stiff;
    if (out) {
        c[C_STEPS] = (twr_real)steps, c[C_HAS] = (twr_real)a->has_state, c[C_SIGN] = a->sign;
        c[C_SPAN] = a->span, c[C_PAST] = a->past;
        for (q = 0; q < 4; q++) c[C_PEAKS + q] = *pk[q];
        for (q = 0; q < N_EXTRAS; q++) c[C_EXTRAS + q] = *ex[q];
        c[C_EXTRAS + N_EXTRAS] = (twr_real)a->last;
    } else {
        a->base = (long)c[C_STEPS], a->has_state = c[C_HAS] != 0, a->sign = c[C_SIGN];
        a->span = c[C_SPAN], a->past = c[C_PAST];
        for (q = 0; q < 4; q++) *pk[q] = c[C_PEAKS + q];
        for (q = 0; q < N_EXTRAS; q++) *ex[q] = c[C_EXTRAS + q];
        a->last = (long)c[C_EXTRAS + N_EXTRAS];
    }
    trap_io(&a->ise_pitch, c + C_TRAPS, out);
    trap_io(&a->ise_speed, c + C_TRAPS + 4, out);
    trap_io(&a->energy, c + C_TRAPS + 8, out);
    settle_io(&a->pitch, c + C_SETTLES, out);
    settle_io(&a->speed, c + C_SETTLES + 4, out);
}

/* Member i's accumulator at its start: afresh, or continued from a carry row that holds one. */
static void acc_start(const twr__sink *s, size_t i, twr__acc *a) {
    twr__acc_init(a);
    if (s->out->metrics != NULL && s->out->metrics_carry != NULL &&
        s->out->metrics_carry[i * TWR_N_CARRY + C_HAS] != 0)
        acc_io(s, i, a, 0, 0);
}

static void trap_add(twr__trap *r, twr_real t, twr_real f) {
    if (r->has) r->sum += TWR_R(0.5) * (t - r->t) * (r->f + f);
    r->t = t;
    r->f = f;
    r->has = 1;
}

static twr_real rmax(twr_real a, twr_real b) { return b > a ? b : a; }

static int is_nan(twr_real v) { return v != v; }

/* np.fmax and np.fmin: the other one where one is NaN */
static twr_real rfmax(twr_real a, twr_real b) { return is_nan(a) ? b : (b > a ? b : a); }
static twr_real rfmin(twr_real a, twr_real b) { return is_nan(a) ? b : (b < a ? b : a); }

/* The law's V at x (StepAccumulator._add_lyapunov): a non-finite V is not counted. */
static void lyapunov_add(const twr__sink *s, twr__acc *a, const twr_real x[4], twr_real sn,
                         twr_real cs) {
    twr_real v;
    if (s->ctrl == NULL) return;
    v = twr__controller_v_sc(s->ctrl, x, s->ref, sn, cs);
    if (!twr__finite(v)) return;
    if (is_nan(a->v_start)) {
        a->v_start = v;
    } else {
        twr_real rise = is_nan(a->v_prev) ? -(twr_real)INFINITY : v - a->v_prev;
        a->v_rise = rmax(a->v_rise, rise);
    }
    a->v_max = rfmax(a->v_max, v);
    a->v_prev = v;
}

/* The no-slip contact forces at x under the torque (twr.hardware.contact.contact_forces)
 * and their metrics (StepAccumulator._add_contact). */
static void contact_add(const twr__sink *s, twr__acc *a, twr_real t, const twr_real x[4],
                        twr_real torque, twr_real sn, twr_real cs) {
    const twr_params *p = s->plant;
    twr_real xdd, tdd, thd = x[TWR_THETADOT], f_t, f_n, demand;
    if (p == NULL) return;
    twr__accel(p, s->reaction, sn, cs, thd, torque, &xdd, &tdd);
    f_t = (p->M + p->m) * xdd + p->M * p->l * (cs * tdd - sn * thd * thd);
    f_n = (p->M + p->m) * p->g - p->M * p->l * (sn * tdd + cs * thd * thd);
    demand = f_n > 0 ? TWR_FABS(f_t) / f_n : (twr_real)INFINITY;
    a->demand = rfmax(a->demand, demand);
    a->normal_min = rfmin(a->normal_min, f_n);
    if (!(f_n > 0) && is_nan(a->liftoff)) a->liftoff = t;
}

static void settle_add(twr__settle *e, twr_real t, twr_real err) {
    twr_real size;
    if (!e->has) e->first = err;
    e->has = 1;
    e->peak = rmax(e->peak, err);
    size = e->first > 0 ? e->first : e->peak;
    if (err > TWR_R(0.02) * size)
        e->when = (twr_real)NAN;
    else if (e->when != e->when)
        e->when = t;
}

void twr__acc_add(const twr__sink *s, twr__acc *a, long k, const twr_real x[4], twr_real torque,
                  int with_torque) {
    twr_real sn, cs;
    if (a == NULL || s->out->metrics == NULL) return;
    twr__sincos(x[TWR_THETA], &sn, &cs);
    twr__acc_add_sc(s, a, k, x, torque, with_torque, sn, cs);
}

void twr__acc_add_sc(const twr__sink *s, twr__acc *a, long k, const twr_real x[4],
                     twr_real torque, int with_torque, twr_real sn, twr_real cs) {
    twr_real t, th, sp, err;
    if (a == NULL || s->out->metrics == NULL) return;
    t = (twr_real)(a->base + k) * s->dt; /* the step's time in the whole run */
    if (!(twr__finite(x[0]) & twr__finite(x[1]) & twr__finite(x[2]) & twr__finite(x[3]))) return;
    if (a->base + k == a->last) return; /* a chunk's first state: its last one, counted */
    a->last = a->base + k;
    th = x[TWR_THETA];
    sp = x[TWR_XDOT];
    err = TWR_FABS(sp - s->ref);
    trap_add(&a->ise_pitch, t, th * th);
    trap_add(&a->ise_speed, t, err * err);
    a->peak_pitch = rmax(a->peak_pitch, TWR_FABS(th));
    a->peak_speed = rmax(a->peak_speed, TWR_FABS(sp));
    a->peak_err = rmax(a->peak_err, err);
    if (!a->has_state) a->sign = th > 0 ? TWR_R(1.0) : (th < 0 ? TWR_R(-1.0) : TWR_R(0.0));
    a->past = rmax(a->past, -a->sign * th);
    settle_add(&a->pitch, t, TWR_FABS(th));
    settle_add(&a->speed, t, err);
    if (err > (twr_real)TWR_SPEED_BAND) /* the absolute band: after the last step outside */
        a->speed_abs = (twr_real)NAN;
    else if (is_nan(a->speed_abs))
        a->speed_abs = t;
    a->span = t;
    a->has_state = 1;
    lyapunov_add(s, a, x, sn, cs);
    if (with_torque && twr__finite(torque)) {
        trap_add(&a->energy, t, torque * torque);
        a->peak_torque = rmax(a->peak_torque, TWR_FABS(torque));
        a->variation += is_nan(a->torque_prev) ? TWR_R(0.0) : TWR_FABS(torque - a->torque_prev);
        a->torque_prev = torque;
        contact_add(s, a, t, x, torque, sn, cs);
    }
}

/* Member i's metrics into its output row (NaN where nothing was counted). */
static void acc_write(const twr__sink *s, size_t i, const twr__acc *a, long end_step) {
    twr_real *m, nan = (twr_real)NAN;
    int q;
    if (s->out->metrics == NULL) return;
    m = s->out->metrics + i * TWR_N_METRICS;
    if (a != NULL && s->out->metrics_carry != NULL) {
        twr__acc c = *a;
        acc_io(s, i, &c, 1, a->base + end_step);
    }
    if (a == NULL || !a->has_state) {
        for (q = 0; q < TWR_N_METRICS; q++) m[q] = nan;
        return;
    }
    m[TWR_METRIC_ISE_PITCH] = a->ise_pitch.sum;
    m[TWR_METRIC_ISE_SPEED_ERROR] = a->ise_speed.sum;
    m[TWR_METRIC_TORQUE_ENERGY] = a->energy.sum;
    m[TWR_METRIC_PEAK_PITCH] = a->peak_pitch;
    m[TWR_METRIC_PEAK_SPEED] = a->peak_speed;
    m[TWR_METRIC_PEAK_SPEED_ERROR] = a->peak_err;
    m[TWR_METRIC_PEAK_TORQUE] = a->energy.has ? a->peak_torque : nan;
    m[TWR_METRIC_PITCH_PAST] = a->past;
    m[TWR_METRIC_SETTLING_PITCH] = a->pitch.when;
    m[TWR_METRIC_SETTLING_SPEED] = a->speed.when;
    m[TWR_METRIC_SPAN] = a->span;
    m[TWR_METRIC_LYAPUNOV_MAX_RATIO] = a->v_start > 0 ? a->v_max / a->v_start : nan;
    m[TWR_METRIC_LYAPUNOV_MAX_RISE] = twr__finite(a->v_rise) ? a->v_rise : nan;
    m[TWR_METRIC_PEAK_FRICTION] = a->demand;
    m[TWR_METRIC_MIN_NORMAL] = a->normal_min;
    m[TWR_METRIC_LIFTOFF] = a->liftoff;
    m[TWR_METRIC_SETTLING_SPEED_ABS] = a->speed_abs;
    m[TWR_METRIC_TORQUE_VARIATION] = a->energy.has ? a->variation : nan;
    m[TWR_METRIC_STIFF_STEPS] = a->stiff;
}

void twr__member_begin(const twr__sink *s, size_t i) {
    long j;
    int q;
    if (s->out->states)
        for (j = 0; j < s->n_rec; j++)
            for (q = 0; q < TWR_STATE_SIZE; q++)
                s->out->states[((size_t)i * s->n_rec + j) * 4 + q] = (twr_real)NAN;
    if (s->out->torques)
        for (j = 0; j < s->n_rec; j++) s->out->torques[(size_t)i * s->n_rec + j] = (twr_real)NAN;
    if (s->out->saturated)
        for (j = 0; j < s->n_rec; j++) s->out->saturated[(size_t)i * s->n_rec + j] = 0;
}

void twr__record(const twr__sink *s, size_t i, long k, const twr_real x[4], twr_real torque,
                 twr_real sat, int with_torque) {
    size_t j;
    int q;
    if (k % s->rec != 0) return;
    j = (size_t)i * s->n_rec + (size_t)(k / s->rec);
    if (s->out->states)
        for (q = 0; q < TWR_STATE_SIZE; q++) s->out->states[j * 4 + q] = x[q];
    if (with_torque) {
        if (s->out->torques) s->out->torques[j] = torque;
        if (s->out->saturated) s->out->saturated[j] = sat != 0;
    }
}

void twr__member_end(const twr__sink *s, size_t i, twr_sim_status status, long end_step,
                     const twr_real x[4], const twr__acc *a) {
    int q;
    acc_write(s, i, a, end_step);
    if (s->out->status) s->out->status[i] = (int)status;
    if (s->out->end_step) s->out->end_step[i] = end_step;
    if (s->out->final_state)
        for (q = 0; q < TWR_STATE_SIZE; q++) s->out->final_state[(size_t)i * 4 + q] = x[q];
}

int twr__lane_after_step(const twr__sink *s, size_t i, long k, const twr_real x[4],
                         twr_real bad, twr_real term, twr_real cs, twr_real torque,
                         twr_real sat, long *rec_left, const twr__acc *a) {
    if (bad != 0) { /* a stage failed: the member ends with its status, in its state before the step */
        twr__member_end(s, i, twr__sim_code(bad), k - 1, x, a);
    } else if (term != 0) {
        twr__record(s, i, k, x, 0, 0, 0);
        twr__member_end(s, i, twr__end_status(s, a, (twr_sim_status)(int)term), k, x, a);
    } else if (cs != 0) {
        twr__record(s, i, k, x, 0, 0, 0);
        twr__member_end(s, i, twr__sim_code(cs), k, x, a);
    } else {
        if (*rec_left == 0) {
            twr__record(s, i, k, x, torque, sat, 1);
            *rec_left = s->rec;
        }
        if (k != s->n_steps) return 0;
        twr__member_end(s, i, TWR_SIM_COMPLETED, k, x, a);
    }
    return 1;
}

twr_sim_status twr__terminal(const twr_real x[4], twr_real fall) {
    int finite = twr__finite(x[TWR_X]) & twr__finite(x[TWR_XDOT]) & twr__finite(x[TWR_THETA]) &
                 twr__finite(x[TWR_THETADOT]);
    if (!finite) return TWR_SIM_NONFINITE;
    return TWR_FABS(x[TWR_THETA]) >= fall ? TWR_SIM_FELL : TWR_SIM_COMPLETED;
}

twr_sim_status twr__sim_code(twr_real ctrl_status) {
    return ctrl_status == (twr_real)TWR_CTRL_NONFINITE ? TWR_SIM_NONFINITE : TWR_SIM_SINGULAR;
}

twr_real twr__control_point(const twr_controller *c, const twr_real x[4], twr_real speed_ref,
                            twr_real limit, twr_real *sat, twr_real *status) {
    twr_real torque;
    status[0] = (twr_real)twr_control(c, x, speed_ref, &torque);
    return twr__saturate(torque, limit, sat);
}

void twr__member_open(const twr__sink *s, size_t i, twr__acc *a) {
    twr__member_begin(s, i);
    acc_start(s, i, a);
}

int twr__member_start(const twr__sink *s, const twr_controller *c, twr_real speed_ref,
                      size_t i, const twr_real x[4], twr_real *torque, twr_real *sat,
                      twr__acc *a) {
    twr_real status;
    twr_sim_status st;
    twr__member_begin(s, i);
    if (a) acc_start(s, i, a);
    st = twr__terminal(x, s->fall);
    if (st != TWR_SIM_COMPLETED) {
        twr__record(s, i, 0, x, 0, 0, 0);
        twr__acc_add(s, a, 0, x, 0, 0);
        twr__member_end(s, i, st, 0, x, a);
        return 0;
    }
    *torque = twr__control_point(c, x, speed_ref, s->limit, sat, &status);
    if (status != (twr_real)TWR_CTRL_OK) {
        twr__record(s, i, 0, x, 0, 0, 0);
        twr__acc_add(s, a, 0, x, 0, 0);
        twr__member_end(s, i, twr__sim_code(status), 0, x, a);
        return 0;
    }
    twr__record(s, i, 0, x, *torque, *sat, 1);
    twr__acc_add(s, a, 0, x, *torque, 1);
    return 1;
}
