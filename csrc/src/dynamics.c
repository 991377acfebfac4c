/* The plant of eqs. 1-2 and one RK4 step with a held torque. */
#include "twr_internal.h"

void twr_dynamics(const twr_params *p, const twr_real state[4], twr_real torque,
                  twr_real dstate[4]) {
    twr_real s, c, xdd, tdd, xd = state[TWR_XDOT], td = state[TWR_THETADOT];
    twr__sincos(state[TWR_THETA], &s, &c);
    twr__accel(p, 0, s, c, td, torque, &xdd, &tdd);
    dstate[TWR_X] = xd;
    dstate[TWR_XDOT] = xdd;
    dstate[TWR_THETA] = td;
    dstate[TWR_THETADOT] = tdd;
}

void twr__rk4_step(twr__plant_fn dynamics, const twr_params *p, const twr_real state[4],
                   twr_real torque, twr_real dt, twr_real out[4]) {
    twr_real d1[4], d2[4], d3[4], d4[4], xs[4];
    twr_real h2 = TWR_R(0.5) * dt, h6 = dt / TWR_R(6.0);
    int i;
    dynamics(p, state, torque, d1);
    for (i = 0; i < 4; i++) xs[i] = state[i] + h2 * d1[i];
    dynamics(p, xs, torque, d2);
    for (i = 0; i < 4; i++) xs[i] = state[i] + h2 * d2[i];
    dynamics(p, xs, torque, d3);
    for (i = 0; i < 4; i++) xs[i] = state[i] + dt * d3[i];
    dynamics(p, xs, torque, d4);
    for (i = 0; i < 4; i++)
        out[i] = state[i] + h6 * (d1[i] + TWR_R(2.0) * d2[i] + TWR_R(2.0) * d3[i] + d4[i]);
}

void twr_rk4_step(const twr_params *p, const twr_real state[4], twr_real torque, twr_real dt,
                  twr_real out[4]) {
    twr__rk4_step(twr_dynamics, p, state, torque, dt, out);
}
