import { test } from 'node:test';
import assert from 'node:assert/strict';
import { FIELDS, ROBOT_FIELDS, PRESETS, defaults, parseQuery, toQuery, validateField } from '../../src/js/spec.js';
import { buildScenario } from '../../src/js/scenario.js';
import { vectors, robot } from './vectors.js';

test('robot fields have the ranges and units of twr.params.RobotParams.field_specs()', () => {
  const units = { 'kg m^2': 'kg m²' };
  for (const name of ROBOT_FIELDS) {
    const py = vectors.field_specs[name];
    const f = FIELDS[name];
    assert.equal(f.low, py.low, `${name} low`);
    assert.equal(f.high, py.high, `${name} high`);
    assert.equal(f.lowOpen, true, `${name}: the low end is open, as (low, high]`);
    assert.equal(f.highOpen, false, `${name}: the high end is closed`);
    assert.equal(f.unit, units[py.unit] ?? py.unit, `${name} unit`);
    assert.equal(f.doc, py.doc, `${name} doc`);
  }
});

test('the presets are twr.params.PRESETS: Table I and the hobby robot', () => {
  assert.deepEqual(PRESETS.paper, robot('paper').params);
  assert.deepEqual(PRESETS.hobby, vectors.feedback.runs.find((r) => r.name.includes('hobby')).robot);
});

test('validation refuses out-of-range, non-numeric and non-finite text, naming the range', () => {
  assert.deepEqual(validateField('M', '43'), { ok: true, value: 43 });
  for (const bad of ['-5', '0', '10001', 'abc', '', 'NaN', 'Infinity', '1e999', '0x10', '4 3']) {
    const res = validateField('M', bad);
    assert.equal(res.ok, false, `M = "${bad}" must be refused`);
    assert.match(res.error, /\(0.001, 10000\] kg/);
  }
  assert.deepEqual(validateField('torque_limit', ''), { ok: true, value: null });
  assert.equal(validateField('kd', '0').ok, false);
  assert.equal(validateField('control_rate', '333').ok, false);
  assert.equal(validateField('pitch0', '89').ok, true);
  assert.equal(validateField('pitch0', '90').ok, false);
});

test('the URL holds the whole state: a query round-trips and defaults give an empty query', () => {
  assert.equal(toQuery(defaults()), '');
  const v = { ...defaults(), ctrl: 'lfb', pitch0: 85, speed_ref: 0.5, theta_tilde: 86, torque_limit: 250,
    control_rate: '200', q_pitch: 300, play_speed: '4', kd: 12.5 };
  const q = toQuery(v);
  assert.match(q, /ctrl=lfb/);
  assert.match(q, /lqr_q=%2C300%2C(&|$)/); // the other two weights stay the robot's defaults
  const back = parseQuery(`?${q}`);
  assert.deepEqual(back.warnings, []);
  assert.deepEqual(back.values, v);
  const custom = { ...defaults(), preset: 'custom', M: 10, l: 0.5 };
  assert.deepEqual(parseQuery(toQuery(custom)).values, custom);
  // the feedback path and the hobby preset (whose robot fields are not written)
  const hobby = { ...defaults(), preset: 'hobby', ...robotFields(PRESETS.hobby), control_rate: '200', feedback: 'noisy',
    noise_x: 0.1, noise_speed: 0, noise_pitch: 1.5, noise_rate: 3, delay: 4, seed: 4294967295 };
  const hq = toQuery(hobby);
  assert.doesNotMatch(hq, /M=/);
  assert.deepEqual(parseQuery(`?${hq}`).values, hobby);
});

const robotFields = (p) => Object.fromEntries(ROBOT_FIELDS.map((k) => [k, p[k]]));

test('a robot field in the URL makes the robot custom; bad URL values are reported, not used', () => {
  const { values, warnings } = parseQuery('?M=20&pitch0=200&bogus=1&lqr_q=1,2');
  assert.equal(values.preset, 'custom');
  assert.equal(values.M, 20);
  assert.equal(values.m, PRESETS.paper.m);
  assert.equal(values.pitch0, defaults().pitch0);
  assert.equal(warnings.length, 3);
  assert.match(warnings.join('\n'), /pitch0/);
  assert.match(warnings.join('\n'), /bogus/);
  assert.match(warnings.join('\n'), /lqr_q/);
});

test('a scenario without a stabilising LQR is refused with a reason', () => {
  const { ok, errors } = buildScenario({ ...defaults(), q_speed: 0 });
  assert.equal(ok, false);
  assert.match(errors.lqr, /Q speed must be > 0/);
});

test('k1 overrides theta_tilde; kd and kw override the design', () => {
  const { scenario } = buildScenario({ ...defaults(), k1: 4, kd: 3, kw: 0.5 });
  assert.equal(scenario.lfb.gains.k1, 4);
  assert.ok(Math.abs((scenario.lfb.singularity * 180) / Math.PI - 60) < 1e-12);
  // the certified tilt is where |1 - k1 cos^2| reaches the guard, arccos(sqrt(1.001 / 4))
  assert.ok(Math.abs(scenario.lfb.thetaTilde - Math.acos(Math.sqrt(1.001 / 4))) < 1e-12);
  assert.equal(scenario.lfb.gains.kd, 3);
  assert.equal(scenario.lfb.gains.kw, 0.5);
});

// The plant switch: paper (the default) or reaction, whose LFB law, tilt range, default tilt and
// LQR linearisation are its own.
test('the plant is a URL setting with the library\'s default tilt of each plant', () => {
  assert.deepEqual(FIELDS.plant.choices, ['paper', 'reaction']);
  assert.equal(defaults().plant, 'paper');
  assert.match(FIELDS.plant.doc, /paper: eqs\. 1-2 as printed; the body does not feel the wheel torque/);
  assert.match(FIELDS.plant.doc, /reaction: the motor's stator is fixed to the body, so the body feels −T, as on a real robot/);
  const r = parseQuery('?plant=reaction');
  assert.deepEqual(r.warnings, []);
  assert.equal(r.values.plant, 'reaction');
  assert.equal(r.values.theta_tilde, vectors.reaction.default_theta_tilde_deg);
  assert.equal(toQuery(r.values), 'plant=reaction');
  const v = { ...defaults('reaction'), theta_tilde: 120, pitch0: 85 };
  assert.deepEqual(parseQuery(`?${toQuery(v)}`).values, v);
  // a tilt outside the plant's range is refused with the range, and the plant's default used
  const bad = parseQuery('?plant=reaction&theta_tilde=2.1');
  assert.equal(bad.values.theta_tilde, vectors.reaction.default_theta_tilde_deg);
  assert.match(bad.warnings.join(), /theta_tilde: θ̃ on the reaction plant for this robot must be in \(2\.131, 179\.9\] °; got 2\.1/);
  // below 90 degrees on this plant k1 may be below 1 (P(0) > 0 is the bound)
  assert.deepEqual(parseQuery('?plant=reaction&theta_tilde=70').warnings, []);
  const paper = parseQuery('?theta_tilde=95');
  assert.equal(paper.values.theta_tilde, defaults().theta_tilde);
  assert.match(paper.warnings.join(), /θ̃ on the paper plant must be in \[2, 89\.9\] °; got 95/);
  for (const q of ['?plant=mars', '?plant=', '?plant=Reaction']) {
    const res = parseQuery(q);
    assert.equal(res.values.plant, 'paper', q);
    assert.match(res.warnings.join(), /plant must be one of paper, reaction/, q);
  }
});

test('on the reaction plant the scenario runs the re-derived law with design_lfb_reaction\'s gains and an LQR on its linearisation', () => {
  const entry = vectors.reaction.robots.paper;
  const want = entry.design.by_theta_tilde.find((e) => e.theta_tilde_deg === 89 && e.kv === 1);
  const { ok, errors, scenario } = buildScenario(defaults('reaction'));
  assert.ok(ok, JSON.stringify(errors));
  assert.equal(scenario.plant, 'reaction');
  assert.equal(scenario.lfb.kind, 'lfb_reaction');
  for (const k of ['k1', 'kd', 'kw']) assert.ok(Math.abs(scenario.lfb.gains[k] - want[k]) <= 1e-12 * Math.abs(want[k]), k);
  assert.ok(Math.abs(scenario.lfb.thetaTilde - want.certified_tilt_rad) <= 1e-12);
  assert.ok(Math.abs(scenario.lfb.omega1Level - want.omega1_level) <= 1e-12 * want.omega1_level);
  // the LQR is the page's Riccati solution on the reaction plant: not the paper plant's gain
  const paper = buildScenario(defaults()).scenario;
  assert.ok(Math.abs(scenario.lqr.K[1] - paper.lqr.K[1]) > 1e-3 * Math.abs(paper.lqr.K[1]));
  // a singularity past 90 degrees certifies up to 90 degrees
  const wide = buildScenario({ ...defaults('reaction'), theta_tilde: 120 }).scenario;
  assert.equal(wide.lfb.thetaTilde, Math.PI / 2);
  assert.ok(Math.abs((wide.lfb.singularity * 180) / Math.PI - 120) < 1e-9);
  // a typed tilt outside the plant's range is an error next to the field
  const typed = buildScenario({ ...defaults('reaction'), theta_tilde: 2.1 });
  assert.equal(typed.ok, false);
  assert.match(typed.errors.theta_tilde, /\(2\.131, 179\.9\] °/);
  const low = buildScenario({ ...defaults('reaction'), theta_tilde: 60 });
  assert.ok(low.ok && low.scenario.lfb.gains.k1 < 1, 'a 60 degree design has k1 below 1');
  assert.match(buildScenario({ ...defaults(), theta_tilde: 100 }).errors.theta_tilde, /\[2, 89\.9\] °/);
});

test('a small robot designs the reaction law at the default 89 degrees (k1 below 1) and refuses a tilt below its range', () => {
  const small = robot('small').params;
  const v = { ...defaults('reaction'), preset: 'custom', ...small };
  const { ok, errors, scenario } = buildScenario(v);
  assert.ok(ok, JSON.stringify(errors));
  assert.ok(scenario.lfb.gains.k1 < 1);
  const low = buildScenario({ ...v, theta_tilde: 2.2 });
  assert.equal(low.ok, false);
  assert.match(low.errors.theta_tilde, /\(2\.405, 179\.9\] °; got 2\.2/);
});
