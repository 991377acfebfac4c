/*
 * The motors, the instruments and the estimators of twr/twr_sensed.h, in the operation order
 * of twr.hardware.motor, twr.hardware.instruments and twr.hardware.estimators. The instruments and the complementary
 * filter take sin, cos, atan2 and floor from libm (as numpy's do; they may differ by an ulp:
 * tests/tolerances.py SENSED_C_VS_PYTHON).
 */
#include <math.h>

#include "sensed_internal.h"

#ifdef TWR_USE_FLOAT
#define SENSED_SIN sinf
#define SENSED_COS cosf
#define SENSED_ATAN2 atan2f
#define SENSED_FLOOR floorf
#else
#define SENSED_SIN sin
#define SENSED_COS cos
#define SENSED_ATAN2 atan2
#define SENSED_FLOOR floor
#endif

twr_real twr_motor_voltage(const twr_motor *m, twr_real torque, twr_real speed, int *at_supply) {
    twr_real supply, v = twr__motor_voltage(m, torque, speed, &supply);
    if (at_supply) *at_supply = supply != 0;
    return v;
}

twr_real twr_motor_steady_current(const twr_motor *m, twr_real voltage, twr_real speed) {
    return twr__motor_steady_current(m, voltage, speed);
}

twr_real twr_motor_torque_of_current(const twr_motor *m, twr_real current, int *limited) {
    twr_real flag, torque = twr__motor_torque_of_current(m, current, &flag);
    if (limited) *limited = flag != 0;
    return torque;
}

void twr_instruments_read(const twr_instruments *ins, const twr_params *p,
                          const twr_real state[4], twr_real xddot, twr_real thetaddot,
                          const twr_real draw[4], twr_readings *out) {
    twr_real theta = state[TWR_THETA], thetadot = state[TWR_THETADOT];
    twr_real h = ins->accel_height, g = p->g;
    twr_real s = SENSED_SIN(theta), c = SENSED_COS(theta), angle;
    out->accel_forward = xddot * c + h * thetaddot - g * s + draw[2];
    out->accel_up = xddot * s - h * (thetadot * thetadot) + g * c + draw[3];
    out->gyro = thetadot + draw[0] + draw[1];
    angle = state[TWR_X] / p->r - theta;
    if (ins->encoder_step > 0)
        angle = SENSED_FLOOR(angle / ins->encoder_step) * ins->encoder_step;
    out->wheel_angle = angle;
}

/* export-begin: twr export-c --estimator kalman copies the functions from here to export-end
 * into twr_kalman.h as static inline functions (twr.firmware.kalman) */
void twr_estimator_reset(twr_estimator_state *e) {
    int q;
    e->started = 0;
    e->theta = e->bias = e->angle = e->speed = e->last_speed = e->last_rate = 0;
    for (q = 0; q < 5; q++) e->z[q] = 0;
}

/* export-end */

void twr_complementary_update(const twr_complementary_config *c, twr_estimator_state *e,
                              const twr_readings *r, twr_real state[4]) {
    twr_real rate, wheel_rate, forward = r->accel_forward, up = r->accel_up, tilt, predicted,
                                error;
    if (!e->started) { /* first reading: the accelerometer's tilt, at rest */
        e->started = 1;
        e->theta = SENSED_ATAN2(-r->accel_forward, r->accel_up);
        e->bias = 0;
        e->angle = r->wheel_angle;
        e->speed = 0;
        e->last_speed = 0;
        e->last_rate = r->gyro;
    }
    rate = r->gyro - e->bias;
    wheel_rate = (r->wheel_angle - e->angle) / c->period + rate;
    e->angle = r->wheel_angle;
    e->last_speed = e->speed;
    e->speed = e->speed + c->speed_blend * (c->radius * wheel_rate - e->speed);
    if (c->compensate) { /* the body's acceleration at the accelerometer taken out */
        twr_real xddot = (e->speed - e->last_speed) / c->period;
        twr_real thetaddot = (rate - e->last_rate) / c->period;
        twr_real s = SENSED_SIN(e->theta), co = SENSED_COS(e->theta);
        forward = forward - xddot * co - c->height * thetaddot;
        up = up - xddot * s + c->height * (rate * rate);
    }
    tilt = SENSED_ATAN2(-forward, up);
    e->last_rate = rate;
    predicted = e->theta + c->period * rate;
    error = tilt - predicted;
    e->theta = predicted + c->blend * error;
    e->bias = e->bias - c->bias_gain * c->period * error;
    state[TWR_X] = c->radius * (r->wheel_angle + e->theta);
    state[TWR_XDOT] = e->speed;
    state[TWR_THETA] = e->theta;
    state[TWR_THETADOT] = rate;
}

/* export-begin */
void twr_kalman_update(const twr_kalman_config *k, twr_estimator_state *e,
                       const twr_readings *r, twr_real u, twr_real state[4]) {
    twr_real prior[5], y[3], innovation[3];
    int i, j;
    y[0] = r->gyro;
    y[1] = r->accel_forward;
    y[2] = r->wheel_angle;
    if (!e->started) { /* first reading: still, at the pitch the accelerometer's model gives */
        twr_real tilt = (y[1] - u * k->D[1]) / k->C[1][2];
        e->started = 1;
        for (i = 0; i < 5; i++) prior[i] = 0;
        prior[TWR_THETA] = tilt;
        prior[TWR_X] = k->radius * (r->wheel_angle + tilt);
    } else {
        for (i = 0; i < 5; i++) {
            twr_real acc = 0;
            for (j = 0; j < 5; j++) acc += e->z[j] * k->A[i][j];
            prior[i] = acc + u * k->B[i];
        }
    }
    for (i = 0; i < 3; i++) {
        twr_real acc = 0;
        for (j = 0; j < 5; j++) acc += prior[j] * k->C[i][j];
        innovation[i] = y[i] - acc - u * k->D[i];
    }
    for (i = 0; i < 5; i++) {
        twr_real acc = 0;
        for (j = 0; j < 3; j++) acc += innovation[j] * k->K[i][j];
        e->z[i] = prior[i] + acc;
    }
    for (i = 0; i < 4; i++) state[i] = e->z[i];
}
/* export-end */
