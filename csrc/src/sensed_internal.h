/*
 * The pieces of the sampled loop with the hardware that its two kernels share
 * (rollout_sensed.c, one member at a time; rollout_sensed_lanes.c, members in lanes), so that
 * both give the same bits: the motor's arithmetic, the output of the law and its delay line.
 * Branch-free in twr_real where a lane loop calls it (selections are ternaries).
 */
#ifndef TWR_SENSED_INTERNAL_H
#define TWR_SENSED_INTERNAL_H

#include "reaction_internal.h"
#include "rollout_internal.h"
#include "twr/twr_sensed.h"

/* np.clip(v, -limit, limit), NaN passing through. */
static inline twr_real twr__clip(twr_real v, twr_real limit) {
    return v > limit ? limit : (v < -limit ? -limit : v);
}

/* twr_motor_voltage(): the driver's voltage for a torque request at a relative wheel speed
 * (rad/s), clipped to the supply; *at_supply (twr_real 0 or 1) when the supply clipped it. */
static inline twr_real twr__motor_voltage(const twr_motor *m, twr_real torque, twr_real speed,
                                          twr_real *at_supply) {
    twr_real current = torque / m->torque_per_amp;
    twr_real emf = m->emf_per_speed * speed;
    twr_real wanted = m->resistance * current + emf;
    *at_supply = TWR_FABS(wanted) > m->supply_voltage ? TWR_R(1.0) : TWR_R(0.0);
    return twr__clip(wanted, m->supply_voltage);
}

/* twr_motor_steady_current(): (V - Ke N w) / R, A. */
static inline twr_real twr__motor_steady_current(const twr_motor *m, twr_real voltage,
                                                 twr_real speed) {
    twr_real emf = m->emf_per_speed * speed;
    return (voltage - emf) / m->resistance;
}

/* twr_motor_torque_of_current(): N m, *limited (0 or 1) when the current limit clipped it. */
static inline twr_real twr__motor_torque_of_current(const twr_motor *m, twr_real current,
                                                    twr_real *limited) {
    *limited = TWR_FABS(current) > m->current_limit ? TWR_R(1.0) : TWR_R(0.0);
    return m->torque_per_amp * twr__clip(current, m->current_limit);
}

/* The relative wheel speed xdot / r - thetadot of a state, rad/s. */
static inline twr_real twr__wheel_speed(const twr_params *p, twr_real xdot, twr_real thetadot) {
    return xdot / p->r - thetadot;
}

/* The torque the wheels get at a state (xdot, thetadot) from the held command: the command
 * itself without a motor; with one, from its winding current (the settled current of the
 * voltage at that state unless the motor is inductive) and the current limit (*limited). */
static inline twr_real twr__sensed_applied(const twr_params *p, const twr_motor *m,
                                           twr_real xdot, twr_real thetadot, twr_real cmd,
                                           twr_real current, twr_real *limited) {
    if (m == NULL) {
        *limited = 0;
        return cmd;
    }
    current = m->inductive ? current
                           : twr__motor_steady_current(m, cmd, twr__wheel_speed(p, xdot, thetadot));
    return twr__motor_torque_of_current(m, current, limited);
}

/* The law's saturated torque (its flag *sat, its status *st) turned into the held command:
 * with a motor, the driver's voltage at the wheel speed of the state the law saw. */
static inline twr_real twr__sensed_command(const twr_params *p, const twr_motor *m,
                                           twr_real xdot, twr_real thetadot, twr_real torque,
                                           twr_real *sat) {
    twr_real supply;
    if (m == NULL) return torque;
    torque = twr__motor_voltage(m, torque, twr__wheel_speed(p, xdot, thetadot), &supply);
    *sat = (*sat != 0 || supply != 0) ? TWR_R(1.0) : TWR_R(0.0);
    return torque;
}

/* An output of the law: the command held (torque N m, or the motors' voltage V), its
 * saturation flag and its control status (as twr_real, like the lanes). */
typedef struct twr__held {
    twr_real cmd, sat, st;
} twr__held;

/* Queue o in a delay line of `periods` outputs (3 reals each, *head its oldest); return the
 * output queued `periods` instants ago (o itself without a delay). */
static inline twr__held twr__delay_push(twr_real *line, long periods, long *head, twr__held o) {
    twr_real *slot;
    twr__held out;
    if (periods == 0) return o;
    slot = line + 3 * *head;
    out.cmd = slot[0], out.sat = slot[1], out.st = slot[2];
    slot[0] = o.cmd, slot[1] = o.sat, slot[2] = o.st;
    *head = (*head + 1) % periods;
    return out;
}

/* TWR_OK or the error code of the sampled loop's settings (after twr__rollout_check). */
int twr__sensed_check(const twr_rollout_config *cfg, const twr_sensed *ss,
                      const twr_rollout_output *out);

/* What the law sees at sample j of member i with true state x: the state plus its noise, or
 * the estimate e makes from the instruments read at x (their accelerations from the command
 * `before` applied at x with the winding current). */
void twr__sensed_seen(const twr_params *plant, twr__plant_fn f, const twr_sensed *ss, size_t i,
                      long j, const twr_real x[4], twr_real before, twr_real current,
                      twr_estimator_state *e, twr_real seen[4]);

/* The output of the law at a seen state (the held command, its flag and status). */
twr__held twr__sensed_law(const twr_params *plant, const twr_controller *ctrl,
                          const twr_motor *m, const twr_real seen[4], twr_real ref,
                          twr_real limit);

/* twr_rollout_sensed_scalar() (rollout_sensed.c) on arguments already checked. */
void twr__sensed_scalar(const twr_params *plant, const twr_controller *ctrl,
                        const twr_rollout_config *cfg, const twr_sensed *ss, size_t n,
                        const twr_real *x0, twr_rollout_output *out);

#endif /* TWR_SENSED_INTERNAL_H */
