/* The controller wrapper of the rollouts (twr_controller): any of the laws behind one call.
 * Kept apart from the laws so that an exported controller (twr export-c) compiles one law's
 * files without the others. */
#include "reaction_internal.h"

int twr_controller_lfb(twr_controller *out, const twr_lfb *lfb) {
    if (out == NULL || lfb == NULL) return TWR_ERR_NULL;
    out->kind = TWR_CONTROLLER_LFB;
    out->lfb = *lfb;
    return TWR_OK;
}

int twr_controller_lqr(twr_controller *out, const twr_lqr *lqr) {
    if (out == NULL || lqr == NULL) return TWR_ERR_NULL;
    out->kind = TWR_CONTROLLER_LQR;
    out->lqr = *lqr;
    out->lqr_has_cost = 0; /* a new law: no cost matrix until twr_controller_lqr_cost() */
    return TWR_OK;
}

int twr_controller_lfb_reaction(twr_controller *out, const twr_lfb_reaction *c) {
    if (out == NULL || c == NULL) return TWR_ERR_NULL;
    out->kind = TWR_CONTROLLER_LFB_REACTION;
    out->lfb_reaction = *c;
    return TWR_OK;
}

int twr_controller_lqr_cost(twr_controller *c, const twr_real *P) {
    int i, n;
    if (c == NULL || P == NULL) return TWR_ERR_NULL;
    if (c->kind != TWR_CONTROLLER_LQR) return TWR_ERR_VARIANT;
    n = c->lqr.include_position ? 4 : 3;
    for (i = 0; i < n * n; i++)
        if (!twr__finite(P[i])) return TWR_ERR_GAIN;
    for (i = 0; i < 16; i++) c->lqr_cost[i] = i < n * n ? P[i] : TWR_R(0.0);
    c->lqr_has_cost = 1;
    return TWR_OK;
}

twr_real twr__controller_v_sc(const twr_controller *c, const twr_real state[4],
                              twr_real speed_ref, twr_real s, twr_real cs) {
    (void)s;
    if (c->kind == TWR_CONTROLLER_LQR) return twr__lqr_cost(c, state, speed_ref);
    if (c->kind == TWR_CONTROLLER_LFB_REACTION)
        return twr__lfb_reaction_v1_sc(&c->lfb_reaction, state, speed_ref, cs);
    return twr__lfb_v1_sc(&c->lfb, state, speed_ref, cs);
}

twr_real twr_controller_lyapunov(const twr_controller *c, const twr_real state[4],
                                 twr_real speed_ref) {
    twr_real s, cs;
    twr__sincos(state[TWR_THETA], &s, &cs);
    return twr__controller_v_sc(c, state, speed_ref, s, cs);
}

twr_ctrl_status twr_control(const twr_controller *c, const twr_real state[4],
                            twr_real speed_ref, twr_real *torque) {
    if (c->kind == TWR_CONTROLLER_LQR) return twr_lqr_control(&c->lqr, state, speed_ref, torque);
    if (c->kind == TWR_CONTROLLER_LFB_REACTION)
        return twr_lfb_reaction_control(&c->lfb_reaction, state, speed_ref, torque);
    return twr_lfb_control(&c->lfb, state, speed_ref, torque);
}
