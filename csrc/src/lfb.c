/* The LFB law (eqs. 10-18, corrected reading and printed variant), its V1 and the
 * Omega_1 monitor. */
#include <math.h>

#include "twr_internal.h"

static int positive(twr_real v) { return twr__finite(v) && v > 0; }

twr_real twr_lfb_theta_tilde(twr_real k1) {
    if (!(twr__finite(k1) && k1 > TWR_R(1.0))) return (twr_real)NAN;
    return TWR_ACOS(TWR_R(1.0) / TWR_SQRT(k1));
}

int twr_lfb_init(twr_lfb *c, const twr_params *p, const twr_lfb_gains *gains,
                 twr_lfb_variant variant, twr_real singular_guard) {
    twr_real tt;
    if (c == NULL || p == NULL || gains == NULL) return TWR_ERR_NULL;
    if (!(positive(gains->k1) && gains->k1 > TWR_R(1.0) && positive(gains->kd) &&
          positive(gains->kv) && positive(gains->kw)))
        return TWR_ERR_GAIN;
    if (variant != TWR_LFB_CORRECTED && variant != TWR_LFB_PRINTED) return TWR_ERR_VARIANT;
    if (!(positive(singular_guard) && singular_guard < gains->k1 - TWR_R(1.0)))
        return TWR_ERR_GUARD;
    tt = twr_lfb_theta_tilde(gains->k1);
    c->params = *p;
    c->gains = *gains;
    c->variant = variant;
    c->singular_guard = singular_guard;
    c->theta_tilde = tt;
    /* the certified set ends where |1 - k1 cos^2| reaches the guard, not at theta_tilde:
       beyond it the guarded law gives no torque (lfb.certified_tilt) */
    c->certified_tilt = TWR_ACOS(TWR_SQRT((TWR_R(1.0) + singular_guard) / gains->k1));
    c->omega1_level =
        gains->kd * ((TWR_R(1.0) - TWR_COS(c->certified_tilt)) / (TWR_R(1.0) + p->a));
    c->folded = twr__lfb_constants(p, gains, variant, singular_guard);
    return TWR_OK;
}

twr_ctrl_status twr_lfb_control(const twr_lfb *c, const twr_real state[4], twr_real speed_ref,
                                twr_real *torque) {
    const twr__lfb_k *k = &c->folded;
    twr_real s, cs, status;
    twr__sincos(state[TWR_THETA], &s, &cs);
    *torque = twr__lfb_eval(k, state[TWR_XDOT], state[TWR_THETA], state[TWR_THETADOT],
                            state[TWR_X], s, cs, speed_ref * k->inv_speed, &status);
    return (twr_ctrl_status)(int)status;
}

twr_real twr_lfb_v(const twr_lfb *c, const twr_real nstate[4], twr_real qp_ref) {
    twr__lfb_k k = c->folded;
    twr_real s, cs, thp = nstate[TWR_THETADOT], dq = nstate[TWR_XDOT] - qp_ref, w, z, beta;
    twr__sincos(nstate[TWR_THETA], &s, &cs);
    w = k.printed ? (dq + k.k1 * thp * cs) * k.inv1a : dq * k.inv1a + k.k1 * thp * cs;
    z = k.kd * thp * cs + k.kw_eff * w;
    beta = s * (cs * k.inv1a - thp * thp);
    return -(k.kv * z + k.k1 * beta) / ((TWR_R(1.0) - k.k1 * cs * cs) * k.inv1a);
}

twr_real twr_lfb_v1(const twr_lfb *c, const twr_real state[4], twr_real speed_ref) {
    twr_real s, cs;
    twr__sincos(state[TWR_THETA], &s, &cs);
    return twr__lfb_v1_sc(c, state, speed_ref, cs);
}

int twr_lfb_in_region(const twr_lfb *c, const twr_real state[4], twr_real speed_ref) {
    twr_real v1 = twr_lfb_v1(c, state, speed_ref);
    return TWR_FABS(state[TWR_THETA]) < c->certified_tilt && v1 < c->omega1_level;
}
