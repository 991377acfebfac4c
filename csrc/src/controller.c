/* The controller wrapper of the rollouts (twr_controller): any of the laws behind one call.
 * Kept apart from the laws so that an exported controller (twr export-c) compiles one law's
 * files without the others. */
#include "twr/twr_reaction.h"
#include "twr_internal.h"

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

int twr_controller_lfb_reaction(twr_controller *out, const twr_lfb_reaction *c) {
    if (out == NULL || c == NULL) return TWR_ERR_NULL;
    out->kind = TWR_CONTROLLER_LFB_REACTION;
    out->lfb_reaction = *c;
    return TWR_OK;
}

twr_ctrl_status twr_control(const twr_controller *c, const twr_real state[4],
                            twr_real speed_ref, twr_real *torque) {
    if (c->kind == TWR_CONTROLLER_LQR) return twr_lqr_control(&c->lqr, state, speed_ref, torque);
    if (c->kind == TWR_CONTROLLER_LFB_REACTION)
        return twr_lfb_reaction_control(&c->lfb_reaction, state, speed_ref, torque);
    return twr_lfb_control(&c->lfb, state, speed_ref, torque);
}
