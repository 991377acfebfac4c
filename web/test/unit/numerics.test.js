// RK4's stability region against the page's loops (numerics.js, twr.sim.numerics): a loop whose
// fastest decaying mode lies outside it at the page's step is not run (status NUMERICAL).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { loadEngine } from './engine.js';
import { RK4_REAL_LIMIT, rk4Amplification, rk4Check } from '../../src/js/numerics.js';
import { buildScenario, DT } from '../../src/js/scenario.js';
import { defaults } from '../../src/js/spec.js';
import { NUMERICAL, Simulation } from '../../src/js/sim.js';
import { SIM } from '../../src/js/engine.js';
import { SAME_FORMULA } from './tolerances.js';

test('the region meets the real axis at -2.785 and the imaginary axis at 2.828', () => {
  assert.ok(Math.abs(rk4Amplification(-RK4_REAL_LIMIT, 0) - 1) < SAME_FORMULA);
  assert.ok(Math.abs(rk4Amplification(0, 2 * Math.SQRT2) - 1) < SAME_FORMULA);
  assert.ok(rk4Amplification(-1, 0) < 1 && rk4Amplification(-2.9, 0) > 1);
  // |R(z)| of a complex z, against the polynomial written out term by term
  const [re, im] = [-1.3, 1.7];
  const z = { re, im };
  const mul = (a, b) => ({ re: a.re * b.re - a.im * b.im, im: a.re * b.im + a.im * b.re });
  let term = { re: 1, im: 0 };
  const sum = { re: 1, im: 0 };
  for (const k of [1, 2, 3, 4]) {
    term = mul(term, z);
    term = { re: term.re / k, im: term.im / k };
    sum.re += term.re;
    sum.im += term.im;
  }
  assert.ok(Math.abs(rk4Amplification(re, im) - Math.hypot(sum.re, sum.im)) < SAME_FORMULA);
});

test('a mode past the limit is refused with the step it would need', () => {
  const fast = [{ re: -3500, im: 0 }, { re: -2, im: 1 }, { re: -2, im: -1 }];
  const check = rk4Check(fast, 1e-3);
  assert.ok(check.unstable);
  assert.ok(Math.abs(check.fastest - 3.5) < SAME_FORMULA);
  assert.match(check.message, /\|λ\| dt = 3\.50 at dt = 1 ms, outside RK4's stability region/);
  assert.equal(rk4Check(fast, check.stableDt).unstable, false);
  // a growing mode is the robot's own instability, not the integrator's
  assert.equal(rk4Check([{ re: 5000, im: 0 }], 1e-3).unstable, false);
});

const engine = await loadEngine();

test('the page does not run an LQR whose poles RK4 cannot integrate at its step', () => {
  const extreme = { ...defaults(), ctrl: 'both', q_pitch: 1e8, q_rate: 1e4, lqr_r: 1e-8 };
  const { ok, errors, scenario } = buildScenario(extreme);
  assert.ok(ok, JSON.stringify(errors));
  assert.ok(scenario.integration.lqr.unstable && !scenario.integration.lfb.unstable);
  assert.ok(scenario.integration.lqr.fastest > RK4_REAL_LIMIT);
  const fastest = Math.max(...scenario.lqr.eig.map((e) => Math.hypot(e.re, e.im)));
  assert.ok(Math.abs(scenario.integration.lqr.fastest - fastest * DT) < SAME_FORMULA * fastest * DT);
  const sim = new Simulation(engine, scenario);
  sim.advanceChunks(5);
  const [lfb, lqr] = sim.runs;
  assert.equal(lqr.status, NUMERICAL);
  assert.equal(lqr.t.length, 0);
  assert.match(lqr.message, /not integrated/);
  assert.equal(lfb.status, SIM.RUNNING);
  // sampled at 100 Hz the torque is held over each step: RK4 integrates the plant alone
  const sampled = buildScenario({ ...extreme, control_rate: '100' }).scenario;
  assert.equal(sampled.integration.lqr.unstable, false);
  // the default loops run
  const plain = buildScenario({ ...defaults(), ctrl: 'both' }).scenario;
  assert.ok(!plain.integration.lqr.unstable && !plain.integration.lfb.unstable);
});
