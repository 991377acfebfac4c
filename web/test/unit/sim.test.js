// The WebAssembly physics through the page's Simulation, against twr.simulate's trajectories.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { loadEngine } from './engine.js';
import { Simulation } from '../../src/js/sim.js';
import { SIM } from '../../src/js/engine.js';
import { buildScenario, DT, FALL_ANGLE, SINGULAR_GUARD } from '../../src/js/scenario.js';
import { defaults } from '../../src/js/spec.js';
import { designLfb, k1ForThetaTilde } from '../../src/js/model.js';
import { lqrGain } from '../../src/js/lqr.js';
import { vectors, robot } from './vectors.js';
import { SIM_VS_PYTHON } from './tolerances.js';

const engine = await loadEngine();

test('the module is the double build of the library', () => {
  assert.equal(engine.precisionBits, 64);
});

function scenarioFor(traj, p) {
  const k1 = k1ForThetaTilde((70 * Math.PI) / 180);
  const lqr = lqrGain(p, [1, 100, 1], 0.01);
  const hold = traj.control_period ? Math.round(traj.control_period / traj.dt) : 0;
  return {
    params: p,
    lfb: { gains: designLfb(p, k1, 1), guard: SINGULAR_GUARD },
    lqr: { K: lqr.K },
    controllers: [traj.controller],
    dt: traj.dt,
    holdSteps: hold,
    chunkSteps: traj.record_every,
    torqueLimit: traj.torque_limit ?? 0,
    fallAngle: FALL_ANGLE,
    x0: traj.initial_state,
    speedRef: traj.speed_ref,
    push: 1,
    pushHeight: 0,
  };
}

for (const traj of vectors.trajectories.paper) {
  test(`trajectory "${traj.name}" as twr.simulate (status, end time, samples)`, () => {
    const p = robot('paper').params;
    const sim = new Simulation(engine, scenarioFor(traj, p));
    sim.advanceTo(traj.t_final);
    const run = sim.runs[0];
    assert.equal(run.status, traj.status, `status ${run.status} vs ${traj.status}`);
    if (traj.status !== SIM.RUNNING) assert.ok(Math.abs(run.endTime - traj.end_time) < 1e-9, `end ${run.endTime} vs ${traj.end_time}`);
    const n = traj.state.filter((s) => s !== null).length;
    assert.equal(run.t.length, n, 'number of samples');
    for (let j = 0; j < n; j++) {
      assert.ok(Math.abs(run.t[j] - traj.t[j]) < 1e-12, `t[${j}]`);
      const want = traj.state[j];
      const got = [run.x[j], run.xdot[j], run.theta[j], run.thetadot[j]];
      const scale = Math.max(1, ...want.map(Math.abs));
      got.forEach((v, q) => assert.ok(Math.abs(v - want[q]) <= SIM_VS_PYTHON * scale, `state[${j}][${q}] ${v} vs ${want[q]}`));
      if (traj.torque[j] !== null) {
        const ts = Math.max(1, Math.abs(traj.torque[j]));
        assert.ok(Math.abs(run.torque[j] - traj.torque[j]) <= SIM_VS_PYTHON * ts, `torque[${j}] ${run.torque[j]} vs ${traj.torque[j]}`);
      }
    }
  });
}

test('advancing in many small calls equals one long call (the chunks carry no hidden state)', () => {
  const traj = vectors.trajectories.paper[1]; // sampled control, saturation, speed reference
  const p = robot('paper').params;
  const one = new Simulation(engine, scenarioFor(traj, p));
  one.advanceTo(1.5);
  const many = new Simulation(engine, scenarioFor(traj, p));
  for (let t = 0.01; t <= 1.5 + 1e-9; t += 0.01 * (1 + (Math.round(t * 100) % 3))) many.advanceTo(t);
  many.advanceTo(1.5);
  assert.deepEqual(many.runs[0].theta, one.runs[0].theta);
  assert.deepEqual(many.runs[0].torque, one.runs[0].torque);
});

// theta_tilde = 70 degrees: the designed gains of the library's default tilt (86 degrees) take
// 33 s from 30 degrees, and these tests are about the simulation, not that choice.
test('a scenario at theta_tilde 70 builds, runs both robots and recovers within 1 degree', () => {
  const { ok, errors, scenario } = buildScenario({ ...defaults(), theta_tilde: 70 });
  assert.ok(ok, JSON.stringify(errors));
  assert.equal(scenario.dt, DT);
  const sim = new Simulation(engine, scenario);
  sim.advanceTo(15);
  for (const run of sim.runs) {
    assert.equal(run.status, SIM.RUNNING);
    assert.ok(run.settleTime !== null && run.settleTime < 15, `${run.name} settles`);
  }
  assert.equal(sim.runs[0].certified, true, 'LFB ends in Omega_1');
});

test('a push tilts the robot, and the controller brings it back', () => {
  const v = { ...defaults(), pitch0: 0, push: 10, theta_tilde: 70 };
  const { scenario } = buildScenario(v);
  const sim = new Simulation(engine, scenario);
  sim.advanceTo(0.5);
  sim.push(+1);
  sim.advanceTo(12);
  for (const run of sim.runs) {
    const peak = Math.max(...run.theta.map(Math.abs));
    assert.ok(peak > (2 * Math.PI) / 180, `${run.name} tilted by ${(peak * 180) / Math.PI} deg`);
    assert.equal(run.status, SIM.RUNNING);
    assert.ok(run.settleTime > 0.5 && run.settleTime < 12, `${run.name} recovered at ${run.settleTime}`);
  }
});

test('the library refuses invalid settings with a message (no NaN reaches the page)', () => {
  const robotSlot = engine.robot(0);
  assert.throws(() => robotSlot.configure({
    params: { M: -1, m: 1, I: 1, Ip: 1, l: 1, r: 1, g: 9.81 },
    controller: { kind: 'lqr', K: [0, 0, 0] }, dt: DT, torqueLimit: 0, holdSteps: 0,
    fallAngle: FALL_ANGLE, speedRef: 0,
  }), /robot parameter/);
});

test('a run whose state leaves the physical range stops with its status and keeps finite samples', async () => {
  const { STATE_LIMITS, OUT_OF_RANGE, inPhysicalRange } = await import('../../src/js/sim.js');
  // the robot carried 200 km along the ground (the page never does that; gains that blow the
  // model up do it within a chunk, and would end as a fall here)
  const { ok, errors, scenario } = buildScenario({ ...defaults(), theta_tilde: 70, pitch0: 0 });
  assert.ok(ok, JSON.stringify(errors));
  const sim = new Simulation(engine, scenario);
  sim.advanceTo(0.05);
  for (const run of sim.runs) run.robot.setState([2 * STATE_LIMITS.x, 0, 0.01, 0]);
  sim.advanceTo(0.2);
  for (const run of sim.runs) {
    assert.equal(run.status, OUT_OF_RANGE, run.name);
    assert.equal(run.running, false);
    assert.ok(Math.abs(run.endTime - 0.06) < 1e-12, `${run.name} stopped at the first sample after the push: ${run.endTime}`);
    assert.ok(inPhysicalRange(run.state), 'the shown state is the last sample in range');
    for (const k of ['x', 'xdot', 'theta', 'thetadot', 'torque']) assert.ok(run[k].every(Number.isFinite), k);
    if (run.name === 'lfb') assert.equal(run.V1, null);
  }
  const t = sim.time;
  sim.advanceTo(1);
  assert.ok(sim.time > t && sim.runs.every((r) => r.t[r.t.length - 1] <= 0.06), 'stopped runs take no more samples');
});

test('the issue 9 blow-up (kd = kw = kv = 1e6 at 10 Hz) ends within a second of simulated time', () => {
  const v = { ...defaults(), control_rate: '10', kd: 1e6, kw: 1e6, kv: 1e6 };
  const { scenario } = buildScenario(v);
  const sim = new Simulation(engine, scenario);
  sim.advanceTo(5);
  const lfb = sim.runs.find((r) => r.name === 'lfb');
  assert.equal(lfb.running, false);
  assert.ok(lfb.endTime < 1, `ended at ${lfb.endTime}`);
  assert.ok(lfb.state.every(Number.isFinite) && Math.abs(lfb.state[0]) <= 1e5, `shown state ${lfb.state}`);
});

test('the reaction plant\'s scenario runs both robots on that plant: the LFB with its own law, certified from 85 degrees', () => {
  const { ok, errors, scenario } = buildScenario({ ...defaults('reaction'), pitch0: 85 });
  assert.ok(ok, JSON.stringify(errors));
  // the paper's law at its default tilt does not certify that start (first: the slots are shared)
  const paper = new Simulation(engine, buildScenario({ ...defaults(), pitch0: 85 }).scenario);
  assert.equal(paper.runs[0].certified, false);
  const sim = new Simulation(engine, scenario);
  assert.deepEqual(sim.runs.map((r) => [r.robot.plant, r.robot.kind]), [['reaction', 'lfb_reaction'], ['reaction', 'lqr']]);
  assert.equal(sim.runs[0].certified, true, 'the 85 degree start is inside the reaction law\'s Omega_1');
  sim.advanceTo(10);
  assert.equal(sim.runs[0].status, SIM.RUNNING);
  assert.ok(sim.runs[0].settleTime !== null && sim.runs[0].settleTime < 10, 'the LFB settles');
  assert.equal(sim.runs[0].certified, true);
});
