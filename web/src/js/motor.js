// The wheels' DC gear motors and their driver (twr.hardware.motor: MotorModel, MotorDrive), ported line
// by line. One motor per wheel turns the wheel relative to the body, at the relative wheel speed
// w = xdot / r - thetadot; a torque request becomes the driver's voltage (the current it needs
// times R plus the back-EMF at the speed the driver measures, clipped to the supply), and the
// torque the wheels get follows from that voltage and the speed of each state (the back-EMF, the
// current limit), or with inductance from the winding current, a state advanced once a step.
// The motor's numbers come from the library (generated.js: twr.hardware.motor.MOTOR_PRESETS).

import { DEFAULTS } from './generated.js';

/** Motors per robot (one per wheel); the laws' torques are totals of both (twr.hardware.motor.N_MOTORS). */
export const N_MOTORS = 2;

/** The library's motor presets (twr.hardware.motor.MOTOR_PRESETS), SI fields of MotorModel. */
export const MOTOR_PRESETS = DEFAULTS.motors;

/** Total wheel torque per ampere of winding current, 2 eta N Kt (N m/A). */
export function wheelTorquePerAmp(m) {
  return N_MOTORS * m.gear_efficiency * m.gear_ratio * m.torque_constant;
}

/** Back-EMF per rad/s of relative wheel speed, Ke N (V s/rad). */
export function backEmfPerWheelSpeed(m) {
  return m.back_emf_constant * m.gear_ratio;
}

/** Rotor inertia of both motors seen at the wheels, 2 N^2 J (kg m^2). */
export function reflectedInertia(m) {
  return N_MOTORS * m.gear_ratio ** 2 * m.rotor_inertia;
}

/** MotorModel.check_robot's reason when the robot's I cannot include the motors' reflected rotor
 * inertia, or null. */
export function robotProblem(m, params) {
  const J = reflectedInertia(m);
  if (params.I >= J) return null;
  return `the robot's I (${params.I} kg m²) must include the motors' reflected rotor inertia 2 N² J = ${Number(J.toPrecision(6))} kg m²`;
}

const clip = (v, limit) => Math.min(Math.max(v, -limit), limit);

/** MotorModel.voltage: {voltage, atSupply} for a total torque request (N m) at the relative
 * wheel speed (rad/s). */
export function voltage(m, torque, speed) {
  const current = torque / wheelTorquePerAmp(m);
  const emf = backEmfPerWheelSpeed(m) * speed;
  const wanted = m.resistance * current + emf;
  const limit = m.supply_voltage;
  return { voltage: clip(wanted, limit), atSupply: Math.abs(wanted) > limit };
}

/** MotorModel.steady_current: the settled winding current (A) before the current limit. */
export function steadyCurrent(m, volts, speed) {
  const emf = backEmfPerWheelSpeed(m) * speed;
  return (volts - emf) / m.resistance;
}

/** MotorModel.torque_of_current: {torque (total, N m), limited (the current limit active)}. */
export function torqueOfCurrent(m, current) {
  const limit = m.current_limit;
  return { torque: wheelTorquePerAmp(m) * clip(current, limit), limited: Math.abs(current) > limit };
}

/** MotorModel.torque: the torque without inductance. */
export function torque(m, volts, speed) {
  return torqueOfCurrent(m, steadyCurrent(m, volts, speed));
}

/** MotorModel.current_after: the winding current after dt s at a constant voltage and speed
 * (the exact solution of L di/dt = V - R i - Ke N w; the settled current when L = 0). */
export function currentAfter(m, current, volts, speed, dt) {
  const target = steadyCurrent(m, volts, speed);
  if (m.inductance === 0) return target;
  const decay = Math.exp((-dt * m.resistance) / m.inductance);
  return target + (current - target) * decay;
}

/** twr.hardware.motor.MotorDrive for one robot: the driver's voltage at a control instant, the torque at
 * a state, the winding current (inductance only). */
export class MotorDrive {
  constructor(motor, radius) {
    this.motor = motor;
    this.radius = radius;
    this.current = 0;
  }

  /** Relative wheel-body speed xdot / r - thetadot (rad/s) of a state. */
  wheelSpeed(state) {
    return state[1] / this.radius - state[3];
  }

  /** {voltage, atSupply} for a total torque request (N m) at the (sensed) state. */
  command(torqueRequest, state) {
    return voltage(this.motor, torqueRequest, this.wheelSpeed(state));
  }

  /** {torque, limited} at a state under the held voltage. */
  torque(volts, state) {
    if (this.motor.inductance === 0) return torque(this.motor, volts, this.wheelSpeed(state));
    return torqueOfCurrent(this.motor, this.current);
  }

  /** Advance the winding current over one step of dt s from the step's starting state. */
  advance(volts, state, dt) {
    if (this.motor.inductance > 0) this.current = currentAfter(this.motor, this.current, volts, this.wheelSpeed(state), dt);
  }
}
