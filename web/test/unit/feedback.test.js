// The page's feedback path (feedback.js) against the Python library: the Kalman gain of
// twr.estimators.kalman_design on several robots, periods and plants, and short noisy, delayed
// and estimated runs of the numpy engine fed with the numbers its generators drew
// (web/test/vectors, key feedback, written by web/tools/feedback_vectors.py).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { loadEngine } from './engine.js';
import { FeedbackRobot, Normal, givenDraws, kalmanDesign, expm } from '../../src/js/feedback.js';
import { SIM } from '../../src/js/engine.js';
import { FALL_ANGLE, buildScenario } from '../../src/js/scenario.js';
import { defaults } from '../../src/js/spec.js';
import { Simulation } from '../../src/js/sim.js';
import { vectors } from './vectors.js';
import { COUNT_FLIP_MARGIN, EXPM, FEEDBACK_VS_PYTHON, KALMAN_GAIN, RICCATI_RESIDUAL } from './tolerances.js';
import { solve } from '../../src/js/lqr.js';

const engine = await loadEngine();
const fb = vectors.feedback;

function relClose(got, want, tol, what) {
  const scale = Math.max(...want.flat().map(Math.abs), 1e-300);
  got.flat().forEach((v, i) => {
    const w = want.flat()[i];
    assert.ok(Math.abs(v - w) <= tol * scale, `${what}[${i}] ${v} vs ${w} (scale ${scale})`);
  });
}

test('the vectors check the gain on three robots, three periods, both plants', () => {
  assert.equal(new Set(fb.kalman.map((e) => e.robot)).size, 3);
  assert.equal(new Set(fb.kalman.map((e) => e.period)).size, 3);
  assert.equal(new Set(fb.kalman.map((e) => e.plant)).size, 2);
});

for (const e of fb.kalman) {
  test(`Kalman design: ${e.robot} robot${e.motor ? ' through its motors' : ''}, ${e.plant} plant, ${e.period * 1e3} ms, ${e.instruments} instruments`, () => {
    const d = kalmanDesign(e.params, e.period, e.instrument_settings, e.torque_std, e.plant, e.motor);
    assert.ok(d, 'a design');
    relClose(d.A, e.A, EXPM, 'A');
    relClose(d.B, e.B, EXPM, 'B');
    relClose(d.C, e.C, EXPM, 'C');
    relClose(d.D, e.D, EXPM, 'D');
    // each column of K (one per measurement) on its own scale
    for (let k = 0; k < 3; k++) relClose(d.K.map((r) => r[k]), e.K.map((r) => r[k]), KALMAN_GAIN, `K[:, ${k}]`);
    relClose(d.P, e.P, KALMAN_GAIN, 'P');
    // and P solves the Riccati equation to rounding: A P A' - A P C' S^-1 C P A' + G Q G' - P
    const residual = riccatiResidual(d);
    assert.ok(residual <= RICCATI_RESIDUAL, `residual ${residual} relative to max |P|`);
  });
}

function riccatiResidual({ A, C, G, Q, R, P }) {
  const mul = (X, Y) => X.map((row) => Y[0].map((_, j) => row.reduce((s, v, k) => s + v * Y[k][j], 0)));
  const tr = (X) => X[0].map((_, j) => X.map((row) => row[j]));
  const APAt = mul(mul(A, P), tr(A));
  const APCt = mul(mul(A, P), tr(C));
  const S = mul(mul(C, P), tr(C)).map((row, i) => row.map((v, j) => v + R[i][j]));
  const gain = solve(S, tr(APCt), 0); // S^-1 C P A'
  const W = mul(mul(G, Q), tr(G));
  const F = APAt.map((row, i) => row.map((v, j) => v - mul(APCt, gain)[i][j] + W[i][j] - P[i][j]));
  return Math.max(...F.flat().map(Math.abs)) / Math.max(...P.flat().map(Math.abs));
}

test('expm of a rotation generator is the rotation', () => {
  const t = 0.7;
  const R = expm([[0, -t], [t, 0]]);
  relClose(R, [[Math.cos(t), -Math.sin(t)], [Math.sin(t), Math.cos(t)]], 1e-15, 'R');
});

/** The page's loop on a vector's run, fed the library's draws: samples, status, end step,
 * and the encoder counts it read. */
function runOf(v) {
  const f = v.feedback;
  const draws = f.mode === 'noisy' ? givenDraws({ draws: f.noise, scaled: true }) : givenDraws({ spread: f.spread ?? 0, draws: f.draws ?? [] });
  const robot = new FeedbackRobot(engine.robot(0), { mode: f.mode, noiseStd: f.noise_std, delay: f.delay, draws, motor: v.motor });
  const c = v.controller;
  const controller = c.kind === 'lqr' ? { kind: 'lqr', K: c.K } : { kind: c.kind, gains: c.gains, guard: c.guard };
  robot.configure({
    params: v.robot, plant: v.plant, controller, dt: v.dt, torqueLimit: v.torque_limit ?? 0,
    holdSteps: Math.round(v.control_period / v.dt), fallAngle: FALL_ANGLE, speedRef: v.speed_ref,
  });
  robot.setState(v.initial_state);
  const n = Math.round(v.t_final / (v.dt * v.record_every));
  const out = robot.advance(n, v.record_every);
  return { out, counts: robot.instruments?.counts ?? [], hold: Math.round(v.control_period / v.dt) };
}

test('the runs cover both plants, both laws, every feedback path and the three ends', () => {
  const runs = fb.runs;
  for (const mode of ['noisy', 'complementary', 'kalman']) {
    for (const plant of ['paper', 'reaction']) assert.ok(runs.some((r) => r.feedback.mode === mode && r.plant === plant), `${mode} on ${plant}`);
    for (const law of ['lfb', 'lqr']) assert.ok(runs.some((r) => r.feedback.mode === mode && (r.controller.kind === 'lqr') === (law === 'lqr')), `${mode} ${law}`);
  }
  for (const status of [SIM.RUNNING, SIM.FELL, SIM.SINGULAR]) assert.ok(runs.some((r) => r.status === status), `status ${status}`);
  assert.ok(runs.some((r) => r.feedback.delay > 0 && r.feedback.mode !== 'noisy'), 'an estimator with a delay');
});

test('the motor runs: the hobby motor and one with inductance, with and without an estimator, both plants, the supply reached', () => {
  const runs = fb.runs.filter((r) => r.motor);
  for (const mode of ['exact', 'noisy', 'complementary', 'kalman']) assert.ok(runs.some((r) => r.feedback.mode === mode), mode);
  for (const plant of ['paper', 'reaction']) assert.ok(runs.some((r) => r.plant === plant), plant);
  for (const law of ['lfb', 'lqr']) assert.ok(runs.some((r) => (r.controller.kind === 'lqr') === (law === 'lqr')), law);
  assert.ok(runs.some((r) => r.motor.inductance > 0 && r.feedback.mode === 'kalman'), 'inductance with an estimator');
  assert.ok(runs.some((r) => r.motor.inductance > 0 && r.feedback.mode !== 'kalman'), 'inductance without');
  assert.ok(runs.some((r) => r.saturated.includes(true)), 'a run at the supply');
  assert.ok(fb.kalman.some((e) => e.motor), 'Kalman designs through the motors');
});

const agreement = [];
let nearestCount = Infinity; // the closest any encoder reading came to a count boundary, counts
for (const v of fb.runs) {
  test(`feedback run "${v.name}" as the numpy engine`, () => {
    const { out, counts, hold } = runOf(v);
    // a reading within COUNT_FLIP_MARGIN of a count boundary may floor either way: the runs
    // are compared up to it, and the test says so (none of the vectors' runs has one; see
    // tolerances.js)
    for (const c of counts) nearestCount = Math.min(nearestCount, Math.abs(c - Math.round(c)));
    const near = counts.findIndex((c) => Math.abs(c - Math.round(c)) < COUNT_FLIP_MARGIN);
    const lastStep = near < 0 ? Infinity : near * hold;
    if (near >= 0) console.log(`# ${v.name}: reading ${near} (${counts[near]} counts) lies within ${COUNT_FLIP_MARGIN} of a boundary: compared up to it`);
    const endStep = Math.round(v.end_time / v.dt);
    if (lastStep === Infinity) {
      assert.equal(out.status, v.status, `status ${out.status} vs ${v.status}`);
      if (v.status !== SIM.RUNNING) assert.equal(out.endStep, endStep, 'end step');
    }
    let worst = 0;
    let compared = 0;
    v.state.forEach((want, j) => {
      if (j * v.record_every > lastStep) return;
      const got = Array.from(out.states.subarray(4 * j, 4 * j + 4));
      if (want === null) {
        assert.ok(got.every(Number.isNaN), `sample ${j} after the end is NaN: ${got}`);
        return;
      }
      const scale = Math.max(1, ...want.map(Math.abs));
      got.forEach((g, q) => {
        const d = Math.abs(g - want[q]) / scale;
        worst = Math.max(worst, d);
        assert.ok(d <= FEEDBACK_VS_PYTHON, `state[${j}][${q}] ${g} vs ${want[q]}`);
      });
      const wt = v.torque[j];
      if (wt === null) assert.ok(Number.isNaN(out.torques[j]), `torque[${j}] NaN`);
      else {
        assert.ok(Math.abs(out.torques[j] - wt) <= FEEDBACK_VS_PYTHON * Math.max(1, Math.abs(wt)), `torque[${j}] ${out.torques[j]} vs ${wt}`);
        assert.equal(out.saturated[j] === 1, v.saturated[j], `saturated[${j}]`);
      }
      compared++;
    });
    assert.ok(compared >= 2, 'samples compared');
    agreement.push([v.name, worst]);
  });
}

test('report the agreement', () => {
  for (const [name, worst] of agreement) console.log(`# ${name}: largest state difference ${worst.toExponential(2)} (relative)`);
  console.log(`# nearest encoder reading to a count boundary: ${nearestCount.toExponential(2)} counts (margin ${COUNT_FLIP_MARGIN})`);
});

test('the page generator: a seed gives the same standard normals, another seed others', () => {
  const a = new Normal(12345);
  const b = new Normal(12345);
  const c = new Normal(12346);
  const xs = Array.from({ length: 20000 }, () => a.next());
  assert.deepEqual(Array.from({ length: 20000 }, () => b.next()), xs);
  assert.notDeepEqual(Array.from({ length: 10 }, () => c.next()), xs.slice(0, 10));
  const mean = xs.reduce((s, x) => s + x, 0) / xs.length;
  const variance = xs.reduce((s, x) => s + (x - mean) ** 2, 0) / xs.length;
  // 20000 draws: the mean's standard error is 0.007, the variance's 0.01
  assert.ok(Math.abs(mean) < 0.035, `mean ${mean}`);
  assert.ok(Math.abs(variance - 1) < 0.05, `variance ${variance}`);
});

/** A sampled scenario of the page with a feedback path (theta_tilde 70, 100 Hz, from 10 deg). */
function pageScenario(extra) {
  const { ok, errors, scenario } = buildScenario({ ...defaults(), theta_tilde: 70, pitch0: 10, control_rate: '100', ...extra });
  assert.ok(ok, JSON.stringify(errors));
  return scenario;
}

/** The page's Simulation of a scenario with every robot run by the feedback loop on the exact
 * state without delay (the page itself runs the library's rollout then). */
function loopSimulation(sc) {
  const sim = new Simulation(engine, sc);
  sim.runs.forEach((run, slot) => {
    run.robot = new FeedbackRobot(engine.robot(slot), { mode: 'exact', delay: 0 });
    run.robot.configure(settingsOf(sc, run.name));
    run.robot.setState(sc.x0);
  });
  return sim;
}

test('the loop with the exact state and no delay is the library\'s rollout, bit for bit (both plants, both laws, a torque limit)', () => {
  for (const plant of ['paper', 'reaction']) {
    const sc = pageScenario({ plant, theta_tilde: plant === 'paper' ? 70 : 89, pitch0: 25, torque_limit: plant === 'paper' ? 40 : 20, speed_ref: 0.3 });
    const rollout = new Simulation(engine, sc);
    rollout.advanceTo(3);
    const loop = loopSimulation(sc);
    loop.advanceTo(3);
    rollout.runs.forEach((a, i) => {
      const b = loop.runs[i];
      assert.ok(b.robot instanceof FeedbackRobot && !(a.robot instanceof FeedbackRobot));
      assert.equal(b.status, a.status);
      for (const key of ['t', 'x', 'xdot', 'theta', 'thetadot', 'torque', 'saturated']) assert.deepEqual(b[key], a[key], `${plant} ${a.name} ${key}`);
      assert.ok(a.saturated.includes(1), `${plant} ${a.name} reaches the limit`);
    });
  }
});

function settingsOf(sc, name) {
  const controller = name === 'lfb' ? { kind: sc.lfb.kind, gains: sc.lfb.gains, guard: sc.lfb.guard } : { kind: 'lqr', K: sc.lqr.K };
  return {
    params: sc.params, plant: sc.plant, controller, dt: sc.dt, torqueLimit: sc.torqueLimit,
    holdSteps: sc.holdSteps, fallAngle: sc.fallAngle, speedRef: sc.speedRef,
  };
}

/** The page's Simulation of a scenario over 2 s in one advance, equal to many short ones and
 * to itself after a reset; returns the one-advance simulation. */
function replays(sc) {
  const one = new Simulation(engine, sc);
  one.advanceTo(2);
  const many = new Simulation(engine, sc);
  for (let t = 0.01; t <= 2 + 1e-9; t += 0.01 * (1 + (Math.round(t * 100) % 3))) many.advanceTo(t);
  many.advanceTo(2);
  one.runs.forEach((run, i) => assert.deepEqual(many.runs[i].theta, run.theta, run.name));
  one.reset();
  one.advanceTo(2);
  one.runs.forEach((run, i) => assert.deepEqual(run.theta, many.runs[i].theta, `${run.name} after reset`));
  return one;
}

for (const feedback of ['noisy', 'complementary', 'kalman']) {
  test(`${feedback}: many short advances equal one long one, a reset replays the run, another seed changes it`, () => {
    const sc = pageScenario({ feedback, delay: 1, seed: 11 });
    const one = replays(sc);
    const other = new Simulation(engine, { ...sc, feedback: { ...sc.feedback, seed: 12 } });
    other.advanceTo(2);
    other.runs.forEach((run, i) => assert.notDeepEqual(run.theta, one.runs[i].theta, `${run.name} with another seed`));
    for (const run of one.runs) assert.equal(run.status, SIM.RUNNING, `${run.name} balances`);
  });
}

test('a feedback path or a delay on a continuous loop is refused, naming the field', () => {
  for (const [extra, field] of [[{ feedback: 'kalman' }, 'feedback'], [{ feedback: 'noisy' }, 'feedback'], [{ delay: 2 }, 'delay']]) {
    const { ok, errors } = buildScenario({ ...defaults(), ...extra });
    assert.equal(ok, false);
    assert.match(errors[field], /choose a control rate other than continuous/);
  }
});

test('the exact state with a delay runs the loop; zero torque until the first output arrives', () => {
  const sc = pageScenario({ delay: 3, pitch0: 10 });
  const sim = new Simulation(engine, sc);
  sim.advanceTo(0.1);
  for (const run of sim.runs) {
    assert.ok(run.robot instanceof FeedbackRobot);
    // samples every 10 ms at 100 Hz: the first three periods apply the idle zero torque
    assert.deepEqual(run.torque.slice(0, 3), [0, 0, 0], run.name);
    assert.notEqual(run.torque[3], 0, run.name);
  }
});

/** The page's scenario of the hobby robot through its motors (pololu_37d_30 of generated.js). */
function motorScenario(extra) {
  return pageScenario({ preset: 'hobby', motor: 'pololu_37d_30', control_rate: '200', ...extra });
}

test('the page\'s motor scenario is the vectors\' run: the library\'s motor, the LFB at 70°, 200 Hz, from 10°', () => {
  const v = fb.runs.find((r) => r.name === 'motor: exact LFB 200 Hz, hobby robot, paper plant');
  const sc = motorScenario({ ctrl: 'lfb' });
  assert.deepEqual(sc.motor, v.motor, 'the motor of the page is the library\'s preset');
  const sim = new Simulation(engine, sc);
  sim.advanceTo(v.t_final);
  const run = sim.runs[0];
  assert.ok(run.robot instanceof FeedbackRobot, 'a motor runs the page\'s loop');
  let worst = 0;
  v.state.forEach((want, j) => {
    const got = [run.x[j], run.xdot[j], run.theta[j], run.thetadot[j]];
    const scale = Math.max(1, ...want.map(Math.abs));
    got.forEach((g, q) => {
      worst = Math.max(worst, Math.abs(g - want[q]) / scale);
    });
    assert.ok(Math.abs(run.torque[j] - v.torque[j]) <= FEEDBACK_VS_PYTHON * Math.max(1, Math.abs(v.torque[j])), `torque[${j}]`);
  });
  assert.ok(worst <= FEEDBACK_VS_PYTHON, `largest state difference ${worst}`);
});

test('motors: many short advances equal one long one, a reset replays the run, a supply the law reaches changes it', () => {
  const one = replays(motorScenario({ feedback: 'kalman', delay: 1, pitch0: 10 }));
  const low = new Simulation(engine, motorScenario({ feedback: 'kalman', delay: 1, pitch0: 10, supply_voltage: 4 }));
  low.advanceTo(2);
  // the LFB reaches 4 V (and falls), the LQR's voltage stays below it: its run is unchanged
  const [lfb, lqr] = low.runs;
  assert.ok(lfb.saturated.includes(1) && lfb.status === SIM.FELL, 'the LFB at 4 V reaches the supply and falls');
  assert.notDeepEqual(lfb.theta, one.runs[0].theta.slice(0, lfb.theta.length), 'the LFB at 4 V');
  assert.ok(!lqr.saturated.includes(1), 'the LQR stays below 4 V');
  assert.deepEqual(lqr.theta, one.runs[1].theta, 'the LQR at 4 V');
  for (const run of one.runs) assert.equal(run.status, SIM.RUNNING, `${run.name} balances`);
});

test('a motor on a continuous loop or on a robot whose I cannot hold the rotors is refused, naming the field', () => {
  const cont = buildScenario({ ...defaults(), preset: 'hobby', motor: 'pololu_37d_30' });
  assert.equal(cont.ok, false);
  assert.match(cont.errors.motor, /choose a control rate other than continuous/);
  const small = buildScenario({ ...defaults(), preset: 'custom', motor: 'pololu_37d_30', control_rate: '200', I: 1e-3 });
  assert.equal(small.ok, false);
  assert.match(small.errors.motor, /must include the motors' reflected rotor inertia 2 N² J = 0\.0036 kg m²/);
});
