/*
 * Batch rollouts, exact kernels: the SIMD-lane kernel twr_rollout() and the plain scalar loop
 * twr_rollout_scalar(), both with the semantics of twr.simulate._rk4_batch:
 *
 *   k = 0: a member whose initial state has fallen or is not finite ends at step 0.
 *   each step k = 0..n_steps: the law is evaluated at x (continuous control, or every
 *   hold_steps steps when sampled, the torque then held); a control status other than OK
 *   ends the member at k (SINGULAR, or NONFINITE); samples k % record_every == 0 keep x,
 *   the torque and the saturation flag; k = n_steps completes the member; otherwise an
 *   RK4 step, with the law at every stage when continuous (a stage status other than OK
 *   ends the member at k with that status, SINGULAR or NONFINITE, from the first such
 *   stage; x not advanced) and the held torque when sampled;
 *   then |theta| >= fall_angle ends it as FELL and a non-finite x as NONFINITE at k + 1
 *   (that state is still recorded if k + 1 is a sample). Unwritten samples are NaN.
 *
 * The lane kernel integrates TWR_LANES members at once in structure-of-arrays form; each
 * lane has its own step counter, and a lane whose member ends takes the next member, so
 * no work is spent on members that have fallen or gone singular. Both evaluate the law and
 * the plant through the same inline functions (twr_internal.h), so they agree bit for bit;
 * twr_rollout_fast() (rollout_fast.c) trades that for speed.
 */
#include "reaction_internal.h"
#include "rollout_internal.h"

#ifndef TWR_LANES
#define TWR_LANES 8
#endif

/* ---------------------------------------------------------------- plain scalar loop */

int twr_rollout_scalar(const twr_params *plant, const twr_controller *ctrl,
                       const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                       twr_rollout_output *out) {
    int err = twr__rollout_check(plant, ctrl, cfg, x0, n, out), q;
    twr__sink s;
    size_t i;
    twr_real h2, h6, dt, ref;
    twr__plant_fn f;
    if (err) return err;
    f = cfg->plant == TWR_PLANT_REACTION ? twr_reaction_dynamics : twr_dynamics;
    s = twr__make_sink(cfg, out, plant, ctrl);
    dt = cfg->dt;
    h2 = TWR_R(0.5) * dt;
    h6 = dt / TWR_R(6.0);
    ref = cfg->speed_ref;
    for (i = 0; i < n; i++) {
        twr_real x[4], d1[4], d2[4], d3[4], d4[4], xs[4], torque = 0, sat = 0, st = 0;
        twr_real t2, t3, t4, s2 = 0, s3 = 0, s4 = 0, dummy;
        long k;
        twr__acc a;
        for (q = 0; q < 4; q++) x[q] = x0[i * 4 + q];
        if (!twr__member_start(&s, ctrl, ref, i, x, &torque, &sat, &a)) continue;
        for (k = 0;; k++) {
            twr_sim_status end;
            if (k > 0 && (s.hold == 0 || k % s.hold == 0)) {
                torque = twr__control_point(ctrl, x, ref, s.limit, &sat, &st);
                if (st != 0) {
                    twr__record(&s, i, k, x, 0, 0, 0);
                    twr__acc_add(&s, &a, k, x, 0, 0);
                    twr__member_end(&s, i, twr__sim_code(st), k, x, &a);
                    break;
                }
            }
            if (k > 0) {
                twr__record(&s, i, k, x, torque, sat, 1);
                twr__acc_add(&s, &a, k, x, torque, 1);
            }
            if (k == s.n_steps) {
                twr__member_end(&s, i, TWR_SIM_COMPLETED, k, x, &a);
                break;
            }
            f(plant, x, torque, d1);
            for (q = 0; q < 4; q++) xs[q] = x[q] + h2 * d1[q];
            t2 = s.hold ? torque : twr__control_point(ctrl, xs, ref, s.limit, &dummy, &s2);
            f(plant, xs, t2, d2);
            for (q = 0; q < 4; q++) xs[q] = x[q] + h2 * d2[q];
            t3 = s.hold ? torque : twr__control_point(ctrl, xs, ref, s.limit, &dummy, &s3);
            f(plant, xs, t3, d3);
            for (q = 0; q < 4; q++) xs[q] = x[q] + dt * d3[q];
            t4 = s.hold ? torque : twr__control_point(ctrl, xs, ref, s.limit, &dummy, &s4);
            f(plant, xs, t4, d4);
            twr__acc_stiff(&s, &a, s.out->metrics != NULL && twr__stiff_step(x, d1, d2, d3, dt));
            if (!s.hold && (s2 != 0 || s3 != 0 || s4 != 0)) {
                twr__member_end(&s, i, twr__sim_code(s2 != 0 ? s2 : s3 != 0 ? s3 : s4), k, x, &a);
                break;
            }
            for (q = 0; q < 4; q++)
                x[q] = x[q] + h6 * (d1[q] + TWR_R(2.0) * d2[q] + TWR_R(2.0) * d3[q] + d4[q]);
            end = twr__terminal(x, s.fall);
            if (end) {
                twr__record(&s, i, k + 1, x, 0, 0, 0);
                twr__acc_add(&s, &a, k + 1, x, 0, 0);
                twr__member_end(&s, i, twr__end_status(&s, &a, end), k + 1, x, &a);
                break;
            }
        }
    }
    return TWR_OK;
}

/* ---------------------------------------------------------------- SIMD-lane kernel */

typedef struct lanes {
    twr_real x[TWR_STATE_SIZE][TWR_LANES]; /* state of each lane */
    twr_real T[TWR_LANES];     /* torque applied over the next step (saturated) */
    twr_real sat[TWR_LANES];   /* saturation flag of T */
    twr_real cs[TWR_LANES];    /* status of the last control evaluation at x */
    twr_real bad[TWR_LANES];   /* the first stage status that was not OK in the last step, or 0 */
    twr_real term[TWR_LANES];  /* terminal status after the last step */
    twr_real stiff[TWR_LANES]; /* 1 where the last step was stiff (counted with metrics) */
    twr_real Tn[TWR_LANES], satn[TWR_LANES], csn[TWR_LANES];
    /* sin and cos of theta of x (shared by the law and d1) */
    twr_real sx[TWR_LANES], cx[TWR_LANES];
    long k[TWR_LANES], hold_left[TWR_LANES], rec_left[TWR_LANES];
    size_t member[TWR_LANES];
    int active[TWR_LANES];
    twr__acc a[TWR_LANES]; /* metrics of each lane's member */
} lanes;

/* sin and cos of the lane pitches. */
TWR_LANE_INLINE void lanes_sincos(const twr_real *ths, twr_real *restrict sn,
                                  twr_real *restrict cn) {
    int l;
    for (l = 0; l < TWR_LANES; l++) twr__sincos(ths[l], &sn[l], &cn[l]);
}

/* Torque (saturated), flag and status of the law at the lane states (xs, xds, ths, tds),
 * given sin and cos of ths. */
TWR_LANE_INLINE void lanes_law(const twr_controller *c, const twr__lfb_k *kk, const twr_real *xs,
                               const twr_real *xds, const twr_real *ths, const twr_real *tds,
                               const twr_real *sn, const twr_real *cn, twr_real ref,
                               twr_real qp_ref, twr_real limit, twr_real *restrict T,
                               twr_real *restrict sat, twr_real *restrict cs) {
    int l;
    if (c->kind == TWR_CONTROLLER_LFB) {
        for (l = 0; l < TWR_LANES; l++) {
            twr_real raw = twr__lfb_eval(kk, xds[l], ths[l], tds[l], xs[l], sn[l], cn[l], qp_ref,
                                         &cs[l]);
            T[l] = twr__saturate(raw, limit, &sat[l]);
        }
    } else if (c->kind == TWR_CONTROLLER_LFB_REACTION) {
        for (l = 0; l < TWR_LANES; l++) {
            twr_real raw = twr__lfb_reaction_eval(&c->lfb_reaction, xs[l], xds[l], ths[l],
                                                  tds[l], sn[l], cn[l], ref, &cs[l]);
            T[l] = twr__saturate(raw, limit, &sat[l]);
        }
    } else {
        for (l = 0; l < TWR_LANES; l++) {
            twr_real raw = twr__lqr_eval(&c->lqr, xs[l], xds[l], ths[l], tds[l], ref, &cs[l]);
            T[l] = twr__saturate(raw, limit, &sat[l]);
        }
    }
}

/* The accelerations of every lane, given sin and cos of its pitch (reaction: the plant). */
TWR_LANE_INLINE void lanes_accel(const twr_params *p, int reaction, const twr_real *sn,
                                 const twr_real *cn, const twr_real *tds, const twr_real *T,
                                 twr_real *restrict xdd, twr_real *restrict tdd) {
    int l;
    if (reaction) { /* one branch per call: each loop stays a plain loop over lanes */
        for (l = 0; l < TWR_LANES; l++)
            twr__accel(p, 1, sn[l], cn[l], tds[l], T[l], &xdd[l], &tdd[l]);
    } else {
        for (l = 0; l < TWR_LANES; l++)
            twr__accel(p, 0, sn[l], cn[l], tds[l], T[l], &xdd[l], &tdd[l]);
    }
}

/* One RK4 step of every lane. */
TWR_CLONES
static void lanes_step(lanes *ln, const twr_params *plant, const twr_controller *c,
                       const twr__lfb_k *kk, twr_real dt, twr_real ref, twr_real qp_ref,
                       twr_real limit, int continuous, twr_real fall, int reaction,
                       int stiffness) {
    twr_real d1[4][TWR_LANES], d2[4][TWR_LANES], d3[4][TWR_LANES], d4[4][TWR_LANES];
    twr_real xs[4][TWR_LANES], Ts[TWR_LANES], dummy[TWR_LANES], ss[TWR_LANES];
    twr_real sn[TWR_LANES], cn[TWR_LANES];
    twr_real h2 = TWR_R(0.5) * dt, h6 = dt / TWR_R(6.0);
    int l, q;
    for (l = 0; l < TWR_LANES; l++) {
        d1[TWR_X][l] = ln->x[TWR_XDOT][l];
        d1[TWR_THETA][l] = ln->x[TWR_THETADOT][l];
    }
    lanes_accel(plant, reaction, ln->sx, ln->cx, ln->x[TWR_THETADOT], ln->T, d1[TWR_XDOT],
                d1[TWR_THETADOT]);
    for (q = 0; q < 4; q++)
        for (l = 0; l < TWR_LANES; l++) xs[q][l] = ln->x[q][l] + h2 * d1[q][l];
    for (l = 0; l < TWR_LANES; l++) ln->bad[l] = 0;
    lanes_sincos(xs[TWR_THETA], sn, cn);
    if (continuous) {
        lanes_law(c, kk, xs[TWR_X], xs[TWR_XDOT], xs[TWR_THETA], xs[TWR_THETADOT], sn, cn, ref,
                  qp_ref, limit, Ts, dummy, ss);
        for (l = 0; l < TWR_LANES; l++)
            ln->bad[l] = (ln->bad[l] == 0) ? ss[l] : ln->bad[l]; /* the first failed stage */
    }
    for (l = 0; l < TWR_LANES; l++) {
        d2[TWR_X][l] = xs[TWR_XDOT][l];
        d2[TWR_THETA][l] = xs[TWR_THETADOT][l];
    }
    lanes_accel(plant, reaction, sn, cn, xs[TWR_THETADOT], continuous ? Ts : ln->T, d2[TWR_XDOT],
                d2[TWR_THETADOT]);
    for (q = 0; q < 4; q++)
        for (l = 0; l < TWR_LANES; l++) xs[q][l] = ln->x[q][l] + h2 * d2[q][l];
    lanes_sincos(xs[TWR_THETA], sn, cn);
    if (continuous) {
        lanes_law(c, kk, xs[TWR_X], xs[TWR_XDOT], xs[TWR_THETA], xs[TWR_THETADOT], sn, cn, ref,
                  qp_ref, limit, Ts, dummy, ss);
        for (l = 0; l < TWR_LANES; l++)
            ln->bad[l] = (ln->bad[l] == 0) ? ss[l] : ln->bad[l]; /* the first failed stage */
    }
    for (l = 0; l < TWR_LANES; l++) {
        d3[TWR_X][l] = xs[TWR_XDOT][l];
        d3[TWR_THETA][l] = xs[TWR_THETADOT][l];
    }
    lanes_accel(plant, reaction, sn, cn, xs[TWR_THETADOT], continuous ? Ts : ln->T, d3[TWR_XDOT],
                d3[TWR_THETADOT]);
    for (q = 0; q < 4; q++)
        for (l = 0; l < TWR_LANES; l++) xs[q][l] = ln->x[q][l] + dt * d3[q][l];
    lanes_sincos(xs[TWR_THETA], sn, cn);
    if (continuous) {
        lanes_law(c, kk, xs[TWR_X], xs[TWR_XDOT], xs[TWR_THETA], xs[TWR_THETADOT], sn, cn, ref,
                  qp_ref, limit, Ts, dummy, ss);
        for (l = 0; l < TWR_LANES; l++)
            ln->bad[l] = (ln->bad[l] == 0) ? ss[l] : ln->bad[l]; /* the first failed stage */
    }
    for (l = 0; l < TWR_LANES; l++) {
        d4[TWR_X][l] = xs[TWR_XDOT][l];
        d4[TWR_THETA][l] = xs[TWR_THETADOT][l];
    }
    lanes_accel(plant, reaction, sn, cn, xs[TWR_THETADOT], continuous ? Ts : ln->T, d4[TWR_XDOT],
                d4[TWR_THETADOT]);
    if (stiffness) { /* the step's own stiffness estimate, from x and its first three stages */
        twr_real num[TWR_LANES], den[TWR_LANES], xx[TWR_LANES], dd[TWR_LANES];
        for (l = 0; l < TWR_LANES; l++) num[l] = den[l] = xx[l] = dd[l] = 0;
        for (q = 0; q < 4; q++)
            for (l = 0; l < TWR_LANES; l++) {
                twr_real u = d3[q][l] - d2[q][l], v = d2[q][l] - d1[q][l];
                num[l] += u * u;
                den[l] += v * v;
                xx[l] += ln->x[q][l] * ln->x[q][l];
                dd[l] += d1[q][l] * d1[q][l];
            }
        for (l = 0; l < TWR_LANES; l++)
            ln->stiff[l] = (twr_real)twr__stiff_rule(num[l], den[l], xx[l], dd[l], dt);
    }
    /* advance the lanes whose stages were fine, then the terminal test */
    for (q = 0; q < 4; q++)
        for (l = 0; l < TWR_LANES; l++) {
            twr_real xn = ln->x[q][l] + h6 * (d1[q][l] + TWR_R(2.0) * d2[q][l] +
                                              TWR_R(2.0) * d3[q][l] + d4[q][l]);
            ln->x[q][l] = ln->bad[l] != 0 ? ln->x[q][l] : xn;
        }
    for (l = 0; l < TWR_LANES; l++) {
        int finite = twr__finite(ln->x[TWR_X][l]) & twr__finite(ln->x[TWR_XDOT][l]) &
                     twr__finite(ln->x[TWR_THETA][l]) & twr__finite(ln->x[TWR_THETADOT][l]);
        twr_real fell = TWR_FABS(ln->x[TWR_THETA][l]) >= fall ? (twr_real)TWR_SIM_FELL : TWR_R(0.0);
        ln->term[l] = finite ? fell : (twr_real)TWR_SIM_NONFINITE;
    }
    /* the law at the new states (used where the lane evaluates it at this step) */
    lanes_sincos(ln->x[TWR_THETA], ln->sx, ln->cx);
    lanes_law(c, kk, ln->x[TWR_X], ln->x[TWR_XDOT], ln->x[TWR_THETA], ln->x[TWR_THETADOT],
              ln->sx, ln->cx, ref, qp_ref, limit, ln->Tn, ln->satn, ln->csn);
}

/* Put the next runnable member into lane l (members that end at step 0 are finished on
 * the way); deactivate the lane when none is left. */
static void lane_load(lanes *ln, int l, const twr__sink *s, const twr_controller *c, twr_real ref,
                      const twr_real *x0, size_t n, size_t *next) {
    int q;
    while (*next < n) {
        size_t i = (*next)++;
        twr_real x[4], torque = 0, sat = 0;
        for (q = 0; q < 4; q++) x[q] = x0[i * 4 + q];
        if (twr__member_start(s, c, ref, i, x, &torque, &sat, &ln->a[l])) {
            for (q = 0; q < 4; q++) ln->x[q][l] = x[q];
            twr__sincos(x[TWR_THETA], &ln->sx[l], &ln->cx[l]);
            ln->T[l] = torque;
            ln->sat[l] = sat;
            ln->cs[l] = 0;
            ln->k[l] = 0;
            ln->hold_left[l] = s->hold;
            ln->rec_left[l] = s->rec;
            ln->member[l] = i;
            ln->active[l] = 1;
            return;
        }
    }
    for (q = 0; q < 4; q++) ln->x[q][l] = 0; /* a harmless state for the idle lane */
    ln->sx[l] = 0;
    ln->cx[l] = 1;
    ln->T[l] = 0;
    ln->sat[l] = 0;
    ln->cs[l] = 0;
    ln->k[l] = 0;
    ln->hold_left[l] = s->hold;
    ln->rec_left[l] = s->rec;
    ln->member[l] = 0;
    ln->active[l] = 0;
}

int twr_rollout(const twr_params *plant, const twr_controller *ctrl,
                const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                twr_rollout_output *out) {
    int err = twr__rollout_check(plant, ctrl, cfg, x0, n, out), l, q, n_active = 0, accumulate;
    lanes ln;
    twr__sink s;
    size_t next = 0;
    twr__lfb_k kk;
    twr_real ref, qp_ref;
    if (err) return err;
    s = twr__make_sink(cfg, out, plant, ctrl);
    accumulate = out->metrics != NULL; /* metrics cost nothing when not asked for */
    ref = cfg->speed_ref;
    if (ctrl->kind == TWR_CONTROLLER_LFB) {
        kk = ctrl->lfb.folded;
        qp_ref = ref * kk.inv_speed;
    } else {
        kk = twr__lfb_constants_zero();
        qp_ref = 0;
    }
    for (l = 0; l < TWR_LANES; l++) {
        lane_load(&ln, l, &s, ctrl, ref, x0, n, &next);
        n_active += ln.active[l];
    }
    while (n_active > 0) {
        int attention = 0;
        lanes_step(&ln, plant, ctrl, &kk, cfg->dt, ref, qp_ref, s.limit, s.hold == 0, s.fall,
                   cfg->plant == TWR_PLANT_REACTION, accumulate);
        for (l = 0; l < TWR_LANES; l++) {
            int due;
            ln.k[l] += ln.active[l];
            ln.rec_left[l] -= ln.active[l];
            if (s.hold) ln.hold_left[l] -= ln.active[l];
            due = s.hold == 0 || ln.hold_left[l] == 0;
            if (due) {
                ln.T[l] = ln.Tn[l];
                ln.sat[l] = ln.satn[l];
                ln.cs[l] = ln.csn[l];
                ln.hold_left[l] = s.hold;
            }
            if (accumulate && ln.active[l]) ln.a[l].stiff += ln.stiff[l];
            if (accumulate && ln.active[l] && ln.bad[l] == 0) { /* the new state, its torque */
                twr_real xl[4] = {ln.x[0][l], ln.x[1][l], ln.x[2][l], ln.x[3][l]};
                twr__acc_add_sc(&s, &ln.a[l], ln.k[l], xl, ln.T[l],
                                ln.term[l] == 0 && ln.cs[l] == 0, ln.sx[l], ln.cx[l]);
            }
            attention |= ln.active[l] & (ln.bad[l] != 0 || ln.term[l] != 0 || ln.cs[l] != 0 ||
                                         ln.rec_left[l] == 0 || ln.k[l] == s.n_steps);
        }
        if (!attention) continue;
        for (l = 0; l < TWR_LANES; l++) {
            twr_real x[4];
            if (!ln.active[l]) continue;
            for (q = 0; q < 4; q++) x[q] = ln.x[q][l];
            if (twr__lane_after_step(&s, ln.member[l], ln.k[l], x, ln.bad[l], ln.term[l],
                                     ln.cs[l], ln.T[l], ln.sat[l], &ln.rec_left[l], &ln.a[l])) {
                lane_load(&ln, l, &s, ctrl, ref, x0, n, &next);
                n_active += ln.active[l] - 1;
            }
        }
    }
    return TWR_OK;
}
