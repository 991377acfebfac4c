/* Linear state feedback T = -K z (the LQR baseline) and the controller wrapper. */
#include "twr/twr_reaction.h"
#include "twr_internal.h"

int twr_lqr_init(twr_lqr *c, const twr_real *K, int include_position) {
    int i, n = include_position ? 4 : 3;
    if (c == NULL || K == NULL) return TWR_ERR_NULL;
    if (include_position != 0 && include_position != 1) return TWR_ERR_VARIANT;
    for (i = 0; i < n; i++)
        if (!twr__finite(K[i])) return TWR_ERR_GAIN;
    for (i = 0; i < 4; i++) c->K[i] = i < n ? K[i] : TWR_R(0.0);
    c->include_position = include_position;
    return TWR_OK;
}

twr_ctrl_status twr_lqr_control(const twr_lqr *c, const twr_real state[4], twr_real speed_ref,
                                twr_real *torque) {
    twr_real status;
    *torque = twr__lqr_eval(c, state[TWR_X], state[TWR_XDOT], state[TWR_THETA],
                            state[TWR_THETADOT], speed_ref, &status);
    return (twr_ctrl_status)(int)status;
}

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
    return TWR_OK;
}

twr_ctrl_status twr_control(const twr_controller *c, const twr_real state[4],
                            twr_real speed_ref, twr_real *torque) {
    if (c->kind == TWR_CONTROLLER_LQR) return twr_lqr_control(&c->lqr, state, speed_ref, torque);
    if (c->kind == TWR_CONTROLLER_LFB_REACTION)
        return twr_lfb_reaction_control(&c->lfb_reaction, state, speed_ref, torque);
    return twr_lfb_control(&c->lfb, state, speed_ref, torque);
}
