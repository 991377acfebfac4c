/*
 * The fast batch kernel twr_rollout_fast(): the semantics of twr_rollout() (rollout.c),
 * with the arithmetic rearranged for speed instead of following the Python reference
 * operation by operation:
 *
 * - the law and the plant of one stage are one fused pass per lane (sin/cos, law,
 *   saturation, accelerations, RK4 accumulation), with their constants folded once;
 * - one division per stage: r = 1/(gamma det) gives both 1/gamma = det r and 1/det = gamma r;
 * - fused multiply-adds where the CPU has them (the x86-64 build picks AVX-512 or AVX2+FMA
 *   clones at load time; the default clone runs on any x86-64);
 * - lanes check their counters only at the next event (a sample, the horizon, a sampled
 *   control update) or when a lane's member ends, not at every step.
 *
 * Results therefore differ from twr_rollout() by rounding, amplified by the closed loop
 * (tests/tolerances.py FAST_KERNEL); use twr_rollout() where bit-for-bit agreement with a
 * loop of single calls matters.
 */
#include <limits.h>

#include "rollout_internal.h"

#if defined(__clang__)
#pragma clang fp contract(fast)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=fast")
#endif

#ifndef TWR_FAST_LANES
#define TWR_FAST_LANES 32
#endif
#define NL TWR_FAST_LANES

/* Constants of the law and the plant, folded for the inner loop. */
typedef struct fast_k {
    /* LFB with the scales folded into the coefficients (td = theta' in rad/s):
     * kv Z + k1 beta = a_xd xdot + b_ref + a_tdc td cos + k1 beta, beta = s (c inv1a - ts2 td^2),
     * torque = (c^2 torque_scale - p_tq) (kv Z + k1 beta) / gamma' + beta torque_scale,
     * gamma' = 1 - k1 c^2 */
    twr_real a_xd, b_ref, a_tdc, ts2, k1, inv1a, guard, p_tq, torque_scale;
    /* LQR: torque = -(kx x + kv (xdot - ref) + kth theta + ktd theta') */
    twr_real kx, kv, kth, ktd, ref;
    /* the reaction plant's LFB law (twr__lfb_reaction_eval's one-division form) with its
     * scales folded: n = c + re, P = k1 n^2 - p0 - p1 c, mu = k1 n - m0, d = A + rh c,
     * q = Ae - c^2, kv Z = z1 n td + z2 xdot + zref + z3 mu td, and
     * torque = [q (kv Z - k1ts2 s td^2) d + q mu s (1 + rhts2 td^2) + s (c - Ats2 td^2) P]
     *          torque_scale / (d P) */
    twr_real re, p0, p1, m0, A, rh, Ae, z1, z2, zref, z3, k1ts2, rhts2, Ats2, r_guard, r_scale;
    /* plant: det = mm_c2 c^2 - m_det; xdd = (mgl_mlr s c - ml2_ip b2) / det;
     * tdd = (ml c b2 - a21_mgl s) / det; b2 = torque + mlr s theta'^2 */
    twr_real mm_c2, m_det, mgl_mlr, ml2_ip, ml, a21_mgl, mlr;
    /* the reaction plant's extra terms (the body feels -T): xdd -= mlr c T / det,
     * tdd += a21 T / det */
    twr_real a21;
    twr_real limit; /* +inf without a limit */
    twr_real fall;  /* fall angle, rad */
    int law;        /* a fast_law */
    int reaction;   /* the reaction plant */
    int within; /* fall <= NEAR_FALL: a running lane's pitch is within 3 pi / 4 */
} fast_k;

/* The laws of the kernel, by how their arithmetic is folded. */
enum fast_law { FAST_LQR = 0, FAST_LFB = 1, FAST_LFB_REACTION = 2 };

/* Largest fall angle (rad) for which the step's end takes fast_sincos_near: a lane still
 * running has |theta| < fall < 3 pi / 4, so its quadrant is -1, 0 or 1. */
#define NEAR_FALL TWR_R(2.35)

static fast_k fast_constants(const twr_params *p, const twr_controller *c,
                             const twr_rollout_config *cfg) {
    fast_k k = {0};
    k.law = c->kind == TWR_CONTROLLER_LFB            ? FAST_LFB
            : c->kind == TWR_CONTROLLER_LFB_REACTION ? FAST_LFB_REACTION
                                                     : FAST_LQR;
    if (k.law == FAST_LFB) {
        const twr_lfb_folded *f = &c->lfb.folded;
        k.a_xd = f->z_dq * f->inv_speed;
        k.b_ref = -f->z_dq * (cfg->speed_ref * f->inv_speed);
        k.a_tdc = f->z_thc * f->time_scale;
        k.ts2 = f->time_scale * f->time_scale;
        k.k1 = f->k1;
        k.inv1a = f->inv1a;
        k.guard = f->guard;
        k.torque_scale = f->torque_scale;
        k.p_tq = f->p_tq;
    } else if (k.law == FAST_LFB_REACTION) {
        const twr_lfb_reaction *lr = &c->lfb_reaction;
        const twr_lfb_gains *g = &lr->gains;
        twr_real ts = lr->params.time_scale;
        k.A = TWR_R(1.0) + lr->params.a;
        k.rh = lr->rho;
        k.re = lr->re;
        k.k1 = g->k1;
        k.p0 = (k.A + k.rh * lr->re) * lr->inv1a;
        k.p1 = TWR_R(2.0) * k.rh * lr->inv1a;
        k.m0 = k.rh * lr->inv1a;
        k.Ae = k.A * lr->e;
        k.z1 = g->kv * g->kd * ts;
        k.z2 = g->kv * g->kw * lr->inv1a * lr->inv_speed;
        k.zref = -k.z2 * cfg->speed_ref;
        k.z3 = g->kv * g->kw * ts;
        k.k1ts2 = g->k1 * ts * ts;
        k.rhts2 = k.rh * ts * ts;
        k.Ats2 = k.A * ts * ts;
        k.r_guard = lr->singular_guard;
        k.r_scale = lr->params.torque_scale;
    } else {
        const twr_lqr *q = &c->lqr;
        int o = q->include_position;
        k.kx = o ? q->K[0] : 0;
        k.kv = q->K[o];
        k.kth = q->K[o + 1];
        k.ktd = q->K[o + 2];
        k.ref = cfg->speed_ref;
    }
    k.mm_c2 = p->Ml * p->Mlr;
    k.m_det = p->Ml2_Ip * p->a21;
    k.mgl_mlr = p->Mgl * p->Mlr;
    k.ml2_ip = p->Ml2_Ip;
    k.ml = p->Ml;
    k.a21_mgl = p->a21 * p->Mgl;
    k.mlr = p->Mlr;
    k.a21 = p->a21;
    k.reaction = cfg->plant == TWR_PLANT_REACTION;
    k.limit = cfg->torque_limit > 0 ? cfg->torque_limit : (twr_real)INFINITY;
    k.fall = cfg->fall_angle;
    k.within = cfg->fall_angle <= NEAR_FALL;
    return k;
}

/* The reaction law's numerator (see fast_k) at a state with sin s, cos c and pitch rate
 * td, with its P and d (the law is singular where |P| is within the guard). */
TWR_LANE_INLINE twr_real fast_reaction_law(const fast_k *k, twr_real xd, twr_real td,
                                           twr_real s, twr_real c, twr_real *P_out,
                                           twr_real *d_out) {
    twr_real n = c + k->re, td2 = td * td, c2 = c * c;
    twr_real P = k->k1 * (n * n) - k->p0 - k->p1 * c, mu = k->k1 * n - k->m0;
    twr_real kvz = k->z1 * (n * td) + k->z2 * xd + k->zref + k->z3 * (mu * td);
    twr_real d = k->A + k->rh * c, q = k->Ae - c2;
    *P_out = P;
    *d_out = d;
    return q * (kvz - k->k1ts2 * (s * td2)) * d + q * mu * s * (TWR_R(1.0) + k->rhts2 * td2) +
           s * (c - k->Ats2 * td2) * P;
}

/* The accelerations at a state (sin s, cos c, pitch rate td) under a torque, given
 * gr = 1 / det: eqs. 1-2, or the reaction plant's (the body feels -T). */
TWR_LANE_INLINE void fast_accel(const fast_k *k, int reaction, twr_real s, twr_real c,
                                twr_real td, twr_real torque, twr_real gr, twr_real *xdd,
                                twr_real *tdd) {
    twr_real b2 = torque + k->mlr * s * (td * td);
    twr_real xn = k->mgl_mlr * s * c - k->ml2_ip * b2, tn = k->ml * c * b2 - k->a21_mgl * s;
    if (reaction) {
        xn = xn - k->mlr * c * torque;
        tn = tn + k->a21 * torque;
    }
    *xdd = xn * gr;
    *tdd = tn * gr;
}

/* The law (when law), its saturation and the accelerations at one state, given sin and cos
 * of its pitch. Without law the torque *T is an input (sampled control). Branch-free in
 * twr_real only (selections become blends), so that a loop over lanes vectorises. */
TWR_LANE_INLINE void fast_point(const fast_k *k, int kind, int reaction, int law, twr_real x,
                                twr_real xd, twr_real th, twr_real td, twr_real s, twr_real c,
                                twr_real *T, twr_real *sat, twr_real *st, twr_real *xdd,
                                twr_real *tdd) {
    twr_real c2 = c * c, det = k->mm_c2 * c2 - k->m_det, g = TWR_R(1.0), raw = 0, r;
    twr_real torque = *T, num = 0, beta = 0, sing = 0, bad;
    if (law && kind == FAST_LFB) {
        twr_real gamma = TWR_R(1.0) - k->k1 * c2;
        beta = s * (c * k->inv1a - k->ts2 * (td * td));
        num = k->a_xd * xd + k->b_ref + k->a_tdc * (td * c) + k->k1 * beta;
        sing = TWR_FABS(gamma) < k->guard ? (twr_real)TWR_CTRL_SINGULAR : TWR_R(0.0);
        g = sing != 0 ? TWR_R(1.0) : gamma; /* no division by zero; the torque is 0 then */
    }
    if (law && kind == FAST_LFB_REACTION) {
        twr_real P, d;
        num = fast_reaction_law(k, xd, td, s, c, &P, &d);
        sing = TWR_FABS(P) < k->r_guard ? (twr_real)TWR_CTRL_SINGULAR : TWR_R(0.0);
        g = sing != 0 ? TWR_R(1.0) : d * P;
    }
    r = TWR_R(1.0) / (g * det); /* the one division: 1/g = det r, 1/det = g r */
    if (law) {
        raw = kind == FAST_LFB ? (c2 * k->torque_scale - k->p_tq) * num * (det * r) +
                                     beta * k->torque_scale
              : kind == FAST_LFB_REACTION
                  ? num * (det * r) * k->r_scale
                  : -(k->kx * x + k->kv * (xd - k->ref) + k->kth * th + k->ktd * td);
        bad = TWR_FABS(raw) <= TWR_REAL_MAX ? TWR_R(0.0) : (twr_real)TWR_CTRL_NONFINITE;
        bad = TWR_FABS(x) <= TWR_REAL_MAX ? bad : (twr_real)TWR_CTRL_NONFINITE;
        torque = sing + bad != 0 ? TWR_R(0.0) : raw;
        *sat = TWR_FABS(torque) > k->limit ? TWR_R(1.0) : TWR_R(0.0);
        torque = torque > k->limit ? k->limit : torque;
        torque = torque < -k->limit ? -k->limit : torque;
        *st = bad != 0 ? bad : sing;
        *T = torque;
    }
    fast_accel(k, reaction, s, c, td, torque, g * r, xdd, tdd);
}

/* fast_point for a stage of the continuous law: only how the law failed matters there (the
 * member then ends at the step before with that status), so it returns the control status
 * (0 OK, SINGULAR, NONFINITE); the saturation flag is not needed. */
TWR_LANE_INLINE twr_real fast_stage_point(const fast_k *k, int kind, int reaction, twr_real x,
                                          twr_real xd, twr_real th, twr_real td, twr_real s,
                                          twr_real c, twr_real *xdd, twr_real *tdd) {
    twr_real c2 = c * c, det = k->mm_c2 * c2 - k->m_det, g = TWR_R(1.0), raw, r;
    int ok, finite;
    if (kind == FAST_LFB) {
        twr_real gamma = TWR_R(1.0) - k->k1 * c2;
        twr_real beta = s * (c * k->inv1a - k->ts2 * (td * td));
        twr_real num = k->a_xd * xd + k->b_ref + k->a_tdc * (td * c) + k->k1 * beta;
        int regular = TWR_FABS(gamma) >= k->guard;
        g = regular ? gamma : TWR_R(1.0);
        r = TWR_R(1.0) / (g * det);
        raw = (c2 * k->torque_scale - k->p_tq) * num * (det * r) + beta * k->torque_scale;
        finite = (TWR_FABS(raw) <= TWR_REAL_MAX) & (TWR_FABS(x) <= TWR_REAL_MAX);
        ok = regular & finite;
    } else if (kind == FAST_LFB_REACTION) { /* flags in twr_real: this loop vectorises so */
        twr_real P, d, num = fast_reaction_law(k, xd, td, s, c, &P, &d), sing, bad;
        sing = TWR_FABS(P) < k->r_guard ? TWR_R(1.0) : TWR_R(0.0);
        g = sing != 0 ? TWR_R(1.0) : d * P;
        r = TWR_R(1.0) / (g * det);
        raw = num * (det * r) * k->r_scale;
        bad = TWR_FABS(raw) <= TWR_REAL_MAX ? TWR_R(0.0) : TWR_R(1.0);
        bad = TWR_FABS(x) <= TWR_REAL_MAX ? bad : TWR_R(1.0);
        raw = sing + bad != 0 ? TWR_R(0.0) : raw;
        raw = raw > k->limit ? k->limit : raw;
        raw = raw < -k->limit ? -k->limit : raw;
        fast_accel(k, reaction, s, c, td, raw, g * r, xdd, tdd);
        return bad != 0 ? (twr_real)TWR_CTRL_NONFINITE
                        : (sing != 0 ? (twr_real)TWR_CTRL_SINGULAR : TWR_R(0.0));
    } else {
        r = TWR_R(1.0) / det;
        raw = -(k->kx * x + k->kv * (xd - k->ref) + k->kth * th + k->ktd * td);
        finite = (TWR_FABS(raw) <= TWR_REAL_MAX) & (TWR_FABS(x) <= TWR_REAL_MAX);
        ok = finite;
    }
    raw = ok ? raw : TWR_R(0.0);
    raw = raw > k->limit ? k->limit : raw;
    raw = raw < -k->limit ? -k->limit : raw;
    fast_accel(k, reaction, s, c, td, raw, g * r, xdd, tdd);
    /* the control status, as the exact law gives it: NONFINITE over SINGULAR */
    return ok ? TWR_R(0.0)
              : (finite ? (twr_real)TWR_CTRL_SINGULAR : (twr_real)TWR_CTRL_NONFINITE);
}

typedef struct fast_lanes {
    twr_real x[TWR_STATE_SIZE][NL]; /* state of each lane */
    twr_real T[NL], sat[NL], cs[NL]; /* torque applied over the next step, its flag, status */
    twr_real Tn[NL], satn[NL], csn[NL]; /* the law at x (sampled control: used when due) */
    twr_real s0[NL], c0[NL], xdd0[NL], tdd0[NL]; /* sin, cos and accelerations at x */
    twr_real bad[NL], term[NL]; /* a stage status was not OK; terminal status after a step */
    long k[NL], hold_left[NL], rec_left[NL];
    size_t member[NL];
    int active[NL];
} fast_lanes;

/* Largest pitch increment of a stage (rad) for which its sin/cos come from those of the
 * step's start by a rotation: the series below are then exact to 3e-15. */
#define ROTATE_MAX TWR_R(0.1)

/* sin and cos of theta + e from s = sin theta, c = cos theta, |e| <= ROTATE_MAX: Taylor
 * series of sin e (to e^7) and cos e (to e^8), then the angle-sum formulas. */
TWR_LANE_INLINE void fast_rotate(twr_real s, twr_real c, twr_real e, twr_real *sn,
                                 twr_real *cn) {
    twr_real e2 = e * e;
    twr_real se = e * (TWR_R(1.0) -
                       e2 * (TWR_R(1.0) / 6 -
                             e2 * (TWR_R(1.0) / 120 - e2 * (TWR_R(1.0) / 5040))));
    twr_real ce = TWR_R(1.0) -
                  e2 * (TWR_R(0.5) -
                        e2 * (TWR_R(1.0) / 24 -
                              e2 * (TWR_R(1.0) / 720 - e2 * (TWR_R(1.0) / 40320))));
    *sn = s * ce + c * se;
    *cn = c * ce - s * se;
}

/* sin and cos of x for |x| < 3 pi / 4 (the quadrant fn is -1, 0 or 1): twr__sincos without
 * the quadrant's reduction modulo 4, the same bits there. Wrong beyond (for lanes that end). */
TWR_LANE_INLINE void fast_sincos_near(twr_real x, twr_real *s, twr_real *c) {
#ifdef TWR_USE_FLOAT
    twr__sincos(x, s, c);
#else
    twr_real sr, cr, fn = twr__sincos_reduced(x, &sr, &cr);
    *s = fn == 0 ? sr : fn * cr;
    *c = fn == 0 ? cr : -fn * sr;
#endif
}

/* Stage 2, 3 or 4 of lane l: the state x + h d, its sin/cos (by rotation when rotate), the
 * law and the plant there; d becomes the stage's derivative, acc gains w d. */
TWR_LANE_INLINE void fast_stage_lane(fast_lanes *ln, const fast_k *k, int kind, int reaction,
                                     int continuous, int rotate, twr_real d[][NL],
                                     twr_real acc[][NL], twr_real h, twr_real w, int l) {
    twr_real T = ln->T[l], sat, st = 0, xdd, tdd, s, c;
    twr_real e = h * d[TWR_THETA][l];
    twr_real x0 = ln->x[TWR_X][l] + h * d[TWR_X][l];
    twr_real x1 = ln->x[TWR_XDOT][l] + h * d[TWR_XDOT][l];
    twr_real x2 = ln->x[TWR_THETA][l] + e;
    twr_real x3 = ln->x[TWR_THETADOT][l] + h * d[TWR_THETADOT][l];
    if (rotate) fast_rotate(ln->s0[l], ln->c0[l], e, &s, &c);
    else twr__sincos(x2, &s, &c);
    if (continuous) st = fast_stage_point(k, kind, reaction, x0, x1, x2, x3, s, c, &xdd, &tdd);
    else fast_point(k, kind, reaction, 0, x0, x1, x2, x3, s, c, &T, &sat, &st, &xdd, &tdd);
    d[TWR_X][l] = x1;
    d[TWR_XDOT][l] = xdd;
    d[TWR_THETA][l] = x3;
    d[TWR_THETADOT][l] = tdd;
    acc[TWR_X][l] += w * x1;
    acc[TWR_XDOT][l] += w * xdd;
    acc[TWR_THETA][l] += w * x3;
    acc[TWR_THETADOT][l] += w * tdd;
    ln->bad[l] = continuous ? (ln->bad[l] == 0 ? st : ln->bad[l]) /* the first failed stage */
                            : (st != 0 ? TWR_R(1.0) : ln->bad[l]);
}

/* The end of lane l's step: the new state (kept when a stage failed), its terminal status
 * and its sin/cos (fast_sincos_near when within). */
TWR_LANE_INLINE void fast_step_end_lane(fast_lanes *ln, const fast_k *k, twr_real acc[][NL],
                                        twr_real h6, int within, int l) {
    /* a lane whose stage failed keeps its state (h = 0); the others take the step */
    twr_real xn[TWR_STATE_SIZE], fell, zero, hk = ln->bad[l] != 0 ? TWR_R(0.0) : h6;
    xn[TWR_X] = ln->x[TWR_X][l] + hk * acc[TWR_X][l];
    xn[TWR_XDOT] = ln->x[TWR_XDOT][l] + hk * acc[TWR_XDOT][l];
    xn[TWR_THETA] = ln->x[TWR_THETA][l] + hk * acc[TWR_THETA][l];
    xn[TWR_THETADOT] = ln->x[TWR_THETADOT][l] + hk * acc[TWR_THETADOT][l];
    ln->x[TWR_X][l] = xn[TWR_X];
    ln->x[TWR_XDOT][l] = xn[TWR_XDOT];
    ln->x[TWR_THETA][l] = xn[TWR_THETA];
    ln->x[TWR_THETADOT][l] = xn[TWR_THETADOT];
    /* 0 when every component is finite, NaN otherwise (0 inf and 0 NaN are NaN) */
    zero = TWR_R(0.0) * xn[TWR_X] + TWR_R(0.0) * xn[TWR_XDOT] +
           TWR_R(0.0) * xn[TWR_THETA] + TWR_R(0.0) * xn[TWR_THETADOT];
    fell = TWR_FABS(xn[TWR_THETA]) >= k->fall ? (twr_real)TWR_SIM_FELL : TWR_R(0.0);
    ln->term[l] = zero == TWR_R(0.0) ? fell : (twr_real)TWR_SIM_NONFINITE;
    if (within) fast_sincos_near(xn[TWR_THETA], &ln->s0[l], &ln->c0[l]);
    else twr__sincos(xn[TWR_THETA], &ln->s0[l], &ln->c0[l]);
}

/* One RK4 step of every lane; returns 1 when a lane needs attention (a stage or the law
 * failed, or the member fell or went non-finite). */
TWR_LANE_INLINE int fast_step_body(fast_lanes *restrict ln, const fast_k *restrict k, int kind,
                                   int reaction, int continuous, twr_real dt) {
    twr_real acc[TWR_STATE_SIZE][NL], d[TWR_STATE_SIZE][NL], flag[NL];
    twr_real h2 = TWR_R(0.5) * dt, h6 = dt / TWR_R(6.0);
    int l, stage, any = 0;
    for (l = 0; l < NL; l++) {
        twr_real dummy_sat, dummy_st, T = ln->T[l], xdd = ln->xdd0[l], tdd = ln->tdd0[l];
        if (!continuous)
            fast_point(k, kind, reaction, 0, 0, ln->x[TWR_XDOT][l], 0, ln->x[TWR_THETADOT][l],
                       ln->s0[l], ln->c0[l], &T, &dummy_sat, &dummy_st, &xdd, &tdd);
        d[TWR_X][l] = acc[TWR_X][l] = ln->x[TWR_XDOT][l];
        d[TWR_XDOT][l] = acc[TWR_XDOT][l] = xdd;
        d[TWR_THETA][l] = acc[TWR_THETA][l] = ln->x[TWR_THETADOT][l];
        d[TWR_THETADOT][l] = acc[TWR_THETADOT][l] = tdd;
        ln->bad[l] = 0;
    }
    for (stage = 2; stage <= 4; stage++) {
        twr_real h = stage == 4 ? dt : h2, w = stage == 4 ? TWR_R(1.0) : TWR_R(2.0);
        int big = 0; /* an integer reduction vectorises (a floating-point sum would not) */
        for (l = 0; l < NL; l++) big |= TWR_FABS(h * d[TWR_THETA][l]) > ROTATE_MAX;
        if (big == 0) /* (the comparison is false for NaN: such lanes end anyway) */
            for (l = 0; l < NL; l++)
                fast_stage_lane(ln, k, kind, reaction, continuous, 1, d, acc, h, w, l);
        else
            for (l = 0; l < NL; l++)
                fast_stage_lane(ln, k, kind, reaction, continuous, 0, d, acc, h, w, l);
    }
    if (k->within)
        for (l = 0; l < NL; l++) fast_step_end_lane(ln, k, acc, h6, 1, l);
    else
        for (l = 0; l < NL; l++) fast_step_end_lane(ln, k, acc, h6, 0, l);
    for (l = 0; l < NL; l++) {
        twr_real Tn = 0, satn = 0, csn = 0, xdd, tdd;
        fast_point(k, kind, reaction, 1, ln->x[TWR_X][l], ln->x[TWR_XDOT][l],
                   ln->x[TWR_THETA][l], ln->x[TWR_THETADOT][l], ln->s0[l], ln->c0[l], &Tn, &satn,
                   &csn, &xdd, &tdd);
        ln->xdd0[l] = xdd;
        ln->tdd0[l] = tdd;
        ln->Tn[l] = Tn;
        ln->satn[l] = satn;
        ln->csn[l] = csn;
        if (continuous) {
            ln->T[l] = Tn;
            ln->sat[l] = satn;
            ln->cs[l] = csn;
        }
        flag[l] = ln->bad[l] + ln->term[l] + (continuous ? csn : TWR_R(0.0));
    }
    for (l = 0; l < NL; l++) any |= flag[l] != 0;
    return any;
}

/* The step, specialised for the law, the plant and the control mode. */
#define FAST_STEP_PLANT(kind)                                                                \
    {                                                                                        \
        if (k->reaction)                                                                     \
            return continuous ? fast_step_body(ln, k, kind, 1, 1, dt)                        \
                              : fast_step_body(ln, k, kind, 1, 0, dt);                       \
        return continuous ? fast_step_body(ln, k, kind, 0, 1, dt)                            \
                          : fast_step_body(ln, k, kind, 0, 0, dt);                           \
    }
#define FAST_STEP_BODY                                                                       \
    {                                                                                        \
        if (k->law == FAST_LFB) FAST_STEP_PLANT(FAST_LFB)                                    \
        if (k->law == FAST_LFB_REACTION) FAST_STEP_PLANT(FAST_LFB_REACTION)                  \
        FAST_STEP_PLANT(FAST_LQR)                                                            \
    }

typedef int (*fast_step_fn)(fast_lanes *, const fast_k *, int, twr_real);

static int fast_step_base(fast_lanes *ln, const fast_k *k, int continuous, twr_real dt)
    FAST_STEP_BODY

/* Runtime dispatch on x86-64 with GCC or clang (TWR_TARGET_CLONES): AVX-512 or AVX2, both
 * with FMA, chosen by the CPU's feature flags; the baseline build runs on any x86-64. */
#if defined(TWR_TARGET_CLONES) && defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx512f,avx2,fma"))) static int fast_step_avx512(
    fast_lanes *ln, const fast_k *k, int continuous, twr_real dt) FAST_STEP_BODY

__attribute__((target("avx2,fma"))) static int fast_step_avx2(
    fast_lanes *ln, const fast_k *k, int continuous, twr_real dt) FAST_STEP_BODY

static fast_step_fn fast_step_pick(void) {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma"))
        return fast_step_avx512;
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return fast_step_avx2;
    return fast_step_base;
}
#else
static fast_step_fn fast_step_pick(void) { return fast_step_base; }
#endif

/* Put the next runnable member into lane l (members that end at step 0 are finished on
 * the way); deactivate the lane when none is left. */
static void fast_load(fast_lanes *ln, int l, const twr__sink *s, const fast_k *k,
                      const twr_real *x0, size_t n, size_t *next) {
    int q;
    while (*next < n) {
        size_t i = (*next)++;
        twr_real x[TWR_STATE_SIZE], T = 0, sat = 0, cs = 0;
        twr_sim_status st;
        for (q = 0; q < TWR_STATE_SIZE; q++) x[q] = x0[i * 4 + q];
        twr__member_begin(s, i);
        st = twr__terminal(x, s->fall);
        if (st == TWR_SIM_COMPLETED) {
            twr__sincos(x[TWR_THETA], &ln->s0[l], &ln->c0[l]);
            fast_point(k, k->law, k->reaction, 1, x[TWR_X], x[TWR_XDOT], x[TWR_THETA],
                       x[TWR_THETADOT], ln->s0[l], ln->c0[l], &T, &sat, &cs, &ln->xdd0[l],
                       &ln->tdd0[l]);
            if (cs != (twr_real)TWR_CTRL_OK) st = twr__sim_code(cs);
        }
        if (st != TWR_SIM_COMPLETED) {
            twr__record(s, i, 0, x, 0, 0, 0);
            twr__member_end(s, i, st, 0, x, NULL);
            continue;
        }
        twr__record(s, i, 0, x, T, sat, 1);
        for (q = 0; q < TWR_STATE_SIZE; q++) ln->x[q][l] = x[q];
        ln->T[l] = ln->Tn[l] = T;
        ln->sat[l] = ln->satn[l] = sat;
        ln->cs[l] = ln->csn[l] = 0;
        ln->bad[l] = ln->term[l] = 0;
        ln->k[l] = 0;
        ln->hold_left[l] = s->hold;
        ln->rec_left[l] = s->rec;
        ln->member[l] = i;
        ln->active[l] = 1;
        return;
    }
    /* a harmless state for the idle lane: upright at rest, never flagged */
    for (q = 0; q < TWR_STATE_SIZE; q++) ln->x[q][l] = 0;
    ln->s0[l] = ln->xdd0[l] = ln->tdd0[l] = 0;
    ln->c0[l] = 1;
    ln->T[l] = ln->Tn[l] = ln->sat[l] = ln->satn[l] = ln->cs[l] = ln->csn[l] = 0;
    ln->bad[l] = ln->term[l] = 0;
    ln->k[l] = 0;
    ln->hold_left[l] = s->hold;
    ln->rec_left[l] = s->rec;
    ln->member[l] = 0;
    ln->active[l] = 0;
}

/* Steps until the next event of any active lane (a sample, the horizon, a sampled control
 * update). */
static long fast_horizon(const fast_lanes *ln, const twr__sink *s) {
    long m = LONG_MAX;
    int l;
    for (l = 0; l < NL; l++) {
        if (!ln->active[l]) continue;
        m = ln->rec_left[l] < m ? ln->rec_left[l] : m;
        m = s->n_steps - ln->k[l] < m ? s->n_steps - ln->k[l] : m;
        if (s->hold) m = ln->hold_left[l] < m ? ln->hold_left[l] : m;
    }
    return m;
}

int twr_rollout_fast(const twr_params *plant, const twr_controller *ctrl,
                     const twr_rollout_config *cfg, size_t n, const twr_real *x0,
                     twr_rollout_output *out) {
    int err = twr__rollout_check(plant, ctrl, cfg, x0, n, out), l, q, n_active = 0;
    fast_lanes ln;
    twr__sink s;
    fast_k k;
    size_t next = 0;
    fast_step_fn step;
    if (err) return err;
    /* the fast arithmetic has no step metrics: a metrics array to fill runs the exact kernel */
    if (out->metrics != NULL) return twr_rollout(plant, ctrl, cfg, n, x0, out);
    step = fast_step_pick();
    s = twr__make_sink(cfg, out, plant, ctrl);
    k = fast_constants(plant, ctrl, cfg);
    for (l = 0; l < NL; l++) {
        fast_load(&ln, l, &s, &k, x0, n, &next);
        n_active += ln.active[l];
    }
    while (n_active > 0) {
        long horizon = fast_horizon(&ln, &s), m = 0;
        int flagged = 0;
        while (m < horizon && !flagged) {
            flagged = step(&ln, &k, s.hold == 0, cfg->dt);
            m++;
        }
        for (l = 0; l < NL; l++) {
            twr_real x[TWR_STATE_SIZE];
            long kk;
            if (!ln.active[l]) continue;
            kk = ln.k[l] += m;
            ln.rec_left[l] -= m;
            if (s.hold) {
                ln.hold_left[l] -= m;
                if (ln.hold_left[l] == 0) {
                    ln.T[l] = ln.Tn[l];
                    ln.sat[l] = ln.satn[l];
                    ln.cs[l] = ln.csn[l];
                    ln.hold_left[l] = s.hold;
                }
            }
            for (q = 0; q < TWR_STATE_SIZE; q++) x[q] = ln.x[q][l];
            if (twr__lane_after_step(&s, ln.member[l], kk, x, ln.bad[l], ln.term[l], ln.cs[l],
                                     ln.T[l], ln.sat[l], &ln.rec_left[l], NULL)) {
                fast_load(&ln, l, &s, &k, x0, n, &next);
                n_active += ln.active[l] - 1;
            }
        }
    }
    return TWR_OK;
}
