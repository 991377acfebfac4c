/* The reaction plant (the body feels -T) and its LFB law, in the operation order of
 * twr.plants.reaction and twr.controllers.lfb_reaction (docs/reaction-plant.md). */
#include <math.h>

#include "reaction_internal.h"

static int positive(twr_real v) { return twr__finite(v) && v > 0; }

void twr_reaction_dynamics(const twr_params *p, const twr_real state[4], twr_real torque,
                           twr_real dstate[4]) {
    twr_real s, c, xdd, tdd, xd = state[TWR_XDOT], td = state[TWR_THETADOT];
    twr__sincos(state[TWR_THETA], &s, &c);
    twr__accel(p, 1, s, c, td, torque, &xdd, &tdd); /* eq. 1r: the body gains -T */
    dstate[TWR_X] = xd;
    dstate[TWR_XDOT] = xdd;
    dstate[TWR_THETA] = td;
    dstate[TWR_THETADOT] = tdd;
}

void twr_reaction_rk4_step(const twr_params *p, const twr_real state[4], twr_real torque,
                           twr_real dt, twr_real out[4]) {
    twr__rk4_step(twr_reaction_dynamics, p, state, torque, dt, out);
}

/* Smallest |theta| where P equals the singular guard (the larger root in cos theta of a
 * quadratic), capped at pi/2: beyond it the guarded law gives no torque, and the body is on
 * the floor at pi/2 (lfb_reaction.certified_tilt). */
static twr_real certified_tilt(const twr_params *p, twr_real k1, twr_real rh, twr_real guard) {
    twr_real a = p->a, e = TWR_R(1.0) + p->delta + p->b, half_pi = TWR_R(1.5707963267948966);
    twr_real qa = k1 * (TWR_R(1.0) + a);
    twr_real qb = TWR_R(2.0) * rh * (k1 * (TWR_R(1.0) + a) * e - TWR_R(1.0));
    twr_real qc = k1 * (TWR_R(1.0) + a) * rh * rh * e * e - (TWR_R(1.0) + a) - rh * rh * e -
                  (TWR_R(1.0) + a) * guard;
    twr_real disc = qb * qb - TWR_R(4.0) * qa * qc, root, tt;
    if (disc < 0) return half_pi;
    root = (-qb + TWR_SQRT(disc)) / (TWR_R(2.0) * qa);
    if (root <= TWR_R(-1.0)) return half_pi;
    tt = TWR_ACOS(root < TWR_R(1.0) ? root : TWR_R(1.0));
    return tt < half_pi ? tt : half_pi;
}

int twr_lfb_reaction_init(twr_lfb_reaction *c, const twr_params *p, const twr_lfb_gains *gains,
                          twr_real singular_guard) {
    twr_lfb_reaction t;
    if (c == NULL || p == NULL || gains == NULL) return TWR_ERR_NULL;
    /* k1 > 0 here; its real bound, P(0) > 0 (k1 above the robot's k1_min, below 1 whenever
       r > 0: docs/reaction-plant.md section 5), is the guard check below */
    if (!(positive(gains->k1) && positive(gains->kd) && positive(gains->kv) &&
          positive(gains->kw)))
        return TWR_ERR_GAIN;
    t.params = *p;
    t.gains = *gains;
    t.rho = p->r / p->l;
    if (!(positive(singular_guard) && singular_guard < twr__reaction_kinetic(&t, TWR_R(1.0))))
        return TWR_ERR_GUARD;
    t.singular_guard = singular_guard;
    t.inv_speed = TWR_R(1.0) / p->speed_scale;
    t.inv1a = TWR_R(1.0) / (TWR_R(1.0) + p->a);
    t.e = TWR_R(1.0) + p->delta + p->b;
    t.re = t.rho * t.e;
    t.certified_tilt = certified_tilt(p, gains->k1, t.rho, singular_guard);
    t.omega1_level =
        gains->kd * ((TWR_R(1.0) - TWR_COS(t.certified_tilt)) / (TWR_R(1.0) + p->a));
    *c = t;
    return TWR_OK;
}

twr_ctrl_status twr_lfb_reaction_control(const twr_lfb_reaction *c, const twr_real state[4],
                                         twr_real speed_ref, twr_real *torque) {
    twr_real s, cs, status;
    twr__sincos(state[TWR_THETA], &s, &cs);
    *torque = twr__lfb_reaction_eval(c, state[TWR_X], state[TWR_XDOT], state[TWR_THETA],
                                     state[TWR_THETADOT], s, cs, speed_ref, &status);
    return (twr_ctrl_status)(int)status;
}

twr_real twr_lfb_reaction_v1(const twr_lfb_reaction *c, const twr_real state[4],
                             twr_real speed_ref) {
    twr_real s, cs;
    twr__sincos(state[TWR_THETA], &s, &cs);
    return twr__lfb_reaction_v1_sc(c, state, speed_ref, cs);
}

int twr_lfb_reaction_in_region(const twr_lfb_reaction *c, const twr_real state[4],
                               twr_real speed_ref) {
    twr_real v1 = twr_lfb_reaction_v1(c, state, speed_ref);
    return TWR_FABS(state[TWR_THETA]) < c->certified_tilt && v1 < c->omega1_level;
}
