// The page's part of the bad-input corpus: links (URL query strings) with bad, extreme or
// hostile values. Every case must end in a usable scenario with either a field-level message
// (naming the parameter and its allowed range) or the fallback banner; never an internal
// message, a NaN or an infinity in what the page shows.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { resolveLink } from '../../src/js/scenario.js';
import { Simulation } from '../../src/js/sim.js';
import { FIELDS } from '../../src/js/spec.js';
import { loadEngine } from './engine.js';

const engine = await loadEngine();
const trySim = (sc) => new Simulation(engine, sc);

/** [query, what must happen: 'field' (a message naming the parameter), 'fallback' (the
 * defaults with the banner) or 'ok' (accepted as it is, no message)] */
const CORPUS = [
  ['?M=-5', 'field'], ['?M=0', 'field'], ['?M=1e5', 'field'], ['?M=abc', 'field'], ['?M=', 'field'],
  ['?M=NaN', 'field'], ['?M=Infinity', 'field'], ['?M=1e999', 'field'], ['?M=0x10', 'field'],
  ['?l=%00', 'field'], ['?r=1,2', 'field'], ['?I=-0', 'field'], ['?Ip=1e-400', 'field'],
  ['?pitch0=95', 'field'], ['?pitch0=-90', 'field'], ['?pitch_rate0=1e4', 'field'],
  ['?speed_ref=11', 'field'], ['?push=0', 'field'], ['?push=201', 'field'],
  ['?theta_tilde=1', 'field'], ['?theta_tilde=90', 'field'], ['?k1=1', 'field'], ['?k1=1.001', 'field'],
  ['?kv=0', 'field'], ['?kd=-1', 'field'], ['?kw=1e7', 'field'],
  ['?lqr_q=1,2', 'field'], ['?lqr_q=1,2,3,4', 'field'], ['?lqr_q=-1,100,1', 'field'], ['?lqr_q=a,b,c', 'field'],
  ['?lqr_r=0', 'field'], ['?lqr_r=1e9', 'field'], ['?torque_limit=0', 'field'], ['?torque_limit=1e6', 'field'],
  ['?control_rate=7', 'field'], ['?control_rate=', 'field'], ['?play_speed=3', 'field'], ['?paused=2', 'field'],
  ['?ctrl=pid', 'field'], ['?preset=mars', 'field'], ['?nonsense=1', 'field'],
  ['?ctrl=<script>alert(1)</script>', 'field'], ['?%3Cimg%20src=x%3E=1', 'field'],
  // in range field by field, unusable together or in what follows from them
  ['?kv=1e-320', 'fallback'], ['?M=1e-300&l=1e-300', 'field'], ['?I=1e-300&M=1e4&r=1e-300', 'field'],
  ['?lqr_q=0,100,1', 'fallback'], ['?lqr_q=0,0,0', 'fallback'], ['?lqr_q=1e8,1e8,1e8&lqr_r=1e-8&M=1.01e-3&m=1e-3&I=1e-9&Ip=1e-9&l=1.01e-3&r=1.01e-3', 'fallback'],
  // extreme but usable
  ['?lqr_r=1e8', 'ok'], ['?kd=1e6&kw=1e6&kv=1e6&control_rate=10', 'ok'], ['?I=1e-300&Ip=1e-300', 'field'],
  ['?M=1e4&m=1e4&I=1e3&Ip=1e4&l=100&r=10', 'ok'], ['?k1=1e6', 'ok'], ['?theta_tilde=89.9&pitch0=89', 'ok'],
  ['?kd=1e-300&kw=1e-300', 'ok'], ['?M=1.01e-3&m=1e-3&I=1e-9&Ip=1e-9&l=1.01e-3&r=1.01e-3', 'ok'],
  // the plant switch and the tilt range of each plant
  ['?plant=mars', 'field'], ['?plant=', 'field'], ['?plant=<b>', 'field'], ['?plant=reaction&theta_tilde=2.1', 'field'],
  ['?theta_tilde=95', 'field'], ['?plant=reaction&theta_tilde=180', 'field'],
  ['?plant=reaction', 'ok'], ['?plant=reaction&pitch0=85', 'ok'], ['?plant=reaction&theta_tilde=120&pitch0=89', 'ok'],
  ['?plant=reaction&theta_tilde=78.2', 'ok'], ['?plant=reaction&theta_tilde=30', 'ok'], ['?plant=reaction&theta_tilde=179.9', 'ok'], ['?plant=reaction&k1=1e6', 'ok'],
  ['?plant=reaction&k1=1.01&torque_limit=100&control_rate=10', 'ok'],
  ['?plant=reaction&M=1e4&m=1e4&I=1e3&Ip=1e4&l=100&r=10', 'ok'],
  // a tiny robot with r = l: its reaction law designs from 2.94 degrees on, k1 below 1 too
  ['?plant=reaction&M=1.01e-3&m=1e-3&I=1e-9&Ip=1e-9&l=1.01e-3&r=1.01e-3&theta_tilde=120', 'ok'],
  ['?plant=reaction&M=1.01e-3&m=1e-3&I=1e-9&Ip=1e-9&l=1.01e-3&r=1.01e-3&theta_tilde=2.5', 'field'],
  ['?plant=reaction&M=1.01e-3&m=1e-3&I=1e-9&Ip=1e-9&l=1.01e-3&r=1.01e-3&k1=1.5', 'ok'],
  // a small robot: the default 89 degrees designs too (its k1, 0.86, is below 1)
  ['?plant=reaction&M=1.2&m=0.3&I=0.002&Ip=0.01&l=0.08&r=0.04', 'ok'],
  ['?plant=reaction&M=1.2&m=0.3&I=0.002&Ip=0.01&l=0.08&r=0.04&theta_tilde=95', 'ok'],
  // the feedback path: its names, ranges, integers, and that it needs a sampled loop
  ['?feedback=magic', 'field'], ['?feedback=', 'field'], ['?delay=-1', 'field'], ['?delay=1.5', 'field'],
  ['?delay=101', 'field'], ['?seed=-1', 'field'], ['?seed=abc', 'field'], ['?seed=1e20', 'field'], ['?seed=0.5', 'field'],
  ['?noise_pitch=-1', 'field'], ['?noise_pitch=1e9', 'field'], ['?noise_speed=NaN', 'field'], ['?noise_x=', 'field'],
  ['?feedback=kalman', 'fallback'], ['?feedback=noisy&delay=3', 'fallback'], ['?delay=3', 'fallback'], ['?delay=3&control_rate=100', 'ok'],
  ['?feedback=noisy&control_rate=100&delay=2&seed=42&noise_pitch=1', 'ok'], ['?feedback=kalman&control_rate=200', 'ok'],
  ['?feedback=complementary&control_rate=10&plant=reaction', 'ok'], ['?feedback=kalman&control_rate=1000&delay=100&seed=4294967295', 'ok'],
  ['?feedback=kalman&control_rate=10&M=1e4&m=1e4&I=1e3&Ip=1e4&l=100&r=10', 'ok'],
  ['?feedback=kalman&control_rate=1000&M=1.01e-3&m=1e-3&I=1e-9&Ip=1e-9&l=1.01e-3&r=1.01e-3', 'ok'],
  ['?preset=hobby', 'ok'], ['?preset=hobby&control_rate=200&feedback=kalman&pitch0=10', 'ok'], ['?preset=hobby&plant=reaction', 'ok'],
  ['?preset=hobby&plant=reaction&theta_tilde=100&control_rate=200&feedback=complementary', 'ok'], ['?preset=hobby&M=2', 'ok'],
  ['?feedback=noisy&control_rate=10&noise_pitch=45&noise_rate=1000&noise_speed=10&noise_x=10', 'ok'],
  // the motors: the name, the supply's range, a sampled loop, a robot whose I holds the rotors
  ['?motor=magic', 'field'], ['?motor=', 'field'], ['?motor=<b>', 'field'], ['?supply_voltage=0', 'field'], ['?supply_voltage=-1', 'field'],
  ['?supply_voltage=1e5', 'field'], ['?supply_voltage=abc', 'field'], ['?supply_voltage=', 'field'],
  ['?motor=pololu_37d_30', 'fallback'], ['?preset=hobby&motor=pololu_37d_30', 'fallback'],
  ['?I=1e-3&motor=pololu_37d_30&control_rate=200', 'fallback'],
  ['?motor=pololu_37d_30&control_rate=200', 'ok'], ['?supply_voltage=7.4', 'ok'],
  ['?preset=hobby&motor=pololu_37d_30&control_rate=200&feedback=kalman&pitch0=10', 'ok'],
  ['?preset=hobby&motor=pololu_37d_30&control_rate=200&supply_voltage=7.4&delay=2&feedback=noisy', 'ok'],
  ['?preset=hobby&motor=pololu_37d_30&control_rate=10&plant=reaction&theta_tilde=100&feedback=complementary', 'ok'],
  ['?preset=hobby&motor=pololu_37d_30&control_rate=1000&supply_voltage=1e4&pitch0=89', 'ok'],
  ['?preset=hobby&motor=pololu_37d_30&control_rate=100&supply_voltage=1e-300&feedback=kalman', 'ok'],
];

const INTERNAL = /library refused|undefined|null|NaN|Infinity|\[object|Error|stabilising LQR gain for these weights \(is/;

function finiteNumbers(obj, path = 'scenario') {
  if (typeof obj === 'number') {
    assert.ok(Number.isFinite(obj), `${path} = ${obj}`);
  } else if (Array.isArray(obj)) {
    obj.forEach((v, i) => finiteNumbers(v, `${path}[${i}]`));
  } else if (obj && typeof obj === 'object') {
    for (const [k, v] of Object.entries(obj)) finiteNumbers(v, `${path}.${k}`);
  }
}

test('the corpus has cases of every kind', () => {
  for (const kind of ['field', 'fallback', 'ok']) assert.ok(CORPUS.filter(([, k]) => k === kind).length >= 3, kind);
});

for (const [query, kind] of CORPUS) {
  test(`link ${query}: ${kind}`, () => {
    const { built, warnings } = resolveLink(query, trySim);
    assert.ok(built.ok, `the page runs a usable scenario: ${JSON.stringify(built.errors)}`);
    finiteNumbers({ params: built.scenario.params, derived: built.scenario.derived, lfb: built.scenario.lfb, K: built.scenario.lqr.K });
    const banner = warnings.join(' · ');
    if (kind === 'ok') {
      assert.equal(banner, '', 'accepted without a message');
      return;
    }
    assert.equal(warnings.length >= 1, true, 'a message is shown');
    assert.doesNotMatch(banner.replace(/"[^"]*"/g, '""'), INTERNAL, banner);
    assert.ok(!banner.includes('\n'), 'one line');
    if (kind === 'fallback') {
      assert.match(banner, /the linked settings are not usable \(.+\); the defaults are shown/);
    } else {
      const names = [...new URLSearchParams(query).keys()];
      assert.ok(names.some((n) => banner.includes(n)), `the message names the parameter: ${banner}`);
      const known = names.filter((n) => n in FIELDS && FIELDS[n].type === 'number');
      if (known.length && !/unknown/.test(banner)) assert.match(banner, /[[(].*, .*[\])]/, `the message gives the range: ${banner}`);
    }
  });
}
