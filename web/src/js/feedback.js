// The feedback path of a sampled loop: what the law sees at each control instant. Exact state
// (the library's rollout, engine.js), the state plus white noise with a transport delay
// (twr.hardware.sensing.SensorModel), or an MPU-6050-class IMU and wheel encoders
// (twr.hardware.instruments.INSTRUMENT_PRESETS["mpu6050"]) read by the complementary or the Kalman
// filter of twr.hardware.estimators. The loop is the numpy engine's (src/twr/sim/engines/numpy_rk4.py): the
// law (web_control at the sensed state) and the plant (web_rk4_step with the held torque, on
// the true state) stay the library's; only the noise, the instruments and the filters are
// here. The noise comes from the page's own seeded generator (a link reproduces a run); the
// unit tests feed the numbers the Python library drew instead (web/test/vectors, key feedback).

import { DEFAULTS } from './generated.js';
import { linearise } from './model.js';
import { solve } from './lqr.js';
import { SIM } from './engine.js';
import { MotorDrive, backEmfPerWheelSpeed, robotProblem, wheelTorquePerAmp } from './motor.js';

/** The page's feedback paths: exact state (with a delay, this loop; without, the library's
 * rollout), noisy state with delay, instruments through an estimator. */
export const FEEDBACK_MODES = ['exact', 'noisy', 'complementary', 'kalman'];

/** The library's settings of the page's instruments and estimators (generated.js). */
export const INSTRUMENTS = DEFAULTS.instruments;
export const COMPLEMENTARY = DEFAULTS.complementary;
export const KALMAN = DEFAULTS.kalman;

/** Whether a scenario's feedback path needs this loop (anything but the exact state without
 * delay, which is the library's rollout itself). */
export function needsLoop(feedback) {
  return Boolean(feedback) && (feedback.mode !== 'exact' || feedback.delay > 0 || Boolean(feedback.motor));
}

// ------------------------------------------------------------------ the page's noise

/** Standard normal numbers from a seeded generator: xoshiro128** seeded through splitmix32,
 * Marsaglia's polar method. Not numpy's generator: the page's runs are reproducible from
 * their seed, the tests feed the library's numbers instead. */
export class Normal {
  constructor(seed) {
    let s = (Number(seed) >>> 0) ^ 0x9e3779b9;
    const mix = () => {
      s = (s + 0x9e3779b9) >>> 0;
      let z = s;
      z = Math.imul(z ^ (z >>> 16), 0x85ebca6b) >>> 0;
      z = Math.imul(z ^ (z >>> 13), 0xc2b2ae35) >>> 0;
      return (z ^ (z >>> 16)) >>> 0;
    };
    // the high bits of the seed (up to 2^53) enter the second word
    const high = Math.floor(Number(seed) / 4294967296) >>> 0;
    this.s = [mix(), mix() ^ high, mix(), mix()];
    if (this.s.every((v) => v === 0)) this.s[0] = 1;
    this.spare = null;
  }

  uint32() {
    const s = this.s;
    const result = Math.imul(rotl(Math.imul(s[1], 5) >>> 0, 7), 9) >>> 0;
    const t = (s[1] << 9) >>> 0;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 11);
    return result;
  }

  /** Uniform in (-1, 1), 53 bits. */
  signed() {
    const hi = this.uint32() >>> 5;
    const lo = this.uint32() >>> 6;
    return ((hi * 67108864 + lo) / 9007199254740992) * 2 - 1;
  }

  next() {
    if (this.spare !== null) {
      const v = this.spare;
      this.spare = null;
      return v;
    }
    for (;;) {
      const u = this.signed();
      const v = this.signed();
      const s = u * u + v * v;
      if (s > 0 && s < 1) {
        const f = Math.sqrt((-2 * Math.log(s)) / s);
        this.spare = v * f;
        return u * f;
      }
    }
  }
}

function rotl(x, k) {
  return ((x << k) | (x >>> (32 - k))) >>> 0;
}

/** The draws of a run from the page's generator, in the library's order: for the noisy state
 * four numbers per control instant (twr.hardware.sensing.SensorModel.noise); for the instruments the
 * initial-bias spread, then four per instant: gyro noise, bias step, accelerometer forward
 * and up (twr.hardware.instruments.InstrumentRun). */
export function seededDraws(seed) {
  const g = new Normal(seed);
  return {
    spread: () => g.next(),
    sample: () => [g.next(), g.next(), g.next(), g.next()],
  };
}

/** The same interface over the library's numbers (the tests): the noise of
 * SensorModel.noise ({draws: n x 4, scaled: true}, already times the standard deviations) or
 * the draws of an InstrumentRun ({spread, draws: n x 4}). */
export function givenDraws({ spread = 0, draws, scaled = false }) {
  let j = 0;
  return {
    scaled,
    spread: () => spread,
    sample: () => {
      if (j >= draws.length) throw new Error(`the given draws end after ${draws.length} control instants`);
      return draws[j++];
    },
  };
}

// ------------------------------------------------------------------ instruments

/** The instruments of one robot during a run (twr.hardware.instruments.InstrumentRun, one member). */
export class InstrumentRun {
  constructor(spec, period, radius, g, draws) {
    this.spec = spec;
    this.radius = radius;
    this.g = g;
    this.draws = draws;
    this.base = spec.gyro.bias + spec.gyro.bias_std * draws.spread();
    this.walk = 0; // the bias walk's sum of the steps before this sample
    this.walkStep = spec.gyro.bias_walk * Math.sqrt(period);
    const cpr = spec.encoder.counts_per_rev;
    this.step = cpr === 0 ? 0 : (2 * Math.PI) / cpr;
    this.counts = null; // the counts before the floor at each reading, when a test asks
  }

  /** The reading at the true state (m, m/s, rad, rad/s) with its accelerations. */
  read(state, xddot, thetaddot) {
    const d = this.draws.sample();
    const { gyro, accelerometer } = this.spec;
    const bias = this.base + this.walk;
    this.walk += this.walkStep * d[1];
    const theta = state[2];
    const thetadot = state[3];
    const h = accelerometer.height;
    const s = Math.sin(theta);
    const c = Math.cos(theta);
    const forward = xddot * c + h * thetaddot - this.g * s + accelerometer.noise_std * d[2];
    const up = xddot * s - h * (thetadot * thetadot) + this.g * c + accelerometer.noise_std * d[3];
    const rate = thetadot + bias + gyro.noise_std * d[0];
    let angle = state[0] / this.radius - theta;
    if (this.step > 0) {
      const counts = angle / this.step;
      this.counts?.push(counts); // before the floor: how near a count boundary (the tests)
      angle = Math.floor(counts) * this.step;
    }
    return { gyro: rate, forward, up, angle };
  }
}

// ------------------------------------------------------------------ estimators

/** twr.hardware.estimators.ComplementaryFilter (the library's default settings) for one robot. */
export class ComplementaryRun {
  constructor(spec, radius, period, height) {
    this.spec = spec;
    this.period = period;
    this.radius = radius;
    this.height = height;
    this.blend = period / (spec.time_constant + period);
    this.speedBlend = period / (spec.speed_time_constant + period);
    this.theta = null;
  }

  tilt(rd, rate) {
    let forward = rd.forward;
    let up = rd.up;
    if (this.spec.compensate) {
      const xddot = (this.speed - this.lastSpeed) / this.period;
      const thetaddot = (rate - this.lastRate) / this.period;
      const s = Math.sin(this.theta);
      const c = Math.cos(this.theta);
      forward = forward - xddot * c - this.height * thetaddot;
      up = up - xddot * s + this.height * (rate * rate);
    }
    return Math.atan2(-forward, up);
  }

  update(rd) {
    if (this.theta === null) {
      this.theta = Math.atan2(-rd.forward, rd.up);
      this.bias = 0;
      this.angle = rd.angle;
      this.speed = 0;
      this.lastSpeed = 0;
      this.lastRate = rd.gyro;
    }
    const rate = rd.gyro - this.bias;
    const wheelRate = (rd.angle - this.angle) / this.period + rate;
    this.angle = rd.angle;
    this.lastSpeed = this.speed;
    this.speed = this.speed + this.speedBlend * (this.radius * wheelRate - this.speed);
    const tilt = this.tilt(rd, rate);
    this.lastRate = rate;
    const predicted = this.theta + this.period * rate;
    const error = tilt - predicted;
    this.theta = predicted + this.blend * error;
    this.bias = this.bias - this.spec.bias_gain * this.period * error;
    return [this.radius * (rd.angle + this.theta), this.speed, this.theta, rate];
  }
}

const zeros = (n, m) => Array.from({ length: n }, () => new Array(m).fill(0));
const matmul = (A, B) => A.map((row) => B[0].map((_, j) => row.reduce((s, v, k) => s + v * B[k][j], 0)));
const transpose = (A) => A[0].map((_, j) => A.map((row) => row[j]));
const add = (A, B) => A.map((row, i) => row.map((v, j) => v + B[i][j]));
const identity = (n) => Array.from({ length: n }, (_, i) => Array.from({ length: n }, (__, j) => (i === j ? 1 : 0)));
const norm1 = (A) => Math.max(...A[0].map((_, j) => A.reduce((s, row) => s + Math.abs(row[j]), 0)));

/** exp(A) by scaling and squaring of the Taylor series (A scaled to norm <= 1/2, terms to
 * the last one that changes the sum): the zero-order hold of kalmanDesign. */
export function expm(A) {
  const n = A.length;
  const s = Math.max(0, Math.ceil(Math.log2(norm1(A) / 0.5)));
  const scaled = A.map((row) => row.map((v) => v / 2 ** s));
  let term = identity(n);
  let sum = identity(n);
  for (let k = 1; k < 40; k++) {
    term = matmul(term, scaled).map((row) => row.map((v) => v / k));
    const next = add(sum, term);
    const same = next.every((row, i) => row.every((v, j) => v === sum[i][j]));
    sum = next;
    if (same) break;
  }
  for (let i = 0; i < s; i++) sum = matmul(sum, sum);
  return sum;
}

/** The stabilising solution of the filter's discrete Riccati equation
 * P = A P A' - A P C' (C P C' + R)^-1 C P A' + W by the doubling algorithm: its k-th iterate
 * is the 2^k-th of the fixed-point iteration from P = 0, so 60 doublings cover any
 * convergence the fixed-point iteration has. Returns null when it does not converge. */
export function dare(A, C, W, R) {
  const n = A.length;
  const Rinv = solve(R, identity(R.length), 0);
  if (!Rinv) return null;
  let Ak = transpose(A);
  let G = matmul(matmul(transpose(C), Rinv), C);
  let H = W.map((row) => [...row]);
  const I = identity(n);
  for (let it = 0; it < 60; it++) {
    const Winv = solve(add(I, matmul(G, H)), I, 0);
    if (!Winv) return null;
    const AW = matmul(Ak, Winv);
    const Hn = add(H, matmul(matmul(transpose(Ak), H), matmul(Winv, Ak)));
    G = add(G, matmul(matmul(AW, G), transpose(Ak)));
    Ak = matmul(AW, Ak);
    const sym = Hn.map((row, i) => row.map((v, j) => 0.5 * (v + Hn[j][i])));
    const change = norm1(sym.map((row, i) => row.map((v, j) => v - H[i][j])));
    H = sym;
    if (!H.every((row) => row.every(Number.isFinite))) return null;
    if (change <= 1e-15 * norm1(H)) return H;
  }
  return null;
}

/** Smallest measurement variance of the filter (twr.hardware.estimators.MIN_VARIANCE). */
export const MIN_VARIANCE = DEFAULTS.kalman_min_variance;

/** twr.hardware.estimators.kalman_design: the filter's model (the plant's linearisation, zero-order
 * hold at the period, gyro bias as a fifth state), its noise and its steady-state gain. With a
 * motor (motor.js, MotorModel fields) the input is the driver's voltage: the torque is
 * 2 eta N Kt (V - Ke N w) / R, so the back-EMF damps the wheel speed w = xdot / r - thetadot.
 * Returns {A, B, G, Q, C, D, R, P, K} (B, D columns as arrays), or null when the Riccati
 * equation has no solution the doubling reaches. */
export function kalmanDesign(p, period, inst, torqueStd, plant = 'paper', motor = null) {
  const { A: lin, B: b4 } = linearise(p, plant);
  let a4 = lin;
  let drive = b4;
  if (motor) {
    const perVolt = wheelTorquePerAmp(motor) / motor.resistance;
    const speedRow = [0, 1 / p.r, 0, -1];
    const damping = perVolt * backEmfPerWheelSpeed(motor);
    a4 = lin.map((row, i) => row.map((v, j) => v - damping * (b4[i] * speedRow[j])));
    drive = b4.map((v) => perVolt * v);
  }
  const n = 5;
  const aug = zeros(n + 2, n + 2);
  for (let i = 0; i < 4; i++) {
    for (let j = 0; j < 4; j++) aug[i][j] = a4[i][j] * period;
    aug[i][n] = drive[i] * period;
    aug[i][n + 1] = b4[i] * period;
  }
  const phi = expm(aug);
  const A = phi.slice(0, n).map((row) => row.slice(0, n));
  const B = phi.slice(0, n).map((row) => row[n]);
  const G = phi.slice(0, n).map((row, i) => [row[n + 1], i === 4 ? 1 : 0]);
  const { gyro, accelerometer: acc, encoder } = inst;
  const Q = [[torqueStd ** 2, 0], [0, gyro.bias_walk ** 2 * period + MIN_VARIANCE]];
  const h = acc.height;
  const C = zeros(3, n);
  const D = [0, 0, 0];
  C[0][3] = 1;
  C[0][4] = 1;
  for (let j = 0; j < 4; j++) C[1][j] = a4[1][j] + h * a4[3][j];
  C[1][2] -= p.g;
  D[1] = drive[1] + h * drive[3];
  C[2][0] = 1 / p.r;
  C[2][2] = -1;
  const resolution = encoder.counts_per_rev === 0 ? 0 : (2 * Math.PI) / encoder.counts_per_rev;
  const R = [
    [Math.max(gyro.noise_std ** 2, MIN_VARIANCE), 0, 0],
    [0, Math.max(acc.noise_std ** 2, MIN_VARIANCE), 0],
    [0, 0, Math.max(resolution ** 2 / 12, MIN_VARIANCE)],
  ];
  const W = matmul(matmul(G, Q), transpose(G));
  const P = dare(A, C, W, R);
  if (!P) return null;
  const PCt = matmul(P, transpose(C));
  const S = add(matmul(C, PCt), R);
  const Sinv = solve(S, identity(3), 0);
  if (!Sinv) return null;
  const K = matmul(PCt, Sinv);
  return { A, B, G, Q, C, D, R, P, K };
}

/** twr.hardware.estimators.KalmanFilter's run for one robot, on a kalmanDesign. */
export class KalmanRun {
  constructor(design, radius) {
    this.d = design;
    this.radius = radius;
    this.z = null;
  }

  update(rd, u) {
    const { A, B, C, D, K } = this.d;
    const y = [rd.gyro, rd.forward, rd.angle];
    let prior;
    if (this.z === null) {
      const tilt = (y[1] - u * D[1]) / C[1][2];
      prior = [this.radius * (rd.angle + tilt), 0, tilt, 0, 0];
    } else {
      prior = A.map((row, i) => row.reduce((s, v, j) => s + this.z[j] * v, 0) + u * B[i]);
    }
    const innovation = y.map((v, k) => v - C[k].reduce((s, c, j) => s + prior[j] * c, 0) - u * D[k]);
    this.z = prior.map((v, i) => v + innovation.reduce((s, e, k) => s + e * K[i][k], 0));
    return this.z.slice(0, 4);
  }
}

// ------------------------------------------------------------------ the loop

/**
 * A robot of the page whose law sees its feedback path: the numpy engine's sampled loop over
 * the library's law and RK4 step (web_control, web_rk4_step, web_dynamics of one slot). The
 * same interface as engine.js's Robot (configure, setState, getState, setSpeedRef, advance,
 * inRegion, v1); the slot holds the true state between calls.
 *
 * feedback: {mode ('exact': the true state, with a delay; 'noisy', 'complementary' or
 * 'kalman'), noiseStd (4, state units),
 * delay (control periods), seed, draws (optional: givenDraws of the library's numbers),
 * motor (optional: MotorModel fields, motor.js)}.
 *
 * With a motor the loop is numpy_rk4.run's with a MotorDrive: the held command of a control
 * instant is the driver's voltage for the (clipped) torque request at the sensed state; the
 * torque of each RK4 stage follows from that voltage at the stage's state (web_dynamics at
 * each stage, the RK4 combination here in numpy's operation order), or with inductance from
 * the winding current, advanced once per step from the step's starting state; the recorded
 * torque is the motors' torque at the sample's state, the saturation flag the limit's, the
 * supply's or the current limit's; the estimator is told the voltage.
 */
export class FeedbackRobot {
  constructor(robot, feedback) {
    this.robot = robot;
    this.feedback = feedback;
  }

  configure(settings) {
    if (!(settings.holdSteps > 0)) throw new Error('the feedback path needs a sampled loop (a control rate other than continuous)');
    this.robot.configure(settings);
    this.settings = settings;
    const fb = this.feedback;
    const period = settings.holdSteps * settings.dt;
    this.drive = null;
    if (fb.motor) {
      const problem = robotProblem(fb.motor, settings.params);
      if (problem) throw new Error(problem);
      this.drive = new MotorDrive(fb.motor, settings.params.r);
    }
    const draws = fb.draws ?? seededDraws(fb.seed ?? 0);
    this.draws = draws;
    this.estimator = null;
    if (fb.mode === 'complementary' || fb.mode === 'kalman') {
      const p = settings.params;
      this.instruments = new InstrumentRun(INSTRUMENTS, period, p.r, p.g, draws);
      if (fb.draws) this.instruments.counts = [];
      if (fb.mode === 'kalman') {
        const design = kalmanDesign(p, period, INSTRUMENTS, KALMAN.torque_std, settings.plant ?? 'paper', fb.motor ?? null);
        if (!design) throw new Error('no steady-state Kalman gain for this robot and control rate (the Riccati iteration does not converge)');
        this.design = design;
        this.estimator = new KalmanRun(design, p.r);
      } else {
        this.estimator = new ComplementaryRun(COMPLEMENTARY, p.r, period, INSTRUMENTS.accelerometer.height);
      }
    } else if (fb.mode !== 'noisy' && fb.mode !== 'exact') {
      throw new Error(`unknown feedback path ${fb.mode}`);
    }
    // the delay line, primed with zero torque (or volts) (twr.hardware.sensing.DelayLine)
    const idle = { command: 0, sat: 0, status: 0 };
    this.queue = new Array(fb.delay ?? 0).fill(idle);
    this.held = null;
    this.k = 0; // steps taken since the start
    this.controlledAt = -1; // the last step whose control instant has been processed
    this.status = SIM.RUNNING;
    this.x = [0, 0, 0, 0];
  }

  setState(state) {
    this.x = [...state];
    this.robot.setState(this.x);
  }

  getState() {
    return [...this.x];
  }

  setSpeedRef(v) {
    this.robot.setSpeedRef(v);
  }

  inRegion() {
    return this.robot.inRegion();
  }

  v1() {
    return this.robot.v1();
  }

  /** The law at a sensed state: the command (the saturated torque, or with a motor the
   * driver's voltage for it at the sensed state), its saturation flag and status. */
  control(sensed) {
    this.robot.setState(sensed);
    const out = this.robot.control();
    this.robot.setState(this.x);
    const limit = this.settings.torqueLimit;
    let torque = out.torque;
    let sat = 0;
    if (limit) {
      torque = Math.min(Math.max(out.torque, -limit), limit);
      sat = Math.abs(out.torque) > limit ? 1 : 0;
    }
    if (!this.drive) return { command: torque, sat, status: out.status };
    const { voltage, atSupply } = this.drive.command(torque, sensed);
    return { command: voltage, sat: sat || atSupply ? 1 : 0, status: out.status };
  }

  /** The torque (N m) the wheels get at a state under a command: the command itself, or the
   * motors' torque for the held voltage. */
  applied(state, command) {
    return this.drive ? this.drive.torque(command, state).torque : command;
  }

  /** The state's time derivative under a command (the library's web_dynamics). */
  rates(state, command) {
    this.robot.setState(state);
    const r = this.robot.dynamics(this.applied(state, command));
    this.robot.setState(this.x);
    return r;
  }

  /** One RK4 step of dt from the true state with the held command: the library's
   * web_rk4_step without a motor; with one, the motors' torque at each stage (numpy_rk4.run). */
  step(command, dt) {
    if (!this.drive) return this.robot.rk4Step(command, dt);
    const x = this.x;
    const at = (k, h) => x.map((v, q) => v + h * k[q]);
    const k1 = this.rates(x, command);
    const k2 = this.rates(at(k1, 0.5 * dt), command);
    const k3 = this.rates(at(k2, 0.5 * dt), command);
    const k4 = this.rates(at(k3, dt), command);
    this.drive.advance(command, x, dt);
    return x.map((v, q) => v + (dt / 6) * (k1[q] + 2 * k2[q] + 2 * k3[q] + k4[q]));
  }

  /** The control instant at the true state x: sensor (or instruments and estimator), law,
   * delay line. */
  instant() {
    const fb = this.feedback;
    let sensed;
    if (this.estimator) {
      // the command of the period that ends: the torque, or the motors' voltage
      const before = this.held ?? { command: 0 };
      const rates = this.rates(this.x, before.command);
      const rd = this.instruments.read(this.x, rates[1], rates[3]);
      sensed = this.estimator.update(rd, before.command);
    } else if (fb.mode === 'exact') {
      sensed = [...this.x];
    } else {
      const d = this.draws.sample();
      const std = fb.noiseStd ?? [0, 0, 0, 0];
      // SensorModel.noise: the standard normals times the standard deviations
      const noise = this.draws.scaled ? d : d.map((z, q) => z * std[q]);
      sensed = this.x.map((v, q) => v + noise[q]);
    }
    this.queue.push(this.control(sensed));
    this.held = this.queue.shift();
  }

  advance(nChunks, chunkSteps) {
    const n = nChunks * chunkSteps;
    const hold = this.settings.holdSteps;
    const states = new Float64Array((nChunks + 1) * 4).fill(NaN);
    const torques = new Float64Array(nChunks + 1).fill(NaN);
    const saturated = new Uint8Array(nChunks + 1);
    const { dt, fallAngle } = this.settings;
    let status = SIM.RUNNING;
    let endStep = 0;
    this.robot.setState(this.x); // the slot may have been used by another simulation since
    const record = (s, withTorque) => {
      if (s % chunkSteps !== 0) return;
      const j = s / chunkSteps;
      states.set(this.x, 4 * j);
      if (withTorque) {
        const cmd = this.held.command;
        torques[j] = this.applied(this.x, cmd);
        saturated[j] = this.held.sat || (this.drive && this.drive.torque(cmd, this.x).limited) ? 1 : 0;
      }
    };
    const terminal = (x) => {
      if (!x.every(Number.isFinite)) return SIM.NONFINITE;
      return Math.abs(x[2]) >= fallAngle ? SIM.FELL : SIM.RUNNING;
    };
    for (let s = 0; s <= n; s++) {
      const k = this.k + s;
      if (k === 0) {
        const start = terminal(this.x);
        if (start !== SIM.RUNNING) {
          record(s, false);
          status = start;
          break;
        }
      }
      if (k % hold === 0 && k > this.controlledAt) {
        this.controlledAt = k;
        this.instant();
        if (this.held.status !== 0) {
          // a law's status other than OK ends the run when its output is applied
          record(s, false);
          status = this.held.status === 1 ? SIM.SINGULAR : SIM.NONFINITE;
          endStep = s;
          break;
        }
      }
      record(s, true);
      if (s === n) break;
      const next = this.step(this.held.command, dt);
      this.x = next;
      this.robot.setState(next);
      const end = terminal(next);
      if (end !== SIM.RUNNING) {
        record(s + 1, false);
        status = end;
        endStep = s + 1;
        break;
      }
    }
    this.k += status === SIM.RUNNING ? n : endStep;
    this.status = status;
    return { status, endStep, states, torques, saturated };
  }
}
