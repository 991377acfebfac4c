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

#endif /* TWR_REACTION_INTERNAL_H */
