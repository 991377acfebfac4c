// The WebAssembly build against the shared vectors of the C library (tests/vectors, written by
// tools/gen_vectors.py from the Python reference): the same files and checks as
// csrc/tests/test_libtwr.c in its double build, through the page's engine, for both plants
// (the paper's eqs. 1-2 and the reaction plant, reaction_*.txt).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { loadEngine } from './engine.js';
import { C_VS_PYTHON, ROLLOUT_GROWTH } from './tolerances.js';
import { IO } from '../../src/js/generated.js';
import { vectors } from './vectors.js';

const engine = await loadEngine();
const ROOT = new URL('../../../', import.meta.url);
const SPECIAL = { nan: NaN, inf: Infinity, '+inf': Infinity, '-inf': -Infinity };

function number(tok, where) {
  const v = tok.toLowerCase() in SPECIAL ? SPECIAL[tok.toLowerCase()] : Number(tok);
  if (Number.isNaN(v) && tok.toLowerCase() !== 'nan') throw new Error(`${where}: not a number: ${tok}`);
  return v;
}

/** The records of a vector file: {key, v (numbers), where (file:line)}, comments skipped. */
function records(name) {
  const text = readFileSync(new URL(`tests/vectors/${name}`, ROOT), 'utf8');
  const out = [];
  text.split('\n').forEach((line, i) => {
    const [key, ...toks] = line.trim().split(/\s+/);
    if (!key || key.startsWith('#')) return;
    const where = `${name}:${i + 1}`;
    out.push({ key, v: toks.map((t) => number(t, where)), where });
  });
  return out;
}

/** The law records of the files: the paper's LFB, the reaction plant's LFB and the linear law;
 * one replaces the others. */
const LAWS = ['lfb', 'lfbr', 'lqr'];

/** Records grouped into blocks: the setup records (plant, robot, a law, config) in force, then
 * the cases that follow them. */
function blocks(name) {
  const out = [];
  let setup = {};
  for (const r of records(name)) {
    if (r.key === 'case') {
      if (!out.length || out.at(-1).setup !== setup) out.push({ setup, cases: [] });
      out.at(-1).cases.push(r);
    } else {
      setup = { ...setup, [r.key]: r };
      if (LAWS.includes(r.key)) for (const other of LAWS) if (other !== r.key) delete setup[other];
    }
  }
  assert.ok(out.length > 0, `${name} has cases`);
  return out;
}

/** |got - want| <= tol max(1, cond) max(1, |want|); NaN matches NaN, inf matches inf. */
function close(got, want, cond, what, where) {
  let ok;
  if (Number.isNaN(want)) ok = Number.isNaN(got);
  else if (!Number.isFinite(want)) ok = got === want;
  else ok = Math.abs(got - want) <= C_VS_PYTHON * Math.max(1, cond) * Math.max(1, Math.abs(want));
  assert.ok(ok, `${where}: ${what} ${got} vs ${want} (tolerance times ${Math.max(1, cond)})`);
}

const PARAMS = ['M', 'm', 'I', 'Ip', 'l', 'r', 'g'];

/** Slot 0 set up as a block says; a plant-only block gets a zero linear law. The plant is the
 * block's `plant` record (0 paper, 1 reaction) or, in the reaction files without one
 * (reaction_lfb.txt, reaction_dynamics.txt), the given default. */
function configure(setup, config = { v: [1e-3, 1, 0, 0, 0, 1, Math.PI / 2] }, plantDefault = 'paper') {
  const params = Object.fromEntries(PARAMS.map((k, i) => [k, setup.robot.v[i]]));
  const plant = setup.plant ? ['paper', 'reaction'][setup.plant.v[0]] : plantDefault;
  assert.ok(plant, `a known plant: ${setup.plant?.where}`);
  let controller = { kind: 'lqr', K: [0, 0, 0] };
  if (setup.lfb) {
    const [k1, kd, kv, kw, variant, guard] = setup.lfb.v;
    controller = { kind: 'lfb', gains: { k1, kd, kv, kw }, variant, guard };
  } else if (setup.lfbr) {
    const [k1, kd, kv, kw, guard] = setup.lfbr.v;
    controller = { kind: 'lfb_reaction', gains: { k1, kd, kv, kw }, guard };
  } else if (setup.lqr) {
    const position = setup.lqr.v[4] === 1;
    controller = { kind: 'lqr', K: setup.lqr.v.slice(0, position ? 4 : 3) };
  }
  const [dt, , speedRef, torqueLimit, holdSteps, , fallAngle] = config.v;
  const robot = engine.robot(0);
  robot.configure({ params, plant, controller, dt, torqueLimit, holdSteps, fallAngle, speedRef });
  return robot;
}

function describe(block) {
  const s = block.setup;
  const law = s.lfb
    ? `LFB k1=${s.lfb.v[0]} variant ${s.lfb.v[4]}`
    : s.lfbr ? `reaction LFB k1=${s.lfbr.v[0]}` : s.lqr ? `LQR position ${s.lqr.v[4]}` : 'plant';
  const plant = s.plant ? ` on plant ${s.plant.v[0]}` : '';
  return `from line ${block.cases[0].where.split(':')[1]}: ${law}${plant}, ${block.cases.length} cases`;
}

test('the tolerances are those of tests/tolerances.py for the C double build', () => {
  const py = readFileSync(new URL('tests/tolerances.py', ROOT), 'utf8');
  for (const [name, value] of Object.entries({ C_VS_PYTHON, ROLLOUT_GROWTH })) {
    const m = py.match(new RegExp(`^${name} *= *([^ #\\n]+)`, 'm'));
    assert.ok(m, `${name} in tests/tolerances.py`);
    assert.equal(Number(m[1]), value, name);
  }
});

for (const block of blocks('lfb.txt')) {
  test(`lfb.txt ${describe(block)}: torque, status, v, V1, in_region`, () => {
    const robot = configure(block.setup);
    for (const { v, where } of block.cases) {
      const [torque, status, vWant, V1, inRegion, cond] = v.slice(5);
      robot.setState(v.slice(0, 4));
      robot.setSpeedRef(v[4]);
      const law = robot.control();
      assert.equal(law.status, status, `${where}: status`);
      close(law.torque, torque, cond, 'torque', where);
      assert.ok(Number.isFinite(law.torque), `${where}: finite torque`);
      if (status === 0) close(robot.lfbV(), vWant, cond, 'v', where); // in the guard v is noise
      close(robot.v1(), V1, cond, 'V1', where);
      assert.equal(robot.inRegion() ? 1 : 0, inRegion, `${where}: in_region`);
    }
  });
}

for (const block of blocks('lqr.txt')) {
  test(`lqr.txt ${describe(block)}: torque, status`, () => {
    const robot = configure(block.setup);
    for (const { v, where } of block.cases) {
      const [torque, status, cond] = v.slice(5);
      robot.setState(v.slice(0, 4));
      robot.setSpeedRef(v[4]);
      const law = robot.control();
      assert.equal(law.status, status, `${where}: status`);
      close(law.torque, torque, cond, 'torque', where);
    }
  });
}

for (const block of blocks('reaction_lfb.txt')) {
  test(`reaction_lfb.txt ${describe(block)}: torque, status, V1, in_region`, () => {
    const robot = configure(block.setup, undefined, 'reaction');
    assert.ok(block.setup.lfbr, 'the reaction plant\'s law');
    for (const { v, where } of block.cases) {
      const [torque, status, V1, inRegion, cond] = v.slice(5);
      robot.setState(v.slice(0, 4));
      robot.setSpeedRef(v[4]);
      const law = robot.control();
      assert.equal(law.status, status, `${where}: status`);
      close(law.torque, torque, cond, 'torque', where);
      close(robot.v1(), V1, cond, 'V1', where);
      assert.equal(robot.inRegion() ? 1 : 0, inRegion, `${where}: in_region`);
    }
  });
}

/** The dynamics files: the derivative and one RK4 step of the slot's plant. */
function dynamicsTests(name, plant) {
  for (const block of blocks(name)) {
    test(`${name} ${describe(block)}: the ${plant} plant and one RK4 step`, () => {
      const robot = configure(block.setup, undefined, plant);
      for (const { v, where } of block.cases) {
        const cond = v[14];
        robot.setState(v.slice(0, 4));
        const d = robot.dynamics(v[4]);
        const x1 = robot.rk4Step(v[4], v[5]);
        for (let q = 0; q < 4; q++) {
          close(d[q], v[6 + q], cond, `dynamics[${q}]`, where);
          close(x1[q], v[10 + q], cond, `rk4 step[${q}]`, where);
        }
      }
    });
  }
}

dynamicsTests('dynamics.txt', 'paper');
dynamicsTests('reaction_dynamics.txt', 'reaction');

/** The rollout files: status, end step and final state of twr_rollout through the glue. */
function rolloutTests(name, plant) {
  for (const block of blocks(name)) {
    test(`${name} ${describe(block)}: status, end step, final state`, () => {
      const config = block.setup.config;
      const robot = configure(block.setup, config, plant);
      assert.equal(robot.plant, plant, 'the plant of the file');
      for (const { v, where } of block.cases) {
        robot.setState(v.slice(0, 4));
        const run = robot.advance(1, config.v[1]);
        assert.equal(run.status, v[4], `${where}: status`);
        assert.equal(run.endStep, v[5], `${where}: end step`);
        robot.getState().forEach((x, q) => close(x, v[6 + q], ROLLOUT_GROWTH, `final state[${q}]`, where));
      }
    });
  }
}

rolloutTests('rollout.txt', 'paper');
rolloutTests('reaction_rollout.txt', 'reaction');

test('a plant or controller kind the glue does not know is refused', () => {
  const robot = engine.robot(1);
  const params = { M: 43, m: 2.8, I: 0.09, Ip: 1.3, l: 0.19, r: 0.2, g: 9.81 };
  const base = { params, controller: { kind: 'lqr', K: [0, 0, 0] }, dt: 1e-3, torqueLimit: 0, holdSteps: 0, fallAngle: 1.5, speedRef: 0 };
  assert.throws(() => robot.configure({ ...base, plant: 'mars' }), /unknown plant/);
  assert.throws(() => robot.configure({ ...base, plant: 'toString' }), /unknown plant/);
  const io = engine.io();
  robot.configure(base);
  for (const [slotName, value] of [['PLANT', 2], ['PLANT', 0.5], ['PLANT', NaN], ['KIND', 3], ['KIND', -1]]) {
    io[IO[slotName]] = value;
    assert.equal(engine.x.web_setup(1), vectors.error_codes.TWR_ERR_CONFIG, `${slotName} = ${value}: TWR_ERR_CONFIG`);
    robot.configure(base);
  }
});
