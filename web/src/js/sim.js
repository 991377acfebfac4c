// The page's simulation: one or two robots (LFB, LQR) from the same start, on the scenario's
// plant (paper or reaction), advanced in whole chunks by the WebAssembly engine, with their recorded samples, status and metrics. No DOM
// here: the unit tests drive it in node against the Python library's trajectories.

import { SIM } from './engine.js';
import { FeedbackRobot, needsLoop } from './feedback.js';
import { pushJump, THETA, XDOT } from './model.js';
import { SETTLE_BAND_DEG } from './scenario.js';

/** Samples kept per robot (60 s at 10 ms); older ones are dropped. */
export const MAX_SAMPLES = 6000;

/** Physical range of a robot's state: 100 km of travel, 1 km/s, 10^4 rad/s of pitch rate. A
 * run whose sampled state leaves it stops with the page's status OUT_OF_RANGE: such numbers
 * come only from gains that drive the model beyond any real robot (kd = kw = kv = 1e6 at
 * 10 Hz reaches 1e18 m), and neither the drawing nor the metrics mean anything there. */
export const STATE_LIMITS = { x: 1e5, xdot: 1e3, thetadot: 1e4 };

/** The page's status of a run stopped for leaving STATE_LIMITS (the library's are 0-3). */
export const OUT_OF_RANGE = 4;
/** The page's status of a loop not run: RK4 at the page's step cannot integrate its fastest
 * linear mode (numerics.js; twr.simulate's SimStatus.NUMERICAL), so a run would be a
 * numerical blow-up shown as a fall. */
export const NUMERICAL = 5;

/** Whether a state (m, m/s, rad, rad/s) is finite and inside STATE_LIMITS. */
export function inPhysicalRange(s) {
  return (
    s.every(Number.isFinite) &&
    Math.abs(s[0]) <= STATE_LIMITS.x &&
    Math.abs(s[XDOT]) <= STATE_LIMITS.xdot &&
    Math.abs(s[3]) <= STATE_LIMITS.thetadot
  );
}

export const STATUS_TEXT = {
  [SIM.RUNNING]: 'running',
  [SIM.FELL]: 'fallen',
  [SIM.SINGULAR]: 'singular',
  [SIM.NONFINITE]: 'numerical failure',
  [OUT_OF_RANGE]: 'left the physical range',
  [NUMERICAL]: 'not integrated (step too coarse for the loop)',
};

class Run {
  constructor(name, robot) {
    this.name = name;
    this.robot = robot;
    this.t = [];
    this.x = [];
    this.xdot = [];
    this.theta = [];
    this.thetadot = [];
    this.torque = [];
    this.saturated = [];
    this.status = SIM.RUNNING;
    this.endTime = null;
    this.lastOutside = null; // time of the last sample with |theta| >= the settle band
    this.firstInsideAfter = 0; // time of the first sample after lastOutside
    this.peakTorque = 0;
    this.peakSpeed = 0;
    this.certified = false;
    this.V1 = null;
    this.state = null;
  }

  append(t, s, torque, sat) {
    this.t.push(t);
    this.x.push(s[0]);
    this.xdot.push(s[1]);
    this.theta.push(s[2]);
    this.thetadot.push(s[3]);
    this.torque.push(torque);
    this.saturated.push(sat);
    if (Math.abs(s[THETA]) >= (SETTLE_BAND_DEG * Math.PI) / 180) this.lastOutside = t;
    else if (this.lastOutside !== null && this.firstInsideAfter <= this.lastOutside) this.firstInsideAfter = t;
    if (Number.isFinite(torque)) this.peakTorque = Math.max(this.peakTorque, Math.abs(torque));
    this.peakSpeed = Math.max(this.peakSpeed, Math.abs(s[XDOT]));
    if (this.t.length > MAX_SAMPLES) {
      const drop = this.t.length - MAX_SAMPLES;
      for (const k of ['t', 'x', 'xdot', 'theta', 'thetadot', 'torque', 'saturated']) this[k].splice(0, drop);
    }
  }

  /** The most recent recorded state (m, m/s, rad, rad/s). */
  lastSample() {
    const i = this.t.length - 1;
    return [this.x[i], this.xdot[i], this.theta[i], this.thetadot[i]];
  }

  /** Time after which |theta| has stayed below the band (1 degree), or null while outside. */
  get settleTime() {
    if (this.lastOutside === null) return this.t.length ? this.t[0] : null;
    return this.firstInsideAfter > this.lastOutside ? this.firstInsideAfter : null;
  }

  get running() {
    return this.status === SIM.RUNNING;
  }

  /** The most recent sample's saturation flag. */
  get saturatedNow() {
    return this.running && this.saturated.length > 0 && this.saturated[this.saturated.length - 1] === 1;
  }
}

export class Simulation {
  /** engine: an Engine; scenario: from buildScenario() (must be ok). */
  constructor(engine, scenario) {
    this.engine = engine;
    this.scenario = scenario;
    this.reset();
  }

  reset() {
    const sc = this.scenario;
    this.steps = 0;
    this.pushes = [];
    this.speedRef = sc.speedRef;
    this.runs = sc.controllers.map((name, slot) => {
      // with a feedback path the page runs the sampled loop itself over the library's law and
      // RK4 step; both robots read the same noise (the same seed)
      const fb = sc.feedback;
      const slotRobot = this.engine.robot(slot);
      const robot = needsLoop(fb) ? new FeedbackRobot(slotRobot, fb) : slotRobot;
      // the LFB robot runs the law of its plant: the paper's, or the reaction plant's own
      const controller =
        name === 'lfb'
          ? { kind: sc.lfb.kind ?? 'lfb', gains: sc.lfb.gains, guard: sc.lfb.guard }
          : { kind: 'lqr', K: sc.lqr.K };
      robot.configure({
        params: sc.params, plant: sc.plant ?? 'paper', controller, dt: sc.dt, torqueLimit: sc.torqueLimit,
        holdSteps: sc.holdSteps, fallAngle: sc.fallAngle, speedRef: sc.speedRef,
      });
      robot.setState(sc.x0);
      const run = new Run(name, robot);
      run.state = [...sc.x0];
      const check = sc.integration?.[name];
      if (check?.unstable) {
        run.status = NUMERICAL;
        run.endTime = 0;
        run.message = check.message;
      }
      if (name === 'lfb') {
        // The indicator is right from the start, also while paused before the first step.
        run.certified = robot.inRegion();
        run.V1 = robot.v1();
      }
      return run;
    });
    // The first advance also records sample 0, the start.
    this.started = false;
  }

  /** Simulated time, s (at the last sample). */
  get time() {
    return this.steps * this.scenario.dt;
  }

  /** Duration of one chunk (the sample period), s. */
  get chunkTime() {
    return this.scenario.chunkSteps * this.scenario.dt;
  }

  /** Advance by n chunks (every running robot). */
  advanceChunks(n) {
    if (n < 1) return;
    const sc = this.scenario;
    const cs = sc.chunkSteps;
    const max = this.engine.maxRecords - 1;
    while (n > 0) {
      const k = Math.min(n, max);
      const t0 = this.steps;
      for (const run of this.runs) {
        if (!run.running) continue;
        const out = run.robot.advance(k, cs);
        const first = this.started ? 1 : 0;
        const last = out.status === SIM.RUNNING ? k : Math.floor(out.endStep / cs);
        let left = null; // time of the first sample outside the physical range
        for (let j = first; j <= last; j++) {
          const s = Array.from(out.states.subarray(4 * j, 4 * j + 4));
          if (!s.every(Number.isFinite)) break;
          if (!inPhysicalRange(s)) {
            left = (t0 + j * cs) * sc.dt;
            break;
          }
          run.append((t0 + j * cs) * sc.dt, s, out.torques[j], out.saturated[j]);
        }
        run.state = run.robot.getState();
        if (left !== null) {
          run.status = OUT_OF_RANGE;
          run.endTime = left;
        } else if (out.status !== SIM.RUNNING) {
          run.status = out.status;
          run.endTime = (t0 + out.endStep) * sc.dt;
        }
        // An ended run shows its last sample when the library's final state is beyond range.
        if (!inPhysicalRange(run.state) && run.t.length) run.state = run.lastSample();
        if (run.name === 'lfb') {
          run.certified = run.running && run.robot.inRegion();
          // V1 of a state beyond the physical range means nothing (and reads 1e52)
          run.V1 = inPhysicalRange(run.robot.getState()) ? run.robot.v1() : null;
        }
      }
      this.started = true;
      this.steps += k * cs;
      n -= k;
    }
  }

  /** Advance to the last chunk boundary at or before time t (s). Returns chunks run. */
  advanceTo(t) {
    const n = Math.floor((t - this.time) / this.chunkTime + 1e-9);
    if (n > 0) this.advanceChunks(n);
    return Math.max(n, 0);
  }

  /** Change the speed reference (m/s) of every robot from the next chunk on. */
  setSpeedRef(v) {
    this.speedRef = v;
    for (const run of this.runs) run.robot.setSpeedRef(v);
  }

  /**
   * Push every running robot: a horizontal impulse of direction * scenario.push (N s) at the
   * top of the body (height scenario.pushHeight above the axle).
   */
  push(direction) {
    const sc = this.scenario;
    for (const run of this.runs) {
      if (!run.running) continue;
      const s = run.robot.getState();
      const d = pushJump(sc.params, s[THETA], direction * sc.push, sc.pushHeight);
      s[1] += d.dxdot;
      s[3] += d.dthetadot;
      run.robot.setState(s);
      run.state = s;
    }
    this.pushes.push({ t: this.time, direction });
  }
}
