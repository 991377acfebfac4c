/*
 * The reaction plant's LFB law as inline functions of a state whose sin and cos are known,
 * shared by twr_lfb_reaction_control() (reaction.c) and the exact rollout kernels
 * (rollout.c), so that a rollout and a loop of single calls agree bit for bit. The operation
 * order is that of twr.controllers.lfb_reaction (docs/reaction-plant.md).
 */
#ifndef TWR_REACTION_INTERNAL_H
#define TWR_REACTION_INTERNAL_H

#include "twr/twr_reaction.h"
#include "twr_internal.h"

/* P = k1 (c + rho e)^2 - (1 + a + 2 rho c + rho^2 e)/(1+a), the kinetic coefficient of V0. */
static inline twr_real twr__reaction_kinetic(const twr_lfb_reaction *c, twr_real cs) {
    const twr_params *p = &c->params;
    twr_real e = TWR_R(1.0) + p->delta + p->b, rh = c->rho, n = cs + rh * e;
    return c->gains.k1 * (n * n) -
           (TWR_R(1.0) + p->a + TWR_R(2.0) * rh * cs + rh * rh * e) / (TWR_R(1.0) + p->a);
}

/* W of the law at (q' - q'_ref, theta', cos theta); mu is returned for the drift. */
static inline twr_real twr__reaction_w(const twr_lfb_reaction *c, twr_real dq, twr_real thp,
                                       twr_real cs, twr_real *mu) {
    const twr_params *p = &c->params;
    twr_real e = TWR_R(1.0) + p->delta + p->b;
    *mu = c->gains.k1 * (cs + c->rho * e) - c->rho / (TWR_R(1.0) + p->a);
    return dq / (TWR_R(1.0) + p->a) + *mu * thp;
}

/* V1 = kd V0 + kw W^2 / 2 of the law at a physical state, given cs = cos(theta)
 * (twr_lfb_reaction_v1). */
static inline twr_real twr__lfb_reaction_v1_sc(const twr_lfb_reaction *c, const twr_real state[4],
                                               twr_real speed_ref, twr_real cs) {
    const twr_params *p = &c->params;
    twr_real qp = state[TWR_XDOT] / p->speed_scale, thp = state[TWR_THETADOT] * p->time_scale;
    twr_real mu, w, v0;
    w = twr__reaction_w(c, qp - speed_ref / p->speed_scale, thp, cs, &mu);
    v0 = TWR_R(0.5) * twr__reaction_kinetic(c, cs) * thp * thp +
         (TWR_R(1.0) - cs) / (TWR_R(1.0) + p->a);
    return c->gains.kd * v0 + TWR_R(0.5) * c->gains.kw * w * w;
}

#ifdef TWR_USE_FLOAT
/*
 * The law at one physical state, microcontroller form (float build): the constants folded by
 * twr_lfb_reaction_init() and one division. With A = 1 + a, n = c + rho e, d = A + rho c and
 * P the kinetic coefficient, v = (kv Z + drift) d / P substituted into u gives
 *   u = [(A e - c^2)(kv Z - k1 s th'^2) d + (A e - c^2) mu s (1 + rho th'^2) + s (c - A th'^2) P]
 *       / (d P),
 * algebraically the law of the double build below. Returns the torque (N m) and writes the
 * status as a twr_real (a twr_ctrl_status).
 */
static inline twr_real twr__lfb_reaction_eval(const twr_lfb_reaction *c, twr_real x,
                                              twr_real xdot, twr_real theta, twr_real thetadot,
                                              twr_real s, twr_real cs, twr_real speed_ref,
                                              twr_real *status) {
    const twr_lfb_gains *g = &c->gains;
    twr_real A = TWR_R(1.0) + c->params.a, rh = c->rho;
    twr_real thp = thetadot * c->params.time_scale, tp2 = thp * thp;
    twr_real dq = (xdot - speed_ref) * c->inv_speed, n = cs + c->re;
    twr_real P = g->k1 * (n * n) - (A + TWR_R(2.0) * rh * cs + rh * c->re) * c->inv1a;
    twr_real mu = g->k1 * n - rh * c->inv1a;
    twr_real z = g->kd * n * thp + g->kw * (dq * c->inv1a + mu * thp);
    twr_real d = A + rh * cs, q = A * c->e - cs * cs;
    twr_real num = q * (g->kv * z - g->k1 * s * tp2) * d + q * mu * s * (TWR_R(1.0) + rh * tp2) +
                   s * (cs - A * tp2) * P;
    int singular = TWR_FABS(P) < c->singular_guard, bad;
    /* d P, or about 1 when singular (no division by zero), without a branch */
    twr_real den = d * P, out;
    den = singular ? TWR_R(1.0) : den;
    out = num / den * c->params.torque_scale;
    bad = !(twr__finite(x) & twr__finite(xdot) & twr__finite(theta) & twr__finite(thetadot));
    bad = bad | (!singular & !twr__finite(out));
    *status = bad ? (twr_real)TWR_CTRL_NONFINITE
                  : (singular ? (twr_real)TWR_CTRL_SINGULAR : (twr_real)TWR_CTRL_OK);
    return (bad | singular) ? TWR_R(0.0) : out;
}
#else
/* The law at one physical state (x, xdot, theta, thetadot) with s = sin theta, cs = cos
 * theta: returns the torque (N m) and writes the status as a twr_real (a twr_ctrl_status),
 * as twr__lfb_eval does for the paper's law. */
static inline twr_real twr__lfb_reaction_eval(const twr_lfb_reaction *c, twr_real x,
                                              twr_real xdot, twr_real theta, twr_real thetadot,
                                              twr_real s, twr_real cs, twr_real speed_ref,
                                              twr_real *status) {
    const twr_params *p = &c->params;
    const twr_lfb_gains *g = &c->gains;
    twr_real a = p->a, e = TWR_R(1.0) + p->delta + p->b, rh = c->rho;
    twr_real qp = xdot / p->speed_scale, thp = thetadot * p->time_scale;
    twr_real qp_ref = speed_ref / p->speed_scale;
    twr_real P, mu, w, z, tp2, d, drift, gamma, v, u, out;
    int finite, singular;
    P = twr__reaction_kinetic(c, cs);
    singular = TWR_FABS(P) < c->singular_guard;
    w = twr__reaction_w(c, qp - qp_ref, thp, cs, &mu);
    z = g->kd * (cs + rh * e) * thp + g->kw * w;
    tp2 = thp * thp;
    d = TWR_R(1.0) + a + rh * cs;
    drift = -g->k1 * s * tp2 + mu * s * (TWR_R(1.0) + rh * tp2) / d;
    gamma = -P / d;
    v = -(g->kv * z + drift) / (singular ? TWR_R(1.0) : gamma); /* no division by 0 (ISO C) */
    u = (((TWR_R(1.0) + a) * e - cs * cs) * v + s * cs - (TWR_R(1.0) + a) * s * thp * thp) / d;
    out = u * p->torque_scale;
    finite = twr__finite(x) & twr__finite(xdot) & twr__finite(theta) & twr__finite(thetadot);
    if (!finite || (!singular && !twr__finite(out))) {
        *status = (twr_real)TWR_CTRL_NONFINITE;
        return TWR_R(0.0);
    }
    *status = singular ? (twr_real)TWR_CTRL_SINGULAR : (twr_real)TWR_CTRL_OK;
    return singular ? TWR_R(0.0) : out;
}
#endif

#endif /* TWR_REACTION_INTERNAL_H */
