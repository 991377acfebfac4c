// The page in a real headless Chromium: recovery from 30 degrees in the time the Python library
// says, a push and its recovery, a refused invalid mass, a linked scenario, the plant switch
// (the reaction plant's recovery in the library's time, a small robot's switch), a screenshot.
import { after, before, describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import { ARTIFACTS, launch, librarySettleTimes, skipReason, startServer } from './harness.js';
import { buildScenario, SAMPLE_STEPS, DT } from '../../src/js/scenario.js';
import { defaults, parseQuery } from '../../src/js/spec.js';
import { Simulation } from '../../src/js/sim.js';
import { loadEngine } from '../unit/engine.js';
import { BROWSER_VS_NODE } from '../unit/tolerances.js';

const reason = skipReason();
if (reason) {
  console.log(`end-to-end tests skipped: ${reason}`);
  test(`end-to-end tests (skipped: ${reason})`, { skip: reason }, () => {});
}

/** One recorded sample: the page and the library agree on the settle time to within it. */
const SAMPLE_S = SAMPLE_STEPS * DT;

describe('the page in headless Chromium', { skip: Boolean(reason) }, () => {
  let server;
  let browser;

  before(async () => {
    server = await startServer();
    browser = await launch();
    mkdirSync(ARTIFACTS, { recursive: true });
  });

  after(async () => {
    await browser?.close();
    server?.stop();
  });

  async function open(query) {
    const page = await browser.context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    await page.goto(`${server.url}${query}`);
    await page.waitForSelector('body[data-ready="1"]', { timeout: 15000 });
    page.errors = errors;
    return page;
  }

  /** The library's recovery times of a page scenario (settle_time.py, twr.simulate on the
   * numpy engine), with the scenario's plant, timing and any extra keys. */
  function librarySettle(scenario, tFinal, extra = {}) {
    const expected = librarySettleTimes({
      params: scenario.params, lfb: scenario.lfb.gains, plant: scenario.plant,
      lqr: { q: scenario.lqr.q, r: scenario.lqr.r }, x0: scenario.x0, t_final: tFinal,
      dt: scenario.dt, record_every: scenario.chunkSteps, band_deg: 1, ...extra,
    });
    assert.ok(expected.lfb > 0 && expected.lqr > 0, `library settle times ${JSON.stringify(expected)}`);
    return expected;
  }

  /** Play the page past both recovery times; each robot must be running and back within 1
   * degree at the library's time, to one sample. Returns the page's runs. */
  async function settlesAsLibrary(page, expected) {
    const until = Math.max(expected.lfb, expected.lqr) + 0.5;
    await page.waitForFunction((t) => window.twrPage.time > t, until, { timeout: 60000 });
    const runs = await page.evaluate(() => window.twrPage.runs());
    for (const run of runs) {
      assert.equal(run.running, true, `${run.name} still running`);
      assert.ok(Math.abs(run.settleTime - expected[run.name]) <= SAMPLE_S + 1e-9,
        `${run.name}: back within 1 degree at ${run.settleTime} s on the page, ${expected[run.name]} s in the library`);
    }
    return runs;
  }

  test('from 30 degrees both robots are back within 1 degree when the library says', async () => {
    // theta_tilde 70: the designed gains of the default tilt (86 degrees) need 33 s, and the
    // library's reference run of that length would take most of the suite's minute
    const { scenario } = buildScenario({ ...defaults(), theta_tilde: 70 });
    const expected = librarySettle(scenario, 15);
    const page = await open('?theta_tilde=70&play_speed=8');
    const runs = await settlesAsLibrary(page, expected);
    for (const run of runs) {
      const shown = await page.textContent(`.robot.${run.name} .m-settle`);
      assert.equal(shown, `${run.settleTime.toFixed(2)} s`);
    }
    assert.equal(runs.find((r) => r.name === 'lfb').status, 'certified');
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  test('a push tilts both robots and they recover', async () => {
    // theta_tilde 70: the designed gains of the default tilt (86 degrees) let a 10 N s push fell the LFB
    const page = await open('?pitch0=0&theta_tilde=70&play_speed=4');
    await page.waitForFunction(() => window.twrPage.time > 0.3);
    await page.click('#push-fwd');
    const pushedAt = await page.evaluate(() => window.twrPage.time);
    await page.waitForFunction((t) => window.twrPage.time > t, pushedAt + 9, { timeout: 60000 });
    const runs = await page.evaluate(() => window.twrPage.runs());
    for (const run of runs) {
      assert.equal(run.running, true, `${run.name} did not fall`);
      assert.ok(run.peakTheta > (1.5 * Math.PI) / 180, `${run.name} tilted by ${(run.peakTheta * 180) / Math.PI} deg`);
      assert.ok(run.settleTime !== null && run.settleTime > pushedAt, `${run.name} recovered after the push (${run.settleTime})`);
    }
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  test('an invalid mass is refused next to the field with the allowed range', async () => {
    const page = await open('');
    const before = page.url();
    await page.fill('#f-M', '-5');
    await page.press('#f-M', 'Tab');
    const error = await page.textContent('#e-M');
    assert.match(error, /M must be in \(0.001, 10000\] kg; got -5/);
    assert.equal(await page.getAttribute('#f-M', 'aria-invalid'), 'true');
    await page.waitForTimeout(500);
    assert.equal(page.url(), before, 'the URL keeps the last valid state');
    const t0 = await page.evaluate(() => window.twrPage.time);
    await page.waitForFunction((t) => window.twrPage.time > t + 0.2, t0);
    const text = await page.textContent('body');
    assert.doesNotMatch(text, /NaN|Infinity|undefined/);
    // a valid value is taken and goes into the URL
    await page.fill('#f-M', '30');
    await page.press('#f-M', 'Tab');
    await page.waitForFunction(() => location.search.includes('M=30'));
    assert.equal(await page.textContent('#e-M'), '');
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  test('a link reproduces a scenario: 85 degrees, LFB certified and upright, LQR fallen', async () => {
    const page = await open('?pitch0=85&theta_tilde=86&play_speed=4');
    assert.equal(await page.inputValue('#f-pitch0'), '85');
    assert.equal(await page.inputValue('#f-theta_tilde'), '86');
    await page.waitForFunction(() => window.twrPage.time > 3, null, { timeout: 60000 });
    const runs = await page.evaluate(() => window.twrPage.runs());
    const lfb = runs.find((r) => r.name === 'lfb');
    const lqr = runs.find((r) => r.name === 'lqr');
    assert.equal(lfb.status, 'certified');
    assert.equal(lqr.status, 'fallen');
    assert.equal(await page.getAttribute('.robot.lqr .badge', 'data-status'), 'fallen');
    await page.screenshot({ path: path.join(ARTIFACTS, 'web-85deg.png') });
    await page.close();
  });

  test('gains that blow the model up (issue: the tab hung) stop the run with a status, the page stays live', async () => {
    const page = await open('?control_rate=10&kd=1e6&kw=1e6&kv=1e6&play_speed=8');
    await page.waitForFunction(() => window.twrPage.time > 4, null, { timeout: 30000 });
    const runs = await page.evaluate(() => window.twrPage.runs());
    const lfb = runs.find((r) => r.name === 'lfb');
    assert.equal(lfb.running, false, 'the LFB run has stopped');
    assert.ok(['fallen', 'out-of-range'].includes(lfb.status), lfb.status);
    assert.equal(await page.getAttribute('.robot.lfb .badge', 'data-status'), lfb.status);
    const t0 = await page.evaluate(() => window.twrPage.time);
    await page.waitForFunction((t) => window.twrPage.time > t + 1, t0, { timeout: 10000 });
    // the frame rate of the last full second after the blow-up: the page still draws
    await page.waitForFunction(() => window.twrPage.fps > 10, null, { timeout: 10000 });
    assert.doesNotMatch(await page.textContent('body'), /NaN|Infinity|undefined/);
    await page.screenshot({ path: path.join(ARTIFACTS, 'web-blowup.png') });
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  test('a link the page cannot use falls back to the defaults with the banner', async () => {
    const page = await open('?kv=1e-320&pitch0=12');
    const banner = await page.textContent('#warnings');
    assert.match(banner, /the linked settings are not usable \(the designed kd = ∞ is outside \(0, 1e6\]/);
    assert.match(banner, /the defaults are shown/);
    assert.doesNotMatch(banner, /library refused|NaN|Infinity|undefined/);
    assert.equal(await page.inputValue('#f-pitch0'), '30', 'the defaults are shown');
    await page.waitForFunction(() => window.twrPage.time > 0.3);
    assert.doesNotMatch(await page.textContent('body'), /NaN|Infinity|undefined/);
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  test('the plant switch: a reaction-plant link runs the re-derived law, certified from 85 degrees, back within 1 degree when the library says', async () => {
    const { scenario } = buildScenario({ ...defaults('reaction'), pitch0: 85 });
    const expected = librarySettle(scenario, 8);
    const page = await open('?plant=reaction&pitch0=85&play_speed=8');
    assert.equal(await page.inputValue('#f-plant'), 'reaction');
    assert.equal(await page.inputValue('#f-theta_tilde'), '89', "the reaction plant's default tilt");
    assert.match(await page.textContent('#h-plant'), /the body feels −T, as on a real robot/);
    assert.match(await page.textContent('#d-lfb'), /re-derived for the reaction plant/);
    assert.match(await page.textContent('#d-lqr'), /designed on the reaction plant/);
    assert.equal(await page.getAttribute('.robot.lfb .badge', 'data-status'), 'certified');
    await settlesAsLibrary(page, expected);
    await page.screenshot({ path: path.join(ARTIFACTS, 'web-reaction.png') });
    // switching back to the paper plant takes its default tilt and leaves the URL empty of both
    await page.selectOption('#f-plant', 'paper');
    await page.waitForFunction(() => !location.search.includes('plant='));
    assert.equal(await page.inputValue('#f-theta_tilde'), '70');
    assert.doesNotMatch(await page.evaluate(() => location.search), /theta_tilde/);
    // a tilt the reaction plant refuses is shown next to the field, the running scenario kept
    await page.selectOption('#f-plant', 'reaction');
    await page.waitForFunction(() => location.search.includes('plant=reaction'));
    await page.fill('#f-theta_tilde', '2.1');
    await page.press('#f-theta_tilde', 'Tab');
    await page.waitForFunction(() => document.querySelector('#e-theta_tilde').textContent !== '');
    assert.match(await page.textContent('#e-theta_tilde'), /on the reaction plant for this robot must be in \(2\.131, 179\.9\] °/);
    assert.equal((await page.evaluate(() => window.twrPage.values)).theta_tilde, 89);
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  test('a small robot switches to the reaction plant at the default tilt (its k1 below 1)', async () => {
    const page = await open('?M=1.2&m=0.3&I=0.002&Ip=0.01&l=0.08&r=0.04');
    await page.selectOption('#f-plant', 'reaction');
    await page.waitForFunction(() => location.search.includes('plant=reaction'));
    const values = await page.evaluate(() => window.twrPage.values);
    assert.equal(values.plant, 'reaction');
    assert.equal(values.theta_tilde, 89);
    assert.equal(await page.textContent('#e-theta_tilde'), '');
    await page.waitForFunction(() => window.twrPage.time > 0.5);
    assert.doesNotMatch(await page.textContent('body'), /NaN|Infinity|undefined/);
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  // The feedback path in the browser: the run the page plays is the run of its loop in node
  // (unit-tested against the library's numpy engine on the library's own noise numbers), to
  // the rounding of Math.sin & co. (BROWSER_VS_NODE), at the time the page has reached.
  for (const [what, query, text, shot] of [
    ['a noisy, delayed run', '?pitch0=10&control_rate=100&feedback=noisy&delay=2&seed=3&play_speed=4', /white noise drawn at each control instant \(seed 3\), its torque applied 2 control periods later/, 'web-feedback-noisy.png'],
    ['a Kalman run', '?pitch0=10&control_rate=200&feedback=kalman&seed=5&play_speed=4', /steady-state Kalman filter on the paper plant's linearisation .* MPU-6050-class IMU/, 'web-feedback-kalman.png'],
    // the scenario link of the motors: the hobby robot through them, the Kalman filter, 10 deg
    ['the hobby robot through its motors with the Kalman filter', '?preset=hobby&motor=pololu_37d_30&control_rate=200&feedback=kalman&pitch0=10&play_speed=4', /steady-state Kalman filter on the paper plant's linearisation .* MPU-6050-class IMU/, 'web-motor-kalman.png'],
  ]) {
    test(`${what} plays in the browser, as the page's loop in node`, async () => {
      const page = await open(query);
      assert.equal(await page.inputValue('#f-feedback'), new URLSearchParams(query).get('feedback'));
      assert.match(await page.textContent('#d-sensing'), text);
      await page.waitForFunction(() => window.twrPage.time > 5, null, { timeout: 60000 });
      const shown = await page.evaluate(() => ({ time: window.twrPage.time, runs: window.twrPage.runs() }));
      const { scenario } = buildScenario(parseQuery(query).values);
      const sim = new Simulation(await loadEngine(), scenario);
      sim.advanceTo(shown.time);
      assert.ok(Math.abs(sim.time - shown.time) < 1e-12, `node reached ${sim.time} s, the page ${shown.time} s`);
      for (const run of shown.runs) {
        const mine = sim.runs.find((r) => r.name === run.name);
        assert.equal(run.running, true, `${run.name} balances`);
        assert.ok(Math.abs(run.theta - mine.state[2]) <= BROWSER_VS_NODE * Math.max(1, Math.abs(mine.state[2])), `${run.name}: pitch on the page ${run.theta}, in node ${mine.state[2]}`);
        assert.equal(run.settleTime, mine.settleTime, `${run.name}: back within 1 degree at the same sample`);
        assert.ok(Math.abs(run.theta) < (3 * Math.PI) / 180, `${run.name} near the upright (${(run.theta * 180) / Math.PI} deg)`);
      }
      assert.doesNotMatch(await page.textContent('body'), /NaN|Infinity|undefined/);
      if (query.includes('motor=')) assert.match(await page.textContent('#d-act'), /voltage held 5 ms between updates; two motors through 30:1 gears at 12 V: stall 2\.75 N m/);
      await page.screenshot({ path: path.join(ARTIFACTS, shot) });
      assert.deepEqual(page.errors, []);
      await page.close();
    });
  }

  test('the hobby robot through its motors on the exact state: back within 1 degree when twr.simulate says', async () => {
    const query = '?preset=hobby&motor=pololu_37d_30&control_rate=200&pitch0=10&play_speed=8';
    const { scenario } = buildScenario(parseQuery(query).values);
    const expected = librarySettle(scenario, 8, { control_period: scenario.holdSteps * scenario.dt, motor: scenario.motor });
    const page = await open(query);
    assert.equal(await page.inputValue('#f-motor'), 'pololu_37d_30');
    assert.match(await page.textContent('#h-motor'), /37D Metal Gearmotors datasheet Rev 1\.2/);
    assert.equal(await page.isDisabled('#f-supply_voltage'), false);
    await settlesAsLibrary(page, expected);
    // no motor: the supply field is off
    await page.selectOption('#f-motor', 'none');
    await page.waitForFunction(() => !location.search.includes('motor='));
    assert.equal(await page.isDisabled('#f-supply_voltage'), true);
    assert.deepEqual(page.errors, []);
    await page.close();
  });

  test('screenshot of the default scenario (test artefact)', async () => {
    const page = await open('?play_speed=2');
    await page.waitForFunction(() => window.twrPage.time > 4, null, { timeout: 60000 });
    const perf = await page.evaluate(() => ({ fps: window.twrPage.fps, steps: window.twrPage.stepsPerFrame }));
    console.log(`frame rate ${perf.fps.toFixed(1)} fps, ${perf.steps.toFixed(1)} physics steps per frame per robot at 2x`);
    assert.ok(perf.fps > 20, `frame rate ${perf.fps}`);
    const file = path.join(ARTIFACTS, 'web-page.png');
    await page.screenshot({ path: file, fullPage: true });
    console.log(`screenshot: ${path.relative(process.cwd(), file)}`);
    await page.close();
  });
});
