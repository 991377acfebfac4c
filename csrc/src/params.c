/* Robot parameters: validation (ranges of twr.params.RobotParams) and derived groups. */
#include <math.h>

#include "twr_internal.h"

static int in_range(twr_real v, twr_real high) { return twr__finite(v) && v > 0 && v <= high; }

int twr_params_init(twr_params *p, twr_real M, twr_real m, twr_real I, twr_real Ip,
                    twr_real l, twr_real r, twr_real g) {
    if (p == NULL) return TWR_ERR_NULL;
    if (!(in_range(M, TWR_R(1.0e4)) && in_range(m, TWR_R(1.0e4)) && in_range(I, TWR_R(1.0e3)) &&
          in_range(Ip, TWR_R(1.0e4)) && in_range(l, TWR_R(100.0)) && in_range(r, TWR_R(10.0)) &&
          in_range(g, TWR_R(100.0))))
        return TWR_ERR_PARAM;
    p->M = M;
    p->m = m;
    p->I = I;
    p->Ip = Ip;
    p->l = l;
    p->r = r;
    p->g = g;
    p->a = Ip / (M * (l * l));
    p->delta = m / M;
    p->b = I / (M * (r * r));
    p->time_scale = TWR_SQRT(l / g);
    p->speed_scale = TWR_SQRT(g * l);
    p->torque_scale = M * g * r;
    p->Ml = M * l;
    p->Ml2_Ip = M * l * l + Ip;
    p->a21 = r * (M + m) + I / r;
    p->Mlr = M * l * r;
    p->Mgl = M * g * l;
    return TWR_OK;
}

void twr_to_normalised_state(const twr_params *p, const twr_real state[4], twr_real nstate[4]) {
    nstate[TWR_X] = state[TWR_X] / p->l;
    nstate[TWR_XDOT] = state[TWR_XDOT] / p->speed_scale;
    nstate[TWR_THETA] = state[TWR_THETA];
    nstate[TWR_THETADOT] = state[TWR_THETADOT] / (TWR_R(1.0) / p->time_scale);
}

void twr_to_physical_state(const twr_params *p, const twr_real nstate[4], twr_real state[4]) {
    state[TWR_X] = nstate[TWR_X] * p->l;
    state[TWR_XDOT] = nstate[TWR_XDOT] * p->speed_scale;
    state[TWR_THETA] = nstate[TWR_THETA];
    state[TWR_THETADOT] = nstate[TWR_THETADOT] * (TWR_R(1.0) / p->time_scale);
}

twr_real twr_pfl_input(const twr_params *p, twr_real theta, twr_real thetap, twr_real v) {
    twr_real s, c;
    twr_real one_a = TWR_R(1.0) + p->a;
    twr__sincos(theta, &s, &c);
    return (TWR_R(1.0) + p->delta + p->b - c * c / one_a) * v + s * c / one_a -
           thetap * thetap * s;
}
