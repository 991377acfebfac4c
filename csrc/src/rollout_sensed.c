/*
 * twr_rollout_sensed_scalar(): the sampled loop with the hardware's feedback path (noise and delay,
 * or instruments and an estimator) and motors, one member at a time, in the order of
 * twr.sim.engines.numpy_rk4.run:
 *
 *   k = 0: a member whose initial state has fallen or is not finite ends at step 0.
 *   each step k: continuous control evaluates the law at x; sampled control, at k % hold == 0
 *   (sample j = k / hold), evaluates it at x + noise[j], or at the estimate of the
 *   instruments read at x (the accelerations from the command applied so far: zero at k = 0),
 *   and queues its output in the delay line, whose head (zero command, status OK while the
 *   line fills) is what the wheels get; a status other than OK in the output applied ends the
 *   member at k; the sample records x and the torque the wheels get (with a motor: from the
 *   voltage, the back-EMF at x and the current limit); k = n_steps completes the member;
 *   then an RK4 step (a motor's torque follows its voltage at every stage; an inductive
 *   motor's current is advanced once per step at x and held), the terminal test at k + 1.
 *
 * Plain scalar code, the reference of the lane kernel twr_rollout_sensed()
 * (rollout_sensed_lanes.c), which gives the same bits.
 */
#include "sensed_internal.h"

typedef struct loop {
    const twr_params *plant;
    const twr_controller *ctrl;
    const twr_sensed *ss;
    twr__plant_fn f;
    twr_real ref, limit;
    long head; /* the delay line's oldest entry */
} loop;

twr__held twr__sensed_law(const twr_params *plant, const twr_controller *ctrl,
                          const twr_motor *m, const twr_real seen[4], twr_real ref,
                          twr_real limit) {
    twr__held o;
    o.cmd = twr__control_point(ctrl, seen, ref, limit, &o.sat, &o.st);
    o.cmd = twr__sensed_command(plant, m, seen[TWR_XDOT], seen[TWR_THETADOT], o.cmd, &o.sat);
    return o;
}

static twr__held law(const loop *L, const twr_real seen[4]) {
    return twr__sensed_law(L->plant, L->ctrl, L->ss->motor, seen, L->ref, L->limit);
}

/* The torque the wheels get at x from the command (with a motor: its current, *limited). */
static twr_real applied(const loop *L, const twr_real x[4], twr_real cmd, twr_real current,
                        twr_real *limited) {
    return twr__sensed_applied(L->plant, L->ss->motor, x[TWR_XDOT], x[TWR_THETADOT], cmd,
                               current, limited);
}

static void deriv(const loop *L, const twr_real x[4], twr_real cmd, twr_real current,
                  twr_real d[4]) {
    twr_real limited;
    L->f(L->plant, x, applied(L, x, cmd, current, &limited), d);
}

int twr__sensed_check(const twr_rollout_config *cfg, const twr_sensed *ss,
                      const twr_rollout_output *out) {
    const twr_motor *m;
    if (ss == NULL) return TWR_ERR_NULL;
    if (out->metrics_carry != NULL || ss->delay_periods < 0) return TWR_ERR_CONFIG;
    if (ss->estimator != TWR_ESTIMATOR_NONE && ss->estimator != TWR_ESTIMATOR_COMPLEMENTARY &&
        ss->estimator != TWR_ESTIMATOR_KALMAN)
        return TWR_ERR_VARIANT;
    if (cfg->hold_steps == 0 &&
        (ss->noise != NULL || ss->estimator != TWR_ESTIMATOR_NONE || ss->delay_periods > 0))
        return TWR_ERR_CONFIG;
    if ((ss->noise != NULL || ss->estimator != TWR_ESTIMATOR_NONE) &&
        ss->n_samples < cfg->n_steps / cfg->hold_steps + 1)
        return TWR_ERR_CONFIG;
    if ((ss->estimator != TWR_ESTIMATOR_NONE && ss->draws == NULL) ||
        (ss->delay_periods > 0 && ss->delay_line == NULL))
        return TWR_ERR_CONFIG;
    m = ss->motor;
    if (m != NULL && !(m->torque_per_amp > 0 && m->resistance > 0 && m->current_limit > 0 &&
                       m->supply_voltage > 0 && twr__finite(m->emf_per_speed) &&
                       twr__finite(m->decay)))
        return TWR_ERR_CONFIG;
    return TWR_OK;
}

void twr__sensed_seen(const twr_params *plant, twr__plant_fn f, const twr_sensed *ss, size_t i,
                      long j, const twr_real x[4], twr_real before, twr_real current,
                      twr_estimator_state *e, twr_real seen[4]) {
    size_t at = ((size_t)i * (size_t)ss->n_samples + (size_t)j) * 4;
    int q;
    if (ss->estimator != TWR_ESTIMATOR_NONE) { /* what the instruments read now */
        twr_real d[4], limited;
        twr_readings r;
        f(plant, x,
          twr__sensed_applied(plant, ss->motor, x[TWR_XDOT], x[TWR_THETADOT], before, current,
                              &limited),
          d);
        twr_instruments_read(&ss->instruments, plant, x, d[TWR_XDOT], d[TWR_THETADOT],
                             ss->draws + at, &r);
        if (ss->estimator == TWR_ESTIMATOR_KALMAN)
            twr_kalman_update(&ss->kalman, e, &r, before, seen);
        else
            twr_complementary_update(&ss->complementary, e, &r, seen);
    } else if (ss->noise != NULL) {
        for (q = 0; q < 4; q++) seen[q] = x[q] + ss->noise[at + q];
    } else {
        for (q = 0; q < 4; q++) seen[q] = x[q];
    }
}

/* The output the law gives at sample j of member i (see the file's comment). */
static twr__held sample(loop *L, size_t i, long j, const twr_real x[4], twr__held before,
                        twr_real current, twr_estimator_state *e) {
    twr_real seen[4];
    twr__sensed_seen(L->plant, L->f, L->ss, i, j, x, before.cmd, current, e, seen);
    return twr__delay_push(L->ss->delay_line, L->ss->delay_periods, &L->head, law(L, seen));
}

/* One member from x (it has started); returns after its end. */
static void member(loop *L, const twr__sink *s, size_t i, twr_real x[4], twr__acc *a) {
    const twr_sensed *ss = L->ss;
    twr_real d1[4], d2[4], d3[4], d4[4], xs[4], current = 0, h2, h6, dt = s->dt;
    twr__held h = {0, 0, 0}, stage;
    twr_estimator_state e;
    long k, q;
    h2 = TWR_R(0.5) * dt;
    h6 = dt / TWR_R(6.0);
    twr_estimator_reset(&e);
    L->head = 0;
    for (q = 0; q < 3 * ss->delay_periods; q++) ss->delay_line[q] = 0;
    for (k = 0;; k++) {
        twr_real now, s2 = 0, s3 = 0, s4 = 0, first, limited;
        twr_sim_status end;
        if (s->hold == 0)
            h = law(L, x);
        else if (k % s->hold == 0)
            h = sample(L, i, k / s->hold, x, h, current, &e);
        if (h.st != 0) {
            twr__record(s, i, k, x, 0, 0, 0);
            twr__acc_add(s, a, k, x, 0, 0);
            twr__member_end(s, i, twr__sim_code(h.st), k, x, a);
            return;
        }
        now = applied(L, x, h.cmd, current, &limited);
        twr__record(s, i, k, x, now, (h.sat != 0 || limited != 0) ? TWR_R(1.0) : TWR_R(0.0), 1);
        twr__acc_add(s, a, k, x, now, 1);
        if (k == s->n_steps) {
            twr__member_end(s, i, TWR_SIM_COMPLETED, k, x, a);
            return;
        }
        deriv(L, x, h.cmd, current, d1);
        for (q = 0; q < 4; q++) xs[q] = x[q] + h2 * d1[q];
        stage = s->hold ? h : law(L, xs);
        s2 = stage.st;
        deriv(L, xs, stage.cmd, current, d2);
        for (q = 0; q < 4; q++) xs[q] = x[q] + h2 * d2[q];
        stage = s->hold ? h : law(L, xs);
        s3 = stage.st;
        deriv(L, xs, stage.cmd, current, d3);
        for (q = 0; q < 4; q++) xs[q] = x[q] + dt * d3[q];
        stage = s->hold ? h : law(L, xs);
        s4 = stage.st;
        deriv(L, xs, stage.cmd, current, d4);
        twr__acc_stiff(s, a, s->out->metrics != NULL && twr__stiff_step(x, d1, d2, d3, dt));
        first = s2 != 0 ? s2 : (s3 != 0 ? s3 : s4);
        if (!s->hold && first != 0) {
            twr__member_end(s, i, twr__sim_code(first), k, x, a);
            return;
        }
        if (ss->motor != NULL && ss->motor->inductive) { /* at x, held over the step */
            twr_real target = twr__motor_steady_current(
                ss->motor, h.cmd, twr__wheel_speed(L->plant, x[TWR_XDOT], x[TWR_THETADOT]));
            current = target + (current - target) * ss->motor->decay;
        }
        for (q = 0; q < 4; q++)
            x[q] = x[q] + h6 * (d1[q] + TWR_R(2.0) * d2[q] + TWR_R(2.0) * d3[q] + d4[q]);
        end = twr__terminal(x, s->fall);
        if (end) {
            twr__record(s, i, k + 1, x, 0, 0, 0);
            twr__acc_add(s, a, k + 1, x, 0, 0);
            twr__member_end(s, i, twr__end_status(s, a, end), k + 1, x, a);
            return;
        }
    }
}

void twr__sensed_scalar(const twr_params *plant, const twr_controller *ctrl,
                        const twr_rollout_config *cfg, const twr_sensed *sensed, size_t n,
                        const twr_real *x0, twr_rollout_output *out) {
    twr__sink s = twr__make_sink(cfg, out, plant, ctrl);
    loop L;
    size_t i;
    int q;
    L.plant = plant;
    L.ctrl = ctrl;
    L.ss = sensed;
    L.f = cfg->plant == TWR_PLANT_REACTION ? twr_reaction_dynamics : twr_dynamics;
    L.ref = cfg->speed_ref;
    L.limit = cfg->torque_limit;
    L.head = 0;
    for (i = 0; i < n; i++) {
        twr_real x[4];
        twr__acc a;
        twr_sim_status st;
        for (q = 0; q < 4; q++) x[q] = x0[i * 4 + q];
        twr__member_open(&s, i, &a);
        st = twr__terminal(x, s.fall);
        if (st != TWR_SIM_COMPLETED) {
            twr__record(&s, i, 0, x, 0, 0, 0);
            twr__acc_add(&s, &a, 0, x, 0, 0);
            twr__member_end(&s, i, st, 0, x, &a);
            continue;
        }
        member(&L, &s, i, x, &a);
    }
}

int twr_rollout_sensed_scalar(const twr_params *plant, const twr_controller *ctrl,
                              const twr_rollout_config *cfg, const twr_sensed *sensed, size_t n,
                              const twr_real *x0, twr_rollout_output *out) {
    int err = twr__rollout_check(plant, ctrl, cfg, x0, n, out);
    if (err) return err;
    err = twr__sensed_check(cfg, sensed, out);
    if (err) return err;
    twr__sensed_scalar(plant, ctrl, cfg, sensed, n, x0, out);
    return TWR_OK;
}
