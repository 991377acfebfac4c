/* The argument array of the page's glue (web_io()): index of each slot. Written by
 * web/tools/gen_web_vectors.py from web/tools/web_abi.py; do not edit. */
#ifndef TWR_WEB_IO_H
#define TWR_WEB_IO_H

/** body mass, kg */
#define WEB_IO_M 0
/** mass of both wheels, kg */
#define WEB_IO_m 1
/** inertia of both wheels about the axle, kg m^2 */
#define WEB_IO_I 2
/** body inertia about its centre of mass, kg m^2 */
#define WEB_IO_Ip 3
/** centre-of-mass height above the axle, m */
#define WEB_IO_l 4
/** wheel radius, m */
#define WEB_IO_r 5
/** gravitational acceleration, m/s^2 */
#define WEB_IO_g 6
/** controller kind: 0 LFB of eqs. 1-2, 1 LQR, 2 LFB of the reaction plant */
#define WEB_IO_KIND 7
/** LFB k1, 1 */
#define WEB_IO_K1 8
/** LFB kd, 1 */
#define WEB_IO_KD 9
/** LFB kv, 1 */
#define WEB_IO_KV 10
/** LFB kw, 1 */
#define WEB_IO_KW 11
/** LFB singular guard, 1 */
#define WEB_IO_GUARD 12
/** LQR gain on (xdot - xdot_ref, theta, thetadot): N s, N m/rad, N m s/rad (3 reals) */
#define WEB_IO_K3 13
/** RK4 step, s */
#define WEB_IO_DT 16
/** symmetric limit on the total wheel torque, N m (0: none) */
#define WEB_IO_TORQUE_LIMIT 17
/** RK4 steps the torque is held (0: law at every stage) */
#define WEB_IO_HOLD_STEPS 18
/** |theta| at which the robot has fallen, rad */
#define WEB_IO_FALL_ANGLE 19
/** speed reference, m/s */
#define WEB_IO_SPEED_REF 20
/** LFB variant (a twr_lfb_variant, 0 corrected) */
#define WEB_IO_VARIANT 21
/** LQR on the position too: 0 uses K3, 1 uses K4 */
#define WEB_IO_POSITION 22
/** LQR gain on (x, xdot, theta, thetadot) (4 reals) */
#define WEB_IO_K4 23
/** plant integrated: 0 paper (eqs. 1-2), 1 reaction (the body feels -T) */
#define WEB_IO_PLANT 27
/** state x, xdot, theta, thetadot (m, m/s, rad, rad/s) (4 reals) */
#define WEB_IO_STATE 0
/** torque of web_control(), N m */
#define WEB_IO_TORQUE 0
/** Length of the array, reals. */
#define WEB_IO_SIZE 32

#endif
