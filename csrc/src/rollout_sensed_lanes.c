/*
 * twr_rollout_sensed(): the sampled loop with the hardware (rollout_sensed.c) with members in
 * TWR_SENSED_LANES lanes, structure of arrays, so that the compiler vectorises across members
 * what every member does at every step: the RK4 stages with the motors, the continuous law,
 * the step metrics and, at the control instants, the Kalman filter. Each lane keeps its own
 * member's random numbers, estimator, delay line and step counter; a lane whose member ends
 * takes the next member at once. Every operation is that of twr_rollout_sensed_scalar() in
 * its order (the shared pieces are in sensed_internal.h), so the two give the same bits.
 *
 * A step k of the lanes is two passes, as one member's step in the scalar loop:
 *   top (state x_k): the law's output (a sample when due, or the continuous law), the torque
 *     applied at x_k, its metrics, then the rare events (a status that ends the member, a
 *     record, the horizon) lane by lane; a lane that ends takes its next member, whose top
 *     pass runs at once for that lane alone;
 *   step: the RK4 step of every lane, its stiffness, the winding current and the terminal
 *     test, then the ends at k + 1 lane by lane (a lane that takes a new member starts it at
 *     the next top pass).
 */
#include "sensed_internal.h"

#ifndef TWR_SENSED_LANES
#define TWR_SENSED_LANES 8
#endif
#define NL TWR_SENSED_LANES

/* A lane's step metrics as rows of the lanes (the fields of twr__acc; flags as 0 or 1). */
enum {
    M_ISE_PITCH = 0,             /* trapezoids: sum, previous time, previous value, has */
    M_ISE_SPEED = 4,
    M_ENERGY = 8,
    M_SETTLE_PITCH = 12,         /* settling bands: first, peak, when, has */
    M_SETTLE_SPEED = 16,
    M_PEAK_PITCH = 20,
    M_PEAK_SPEED,
    M_PEAK_ERR,
    M_PEAK_TORQUE,
    M_PAST,
    M_SIGN,
    M_SPAN,
    M_V_START,
    M_V_PREV,
    M_V_MAX,
    M_V_RISE,
    M_DEMAND,
    M_NORMAL_MIN,
    M_LIFTOFF,
    M_TORQUE_PREV,
    M_VARIATION,
    M_SPEED_ABS,
    M_STIFF,
    M_HAS_STATE,
    M_ROWS
};

typedef struct sl_lanes {
    twr_real x[TWR_STATE_SIZE][NL];      /* state x_k of each lane */
    twr_real sx[NL], cx[NL];             /* sin and cos of its pitch */
    twr_real cmd[NL], sat[NL], st[NL];   /* the output held (command, flag, status) */
    twr_real current[NL];                /* an inductive motor's winding current, A */
    twr_real now[NL], limited[NL];       /* the torque applied at x_k, its current-limit flag */
    twr_real bad[NL], term[NL];          /* after a step: a stage failed; terminal status */
    twr_real kt[NL];                     /* k as twr_real (the metrics' time is kt dt) */
    twr_real m[M_ROWS][NL];              /* step metrics */
    long k[NL], hold_left[NL], rec_left[NL], head[NL];
    size_t member[NL];
    int active[NL];
    twr_estimator_state est[NL];
    twr_real line[NL][3 * TWR_SENSED_MAX_LANE_DELAY]; /* delay lines */
} sl_lanes;

/* The run's settings (the plant, the law and the motor copied, so that the lane loops see
 * them apart from the lanes they write). */
typedef struct sl_run {
    twr_params p;
    twr_controller c;
    twr_motor motor_copy;
    const twr_motor *motor; /* &motor_copy, or NULL without a motor */
    const twr_sensed *ss;
    twr__plant_fn f;
    twr__sink s;
    twr__lfb_k kk;
    twr_real ref, qp_ref;
    int kind, reaction, metrics, continuous;
    const twr_real *x0;
    size_t n, next;
} sl_run;

/* ------------------------------------------------------------ metrics, lane by lane */

static void acc_to_lane(sl_lanes *ln, int l, const twr__acc *a) {
    const twr__trap *tr[3];
    const twr__settle *se[2];
    const twr_real *v[] = {&a->peak_pitch, &a->peak_speed, &a->peak_err, &a->peak_torque,
                           &a->past, &a->sign, &a->span, &a->v_start, &a->v_prev, &a->v_max,
                           &a->v_rise, &a->demand, &a->normal_min, &a->liftoff,
                           &a->torque_prev, &a->variation, &a->speed_abs, &a->stiff};
    int q;
    tr[0] = &a->ise_pitch, tr[1] = &a->ise_speed, tr[2] = &a->energy;
    se[0] = &a->pitch, se[1] = &a->speed;
    for (q = 0; q < 3; q++) {
        ln->m[4 * q][l] = tr[q]->sum, ln->m[4 * q + 1][l] = tr[q]->t;
        ln->m[4 * q + 2][l] = tr[q]->f, ln->m[4 * q + 3][l] = (twr_real)tr[q]->has;
    }
    for (q = 0; q < 2; q++) {
        ln->m[M_SETTLE_PITCH + 4 * q][l] = se[q]->first;
        ln->m[M_SETTLE_PITCH + 4 * q + 1][l] = se[q]->peak;
        ln->m[M_SETTLE_PITCH + 4 * q + 2][l] = se[q]->when;
        ln->m[M_SETTLE_PITCH + 4 * q + 3][l] = (twr_real)se[q]->has;
    }
    for (q = 0; q <= M_STIFF - M_PEAK_PITCH; q++) ln->m[M_PEAK_PITCH + q][l] = *v[q];
    ln->m[M_HAS_STATE][l] = (twr_real)a->has_state;
}

/* Lane l's metrics as a twr__acc (the last step counted: the lane's k). */
static void lane_to_acc(const sl_lanes *ln, int l, twr__acc *a) {
    twr__trap *tr[3];
    twr__settle *se[2];
    twr_real *v[] = {&a->peak_pitch, &a->peak_speed, &a->peak_err, &a->peak_torque, &a->past,
                     &a->sign, &a->span, &a->v_start, &a->v_prev, &a->v_max, &a->v_rise,
                     &a->demand, &a->normal_min, &a->liftoff, &a->torque_prev, &a->variation,
                     &a->speed_abs, &a->stiff};
    int q;
    tr[0] = &a->ise_pitch, tr[1] = &a->ise_speed, tr[2] = &a->energy;
    se[0] = &a->pitch, se[1] = &a->speed;
    for (q = 0; q < 3; q++) {
        tr[q]->sum = ln->m[4 * q][l], tr[q]->t = ln->m[4 * q + 1][l];
        tr[q]->f = ln->m[4 * q + 2][l], tr[q]->has = ln->m[4 * q + 3][l] != 0;
    }
    for (q = 0; q < 2; q++) {
        se[q]->first = ln->m[M_SETTLE_PITCH + 4 * q][l];
        se[q]->peak = ln->m[M_SETTLE_PITCH + 4 * q + 1][l];
        se[q]->when = ln->m[M_SETTLE_PITCH + 4 * q + 2][l];
        se[q]->has = ln->m[M_SETTLE_PITCH + 4 * q + 3][l] != 0;
    }
    for (q = 0; q <= M_STIFF - M_PEAK_PITCH; q++) *v[q] = ln->m[M_PEAK_PITCH + q][l];
    a->has_state = ln->m[M_HAS_STATE][l] != 0;
    a->last = ln->k[l];
    a->base = 0;
}

/* The selections below are those of rollout_common.c's accumulator, branch-free: `on` says
 * whether the point counts (the scalar code returns early where it does not). */
TWR_LANE_INLINE twr_real sl_max(twr_real a, twr_real b) { return b > a ? b : a; }
TWR_LANE_INLINE int sl_nan(twr_real v) { return v != v; }
TWR_LANE_INLINE twr_real sl_fmax(twr_real a, twr_real b) {
    return sl_nan(a) ? b : (b > a ? b : a);
}
TWR_LANE_INLINE twr_real sl_fmin(twr_real a, twr_real b) {
    return sl_nan(a) ? b : (b < a ? b : a);
}

TWR_LANE_INLINE void sl_trap(twr_real m[][NL], int at, twr_real t, twr_real f, int on, int l) {
    twr_real sum = m[at][l], last_t = m[at + 1][l], last_f = m[at + 2][l], has = m[at + 3][l];
    twr_real grown = sum + TWR_R(0.5) * (t - last_t) * (last_f + f);
    m[at][l] = (on & (has != 0)) ? grown : sum;
    m[at + 1][l] = on ? t : last_t;
    m[at + 2][l] = on ? f : last_f;
    m[at + 3][l] = on ? TWR_R(1.0) : has;
}

TWR_LANE_INLINE void sl_settle(twr_real m[][NL], int at, twr_real t, twr_real err, int on,
                               int l) {
    twr_real first = m[at][l], peak = m[at + 1][l], when = m[at + 2][l], has = m[at + 3][l];
    twr_real first2 = has != 0 ? first : err, peak2 = sl_max(peak, err);
    twr_real size = first2 > 0 ? first2 : peak2;
    twr_real when2 = err > TWR_R(0.02) * size ? (twr_real)NAN : (when != when ? t : when);
    m[at][l] = on ? first2 : first;
    m[at + 1][l] = on ? peak2 : peak;
    m[at + 2][l] = on ? when2 : when;
    m[at + 3][l] = on ? TWR_R(1.0) : has;
}

TWR_LANE_INLINE void sl_set(twr_real m[][NL], int at, int on, twr_real v, int l) {
    m[at][l] = on ? v : m[at][l];
}

/* 1 when lane l's state x_k is finite (the scalar accumulator counts only those). */
TWR_LANE_INLINE int sl_counts(const sl_lanes *restrict ln, int l) {
    return twr__finite(ln->x[TWR_X][l]) & twr__finite(ln->x[TWR_XDOT][l]) &
           twr__finite(ln->x[TWR_THETA][l]) & twr__finite(ln->x[TWR_THETADOT][l]);
}

/* twr__acc_add_sc() of lane l's state x_k, in three parts (each a loop over the lanes that
 * the compiler vectorises): the state's integrals, peaks and settling times, */
TWR_LANE_INLINE void sl_acc_state(sl_lanes *restrict ln, const sl_run *restrict r, int l) {
    twr_real(*m)[NL] = ln->m;
    twr_real th = ln->x[TWR_THETA][l], sp = ln->x[TWR_XDOT][l];
    twr_real t = ln->kt[l] * r->s.dt, err, sign;
    int on = sl_counts(ln, l);
    err = TWR_FABS(sp - r->ref);
    sl_trap(m, M_ISE_PITCH, t, th * th, on, l);
    sl_trap(m, M_ISE_SPEED, t, err * err, on, l);
    sl_set(m, M_PEAK_PITCH, on, sl_max(m[M_PEAK_PITCH][l], TWR_FABS(th)), l);
    sl_set(m, M_PEAK_SPEED, on, sl_max(m[M_PEAK_SPEED][l], TWR_FABS(sp)), l);
    sl_set(m, M_PEAK_ERR, on, sl_max(m[M_PEAK_ERR][l], err), l);
    sign = m[M_HAS_STATE][l] != 0 ? m[M_SIGN][l]
                                  : (th > 0 ? TWR_R(1.0) : (th < 0 ? TWR_R(-1.0) : TWR_R(0.0)));
    sl_set(m, M_SIGN, on, sign, l);
    sl_set(m, M_PAST, on, sl_max(m[M_PAST][l], -sign * th), l);
    sl_settle(m, M_SETTLE_PITCH, t, TWR_FABS(th), on, l);
    sl_settle(m, M_SETTLE_SPEED, t, err, on, l);
    sl_set(m, M_SPEED_ABS, on,
           err > (twr_real)TWR_SPEED_BAND ? (twr_real)NAN
                                          : (sl_nan(m[M_SPEED_ABS][l]) ? t : m[M_SPEED_ABS][l]),
           l);
    sl_set(m, M_SPAN, on, t, l);
    sl_set(m, M_HAS_STATE, on, TWR_R(1.0), l);
}

/* the law's V (lyapunov_add), */
TWR_LANE_INLINE void sl_acc_lyapunov(sl_lanes *restrict ln, const sl_run *restrict r, int kind,
                                     int l) {
    twr_real(*m)[NL] = ln->m;
    twr_real xl[4], v, rise;
    int von, first;
    xl[0] = ln->x[0][l], xl[1] = ln->x[1][l], xl[2] = ln->x[2][l], xl[3] = ln->x[3][l];
    v = kind == TWR_CONTROLLER_LQR ? twr__lqr_cost(&r->c, xl, r->ref)
        : kind == TWR_CONTROLLER_LFB_REACTION
            ? twr__lfb_reaction_v1_sc(&r->c.lfb_reaction, xl, r->ref, ln->cx[l])
            : twr__lfb_v1_sc(&r->c.lfb, xl, r->ref, ln->cx[l]);
    von = sl_counts(ln, l) & twr__finite(v);
    first = sl_nan(m[M_V_START][l]);
    rise = sl_nan(m[M_V_PREV][l]) ? -(twr_real)INFINITY : v - m[M_V_PREV][l];
    sl_set(m, M_V_RISE, von & !first, sl_max(m[M_V_RISE][l], rise), l);
    sl_set(m, M_V_START, von & first, v, l);
    sl_set(m, M_V_MAX, von, sl_fmax(m[M_V_MAX][l], v), l);
    sl_set(m, M_V_PREV, von, v, l);
}

/* and the torque applied from x_k with the contact forces (contact_add; nothing where the
 * law failed). */
TWR_LANE_INLINE void sl_acc_torque(sl_lanes *restrict ln, const sl_run *restrict r, int reaction,
                                   int l) {
    twr_real(*m)[NL] = ln->m;
    const twr_params *p = &r->p;
    twr_real thd = ln->x[TWR_THETADOT][l], sn = ln->sx[l], cs = ln->cx[l];
    twr_real t = ln->kt[l] * r->s.dt, xdd, tdd, f_t, f_n, demand;
    twr_real torque = ln->st[l] == 0 ? ln->now[l] : TWR_R(0.0);
    int ton = sl_counts(ln, l) & (ln->st[l] == 0) & twr__finite(torque);
    sl_trap(m, M_ENERGY, t, torque * torque, ton, l);
    sl_set(m, M_PEAK_TORQUE, ton, sl_max(m[M_PEAK_TORQUE][l], TWR_FABS(torque)), l);
    sl_set(m, M_VARIATION, ton,
           m[M_VARIATION][l] + (sl_nan(m[M_TORQUE_PREV][l])
                                    ? TWR_R(0.0)
                                    : TWR_FABS(torque - m[M_TORQUE_PREV][l])),
           l);
    sl_set(m, M_TORQUE_PREV, ton, torque, l);
    twr__accel(p, reaction, sn, cs, thd, torque, &xdd, &tdd);
    f_t = (p->M + p->m) * xdd + p->M * p->l * (cs * tdd - sn * thd * thd);
    f_n = (p->M + p->m) * p->g - p->M * p->l * (sn * tdd + cs * thd * thd);
    demand = TWR_FABS(f_t) / (f_n > 0 ? f_n : TWR_R(1.0)); /* no division by 0 */
    demand = f_n > 0 ? demand : (twr_real)INFINITY;
    sl_set(m, M_DEMAND, ton, sl_fmax(m[M_DEMAND][l], demand), l);
    sl_set(m, M_NORMAL_MIN, ton, sl_fmin(m[M_NORMAL_MIN][l], f_n), l);
    sl_set(m, M_LIFTOFF, ton & !(f_n > 0) & sl_nan(m[M_LIFTOFF][l]), t, l);
}

/* The metrics of lane l at x_k with the torque applied from it. */
TWR_LANE_INLINE void sl_acc_lane(sl_lanes *restrict ln, const sl_run *restrict r, int kind,
                                 int reaction, int l) {
    sl_acc_state(ln, r, l);
    sl_acc_lyapunov(ln, r, kind, l);
    sl_acc_torque(ln, r, reaction, l);
}

/* The metrics of every lane, part by part. */
TWR_LANE_INLINE void sl_acc_body(sl_lanes *restrict ln, const sl_run *restrict r, int kind,
                                 int reaction) {
    int l;
    for (l = 0; l < NL; l++) sl_acc_state(ln, r, l);
    for (l = 0; l < NL; l++) sl_acc_lyapunov(ln, r, kind, l);
    for (l = 0; l < NL; l++) sl_acc_torque(ln, r, reaction, l);
}

TWR_CLONES
static void sl_acc_all(sl_lanes *ln, const sl_run *r) {
    if (r->kind == TWR_CONTROLLER_LFB) {
        if (r->reaction) sl_acc_body(ln, r, TWR_CONTROLLER_LFB, 1);
        else sl_acc_body(ln, r, TWR_CONTROLLER_LFB, 0);
    } else if (r->kind == TWR_CONTROLLER_LFB_REACTION) {
        if (r->reaction) sl_acc_body(ln, r, TWR_CONTROLLER_LFB_REACTION, 1);
        else sl_acc_body(ln, r, TWR_CONTROLLER_LFB_REACTION, 0);
    } else {
        if (r->reaction) sl_acc_body(ln, r, TWR_CONTROLLER_LQR, 1);
        else sl_acc_body(ln, r, TWR_CONTROLLER_LQR, 0);
    }
}

static void sl_acc_one(sl_lanes *ln, const sl_run *r, int l) {
    sl_acc_lane(ln, r, r->kind, r->reaction, l);
}

/* ------------------------------------------------------------ the law and the motor */

/* The law at a state with sin s and cos c of its pitch, as twr__sensed_law() gives it. */
TWR_LANE_INLINE twr_real sl_law(const sl_run *r, int kind, int motor, twr_real x, twr_real xd,
                                twr_real th, twr_real td, twr_real s, twr_real c,
                                twr_real *sat, twr_real *st) {
    twr_real raw = kind == TWR_CONTROLLER_LFB
                       ? twr__lfb_eval(&r->kk, xd, th, td, x, s, c, r->qp_ref, st)
                   : kind == TWR_CONTROLLER_LFB_REACTION
                       ? twr__lfb_reaction_eval(&r->c.lfb_reaction, x, xd, th, td, s, c, r->ref,
                                                st)
                       : twr__lqr_eval(&r->c.lqr, x, xd, th, td, r->ref, st);
    raw = twr__saturate(raw, r->s.limit, sat);
    return twr__sensed_command(&r->p, motor ? &r->motor_copy : NULL, xd, td, raw, sat);
}

/* The torque applied at lane l's x_k from its held command. */
TWR_LANE_INLINE void sl_now_lane(sl_lanes *ln, const sl_run *r, int motor, int l) {
    ln->now[l] = twr__sensed_applied(&r->p, motor ? &r->motor_copy : NULL, ln->x[TWR_XDOT][l],
                                     ln->x[TWR_THETADOT][l], ln->cmd[l], ln->current[l],
                                     &ln->limited[l]);
}

/* The continuous law at lane l's x_k (held over no more than the step's first stage). */
TWR_LANE_INLINE void sl_law_lane(sl_lanes *ln, const sl_run *r, int kind, int motor, int l) {
    ln->cmd[l] = sl_law(r, kind, motor, ln->x[TWR_X][l], ln->x[TWR_XDOT][l],
                        ln->x[TWR_THETA][l], ln->x[TWR_THETADOT][l], ln->sx[l], ln->cx[l],
                        &ln->sat[l], &ln->st[l]);
}

TWR_LANE_INLINE void sl_top_body(sl_lanes *restrict ln, const sl_run *restrict r, int kind, int motor) {
    int l;
    if (r->continuous)
        for (l = 0; l < NL; l++) sl_law_lane(ln, r, kind, motor, l);
    for (l = 0; l < NL; l++) sl_now_lane(ln, r, motor, l);
}

/* The continuous law (when continuous) and the torque applied at x_k, every lane. */
TWR_CLONES
static void sl_top_all(sl_lanes *ln, const sl_run *r) {
    int motor = r->motor != NULL;
    if (r->kind == TWR_CONTROLLER_LFB) {
        if (motor) sl_top_body(ln, r, TWR_CONTROLLER_LFB, 1);
        else sl_top_body(ln, r, TWR_CONTROLLER_LFB, 0);
    } else if (r->kind == TWR_CONTROLLER_LFB_REACTION) {
        if (motor) sl_top_body(ln, r, TWR_CONTROLLER_LFB_REACTION, 1);
        else sl_top_body(ln, r, TWR_CONTROLLER_LFB_REACTION, 0);
    } else {
        if (motor) sl_top_body(ln, r, TWR_CONTROLLER_LQR, 1);
        else sl_top_body(ln, r, TWR_CONTROLLER_LQR, 0);
    }
}

/* The sample of lane l at x_k (its step k is a control instant): what the law sees, the
 * law's output queued in the lane's delay line, and the output that reaches the wheels. */
static void sl_sample_lane(sl_lanes *ln, const sl_run *r, int l) {
    twr_real x[4], seen[4];
    twr__held o;
    int q;
    for (q = 0; q < 4; q++) x[q] = ln->x[q][l];
    twr__sensed_seen(&r->p, r->f, r->ss, ln->member[l], ln->k[l] / r->s.hold, x, ln->cmd[l],
                     ln->current[l], &ln->est[l], seen);
    o = twr__sensed_law(&r->p, &r->c, r->motor, seen, r->ref, r->s.limit);
    o = twr__delay_push(ln->line[l], r->ss->delay_periods, &ln->head[l], o);
    ln->cmd[l] = o.cmd, ln->sat[l] = o.sat, ln->st[l] = o.st;
    ln->hold_left[l] = r->s.hold;
}

/* ------------------------------------------------------------ the RK4 step */

/* The held command at the stage state of every lane (the continuous law: there), the torque
 * applied there and the stage's derivative d from the state xs (sin sn, cos cn). */
TWR_LANE_INLINE void sl_stage(sl_lanes *restrict ln, const sl_run *restrict r, int continuous, int kind,
                              int reaction, int motor, twr_real xs[][NL], const twr_real *sn,
                              const twr_real *cn, twr_real d[][NL], twr_real *stage_st) {
    int l;
    for (l = 0; l < NL; l++) {
        twr_real cmd = ln->cmd[l], sat = 0, st = 0, limited;
        twr_real torque;
        if (continuous)
            cmd = sl_law(r, kind, motor, xs[TWR_X][l], xs[TWR_XDOT][l], xs[TWR_THETA][l],
                         xs[TWR_THETADOT][l], sn[l], cn[l], &sat, &st);
        torque = twr__sensed_applied(&r->p, motor ? &r->motor_copy : NULL, xs[TWR_XDOT][l],
                                     xs[TWR_THETADOT][l], cmd, ln->current[l], &limited);
        d[TWR_X][l] = xs[TWR_XDOT][l];
        d[TWR_THETA][l] = xs[TWR_THETADOT][l];
        twr__accel(&r->p, reaction, sn[l], cn[l], xs[TWR_THETADOT][l], torque, &d[TWR_XDOT][l],
                   &d[TWR_THETADOT][l]);
        stage_st[l] = st;
    }
}

TWR_LANE_INLINE void sl_sincos(const twr_real *th, twr_real *restrict sn, twr_real *restrict cn) {
    int l;
    for (l = 0; l < NL; l++) twr__sincos(th[l], &sn[l], &cn[l]);
}

/* One RK4 step of every lane from x_k (rollout_sensed.c's member loop, lane by lane). */
TWR_LANE_INLINE void sl_step_body(sl_lanes *restrict ln, const sl_run *restrict r, int continuous, int kind,
                                  int reaction, int motor) {
    twr_real d1[4][NL], d2[4][NL], d3[4][NL], d4[4][NL], xs[4][NL], sn[NL], cn[NL];
    twr_real s2[NL], s3[NL], s4[NL];
    twr_real dt = r->s.dt, h2 = TWR_R(0.5) * dt, h6 = dt / TWR_R(6.0);
    int l, q;
    for (l = 0; l < NL; l++) { /* d1: the torque applied at x_k */
        d1[TWR_X][l] = ln->x[TWR_XDOT][l];
        d1[TWR_THETA][l] = ln->x[TWR_THETADOT][l];
        twr__accel(&r->p, reaction, ln->sx[l], ln->cx[l], ln->x[TWR_THETADOT][l], ln->now[l],
                   &d1[TWR_XDOT][l], &d1[TWR_THETADOT][l]);
    }
    for (q = 0; q < 4; q++)
        for (l = 0; l < NL; l++) xs[q][l] = ln->x[q][l] + h2 * d1[q][l];
    sl_sincos(xs[TWR_THETA], sn, cn);
    sl_stage(ln, r, continuous, kind, reaction, motor, xs, sn, cn, d2, s2);
    for (q = 0; q < 4; q++)
        for (l = 0; l < NL; l++) xs[q][l] = ln->x[q][l] + h2 * d2[q][l];
    sl_sincos(xs[TWR_THETA], sn, cn);
    sl_stage(ln, r, continuous, kind, reaction, motor, xs, sn, cn, d3, s3);
    for (q = 0; q < 4; q++)
        for (l = 0; l < NL; l++) xs[q][l] = ln->x[q][l] + dt * d3[q][l];
    sl_sincos(xs[TWR_THETA], sn, cn);
    sl_stage(ln, r, continuous, kind, reaction, motor, xs, sn, cn, d4, s4);
    if (r->metrics) { /* the step's own stiffness estimate (twr__stiff_step) */
        twr_real num[NL], den[NL], xx[NL], dd[NL];
        for (l = 0; l < NL; l++) num[l] = den[l] = xx[l] = dd[l] = 0;
        for (q = 0; q < 4; q++)
            for (l = 0; l < NL; l++) {
                twr_real u = d3[q][l] - d2[q][l], v = d2[q][l] - d1[q][l];
                num[l] += u * u;
                den[l] += v * v;
                xx[l] += ln->x[q][l] * ln->x[q][l];
                dd[l] += d1[q][l] * d1[q][l];
            }
        for (l = 0; l < NL; l++)
            ln->m[M_STIFF][l] += (twr_real)twr__stiff_rule(num[l], den[l], xx[l], dd[l], dt);
    }
    for (l = 0; l < NL; l++) { /* the first failed stage of the continuous law */
        ln->bad[l] = s2[l] != 0 ? s2[l] : (s3[l] != 0 ? s3[l] : s4[l]);
        if (motor) { /* an inductive motor's current, at x_k, held over the step */
            twr_real target = twr__motor_steady_current(
                &r->motor_copy, ln->cmd[l],
                twr__wheel_speed(&r->p, ln->x[TWR_XDOT][l], ln->x[TWR_THETADOT][l]));
            twr_real next = target + (ln->current[l] - target) * r->motor_copy.decay;
            ln->current[l] = r->motor_copy.inductive ? next : ln->current[l];
        }
    }
    for (q = 0; q < 4; q++)
        for (l = 0; l < NL; l++) {
            twr_real xn = ln->x[q][l] + h6 * (d1[q][l] + TWR_R(2.0) * d2[q][l] +
                                              TWR_R(2.0) * d3[q][l] + d4[q][l]);
            ln->x[q][l] = ln->bad[l] != 0 ? ln->x[q][l] : xn;
        }
    for (l = 0; l < NL; l++) {
        int finite = twr__finite(ln->x[TWR_X][l]) & twr__finite(ln->x[TWR_XDOT][l]) &
                     twr__finite(ln->x[TWR_THETA][l]) & twr__finite(ln->x[TWR_THETADOT][l]);
        twr_real fell =
            TWR_FABS(ln->x[TWR_THETA][l]) >= r->s.fall ? (twr_real)TWR_SIM_FELL : TWR_R(0.0);
        ln->term[l] = finite ? fell : (twr_real)TWR_SIM_NONFINITE;
    }
    sl_sincos(ln->x[TWR_THETA], ln->sx, ln->cx);
}

/* sl_step_body for a plant and motor known at compile time. */
#define SL_STEP(continuous, kind)                                                            \
    do {                                                                                     \
        if (motor) {                                                                         \
            if (rc) sl_step_body(ln, r, continuous, kind, 1, 1);                             \
            else sl_step_body(ln, r, continuous, kind, 0, 1);                                \
        } else {                                                                             \
            if (rc) sl_step_body(ln, r, continuous, kind, 1, 0);                             \
            else sl_step_body(ln, r, continuous, kind, 0, 0);                                \
        }                                                                                    \
    } while (0)

/* The step for the run's loop: sampled (the law's kind does not matter) or continuous. */
TWR_CLONES
static void sl_step_all(sl_lanes *ln, const sl_run *r) {
    int motor = r->motor != NULL, rc = r->reaction;
    if (!r->continuous) SL_STEP(0, TWR_CONTROLLER_LFB);
    else if (r->kind == TWR_CONTROLLER_LFB) SL_STEP(1, TWR_CONTROLLER_LFB);
    else if (r->kind == TWR_CONTROLLER_LFB_REACTION) SL_STEP(1, TWR_CONTROLLER_LFB_REACTION);
    else SL_STEP(1, TWR_CONTROLLER_LQR);
}

/* ------------------------------------------------------------ members in and out */

/* Put the next member that runs into lane l, at its step 0 before its top pass (members
 * that end at step 0 are finished on the way); the lane idles when none is left. */
static void sl_load(sl_lanes *ln, sl_run *r, int l) {
    int q;
    twr__acc a;
    ln->active[l] = 0;
    while (r->next < r->n) {
        size_t i = r->next++;
        twr_real x[4];
        twr_sim_status st;
        for (q = 0; q < 4; q++) x[q] = r->x0[i * 4 + q];
        twr__member_open(&r->s, i, &a);
        st = twr__terminal(x, r->s.fall);
        if (st != TWR_SIM_COMPLETED) {
            twr__record(&r->s, i, 0, x, 0, 0, 0);
            twr__acc_add(&r->s, &a, 0, x, 0, 0);
            twr__member_end(&r->s, i, st, 0, x, &a);
            continue;
        }
        for (q = 0; q < 4; q++) ln->x[q][l] = x[q];
        ln->member[l] = i;
        ln->active[l] = 1;
        break;
    }
    if (!ln->active[l]) { /* a harmless state for the idle lane: upright at rest */
        for (q = 0; q < 4; q++) ln->x[q][l] = 0;
        twr__acc_init(&a);
        ln->member[l] = 0;
    }
    twr__sincos(ln->x[TWR_THETA][l], &ln->sx[l], &ln->cx[l]);
    ln->cmd[l] = ln->sat[l] = ln->st[l] = ln->current[l] = 0;
    ln->now[l] = ln->limited[l] = ln->bad[l] = ln->term[l] = 0;
    ln->k[l] = 0;
    ln->kt[l] = 0;
    ln->hold_left[l] = 0;
    ln->rec_left[l] = 0;
    ln->head[l] = 0;
    for (q = 0; q < 3 * r->ss->delay_periods; q++) ln->line[l][q] = 0;
    twr_estimator_reset(&ln->est[l]);
    acc_to_lane(ln, l, &a);
}

/* The end of lane l's member with a status at a step, in state x_k. */
static void sl_end(sl_lanes *ln, sl_run *r, int l, twr_sim_status status, long step) {
    twr_real x[4];
    twr__acc a;
    int q;
    for (q = 0; q < 4; q++) x[q] = ln->x[q][l];
    lane_to_acc(ln, l, &a);
    twr__member_end(&r->s, ln->member[l], status, step, x, &a);
}

/* The events of lane l's top pass: a status that ends it, its record, the horizon. Returns
 * 1 when the member ended. */
static int sl_top_events(sl_lanes *ln, sl_run *r, int l) {
    twr_real x[4];
    size_t i = ln->member[l];
    long k = ln->k[l];
    int q;
    for (q = 0; q < 4; q++) x[q] = ln->x[q][l];
    if (ln->st[l] != 0) {
        twr__record(&r->s, i, k, x, 0, 0, 0);
        sl_end(ln, r, l, twr__sim_code(ln->st[l]), k);
        return 1;
    }
    if (ln->rec_left[l] == 0) {
        twr_real flag = (ln->sat[l] != 0 || ln->limited[l] != 0) ? TWR_R(1.0) : TWR_R(0.0);
        twr__record(&r->s, i, k, x, ln->now[l], flag, 1);
        ln->rec_left[l] = r->s.rec;
    }
    if (k == r->s.n_steps) {
        sl_end(ln, r, l, TWR_SIM_COMPLETED, k);
        return 1;
    }
    return 0;
}

/* The top pass of lane l alone (a member it has just taken), until a member survives it. */
static void sl_top_one(sl_lanes *ln, sl_run *r, int l) {
    int motor = r->motor != NULL;
    while (ln->active[l]) {
        if (r->continuous) sl_law_lane(ln, r, r->kind, motor, l);
        else if (ln->hold_left[l] == 0) sl_sample_lane(ln, r, l);
        sl_now_lane(ln, r, motor, l);
        if (r->metrics) sl_acc_one(ln, r, l);
        if (!sl_top_events(ln, r, l)) return;
        sl_load(ln, r, l);
    }
}

/* The top pass of every lane. */
static void sl_top(sl_lanes *ln, sl_run *r) {
    int l;
    if (!r->continuous)
        for (l = 0; l < NL; l++)
            if (ln->active[l] && ln->hold_left[l] == 0) sl_sample_lane(ln, r, l);
    sl_top_all(ln, r);
    if (r->metrics) sl_acc_all(ln, r);
    for (l = 0; l < NL; l++) {
        if (!ln->active[l]) continue;
        if (ln->st[l] != 0 || ln->rec_left[l] == 0 || ln->k[l] == r->s.n_steps)
            if (sl_top_events(ln, r, l)) {
                sl_load(ln, r, l);
                sl_top_one(ln, r, l);
            }
    }
}

/* The step of every lane and its ends at k + 1; returns the lanes still active. */
static int sl_step(sl_lanes *ln, sl_run *r) {
    int l, active = 0;
    sl_step_all(ln, r);
    for (l = 0; l < NL; l++) {
        if (!ln->active[l]) continue;
        if (ln->bad[l] != 0) {
            sl_end(ln, r, l, twr__sim_code(ln->bad[l]), ln->k[l]);
            sl_load(ln, r, l);
        } else if (ln->term[l] != 0) {
            twr_real x[4];
            twr__acc a;
            long k = ln->k[l] + 1;
            int q;
            for (q = 0; q < 4; q++) x[q] = ln->x[q][l];
            lane_to_acc(ln, l, &a);
            twr__record(&r->s, ln->member[l], k, x, 0, 0, 0);
            twr__acc_add(&r->s, &a, k, x, 0, 0);
            twr__member_end(&r->s, ln->member[l],
                            twr__end_status(&r->s, &a, (twr_sim_status)(int)ln->term[l]), k, x,
                            &a);
            sl_load(ln, r, l);
        } else {
            ln->k[l]++;
            ln->kt[l] = (twr_real)ln->k[l];
            ln->rec_left[l]--;
            ln->hold_left[l] -= r->s.hold ? 1 : 0;
        }
        active += ln->active[l];
    }
    return active;
}

int twr_rollout_sensed(const twr_params *plant, const twr_controller *ctrl,
                       const twr_rollout_config *cfg, const twr_sensed *sensed, size_t n,
                       const twr_real *x0, twr_rollout_output *out) {
    sl_lanes ln; /* every field of a lane is set by sl_load() */
    sl_run r;
    int err = twr__rollout_check(plant, ctrl, cfg, x0, n, out), l, active = 0;
    if (err) return err;
    err = twr__sensed_check(cfg, sensed, out);
    if (err) return err;
    if (sensed->delay_periods > TWR_SENSED_MAX_LANE_DELAY) {
        twr__sensed_scalar(plant, ctrl, cfg, sensed, n, x0, out);
        return TWR_OK;
    }
    r.p = *plant;
    r.c = *ctrl;
    r.ss = sensed;
    if (sensed->motor != NULL) r.motor_copy = *sensed->motor;
    r.motor = sensed->motor != NULL ? &r.motor_copy : NULL;
    r.f = cfg->plant == TWR_PLANT_REACTION ? twr_reaction_dynamics : twr_dynamics;
    r.s = twr__make_sink(cfg, out, plant, ctrl);
    r.kk = ctrl->kind == TWR_CONTROLLER_LFB ? ctrl->lfb.folded : twr__lfb_constants_zero();
    r.ref = cfg->speed_ref;
    r.qp_ref = ctrl->kind == TWR_CONTROLLER_LFB ? cfg->speed_ref * r.kk.inv_speed : TWR_R(0.0);
    r.kind = ctrl->kind;
    r.reaction = cfg->plant == TWR_PLANT_REACTION;
    r.metrics = out->metrics != NULL;
    r.continuous = cfg->hold_steps == 0;
    r.x0 = x0;
    r.n = n;
    r.next = 0;
    for (l = 0; l < NL; l++) {
        sl_load(&ln, &r, l);
        active += ln.active[l];
    }
    while (active > 0) {
        sl_top(&ln, &r);
        active = sl_step(&ln, &r);
    }
    return TWR_OK;
}
