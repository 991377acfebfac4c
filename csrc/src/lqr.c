/* Linear state feedback T = -K z (the LQR baseline). */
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
