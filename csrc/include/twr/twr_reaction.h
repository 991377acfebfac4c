/*
 * libtwr, the reaction plant: the motor's stator is fixed to the body, so the body feels the
 * reaction -T of the wheel torque (docs/reaction-plant.md). Its dynamics and RK4 step beside
 * those of eqs. 1-2, and the LFB law re-derived for it, twins of twr.plants.reaction and
 * twr.controllers.lfb_reaction (checked on tests/vectors/reaction_*.txt). Units, state
 * layout and status codes are those of twr/twr.h.
 */
#ifndef TWR_REACTION_H
#define TWR_REACTION_H

#include "twr/twr.h"

#ifdef __cplusplus
extern "C" {
#endif

/* cffi-begin: the declarations below are read by tools/libtwr_cffi.py */

/** Time derivative of the physical state on the reaction plant (eqs. 1r and 2).
 *  @param p plant @param state (m, m/s, rad, rad/s) @param torque motor torque, N m
 *  @param dstate output (m/s, m/s^2, rad/s, rad/s^2); may alias state. */
void twr_reaction_dynamics(const twr_params *p, const twr_real state[4], twr_real torque,
                           twr_real dstate[4]);

/** One classical RK4 step of the reaction plant with the torque held over the step.
 *  @param p plant @param state (SI) @param torque N m @param dt step, s
 *  @param out output state after dt (SI); may alias state. */
void twr_reaction_rk4_step(const twr_params *p, const twr_real state[4], twr_real torque,
                           twr_real dt, twr_real out[4]);

/** Set up the reaction plant's LFB law.
 *  @param c output @param p robot (from twr_params_init()) @param gains k1, kd, kv, kw > 0
 *  (k1 may be below 1: P(0) > singular_guard bounds it) @param singular_guard in (0, P(0)),
 *  1 (the Python default is 1e-3)
 *  @return ::TWR_OK or a negative ::twr_error (c is then left unchanged). */
int twr_lfb_reaction_init(twr_lfb_reaction *c, const twr_params *p, const twr_lfb_gains *gains,
                          twr_real singular_guard);

/** The reaction plant's LFB law: torque for a physical state.
 *  @param c controller @param state physical state (SI) @param speed_ref m/s
 *  @param torque output, N m; 0 unless the status is ::TWR_CTRL_OK
 *  @return ::TWR_CTRL_OK, ::TWR_CTRL_SINGULAR (|P| < guard) or ::TWR_CTRL_NONFINITE. */
twr_ctrl_status twr_lfb_reaction_control(const twr_lfb_reaction *c, const twr_real state[4],
                                         twr_real speed_ref, twr_real *torque);

/** V1 = kd V0 + kw W^2 / 2 of the reaction law at a physical state (NaN if not finite).
 *  @param c controller @param state physical state (SI) @param speed_ref m/s @return V1. */
twr_real twr_lfb_reaction_v1(const twr_lfb_reaction *c, const twr_real state[4],
                             twr_real speed_ref);

/** The Omega_1 monitor of the reaction law: 1 when |theta| < certified_tilt and V1 <
 *  omega1_level, 0 otherwise (also for a non-finite state). */
int twr_lfb_reaction_in_region(const twr_lfb_reaction *c, const twr_real state[4],
                               twr_real speed_ref);

/** Wrap the reaction plant's LFB law for the rollout. @param out output
 *  @param c initialised law @return ::TWR_OK or ::TWR_ERR_NULL. */
int twr_controller_lfb_reaction(twr_controller *out, const twr_lfb_reaction *c);

/* cffi-end */

#ifdef __cplusplus
}
#endif

#endif /* TWR_REACTION_H */
