// The page: settings form, URL state, the animation loop and the status of each robot.

import { FIELDS, PLANT_THETA_TILDE, PRESETS, ROBOT_FIELDS, PLAY_SPEEDS, formatValue, rangeText, thetaTildeRange, thetaTildeRangeText, toQuery, validateField } from './spec.js';
import { buildScenario, resolveLink } from './scenario.js';
import { createEngine, SIM } from './engine.js';
import { NUMERICAL, OUT_OF_RANGE, Simulation } from './sim.js';
import { derived } from './model.js';
import { groups as reactionGroups } from './reaction.js';
import { COMPLEMENTARY, INSTRUMENTS, KALMAN } from './feedback.js';
import { backEmfPerWheelSpeed, wheelTorquePerAmp } from './motor.js';
import { drawPhase, drawPlots, drawRobot, NAMES } from './draw.js';

const DEG = 180 / Math.PI;
/** Settings that change the running simulation without restarting it. */
const LIVE = new Set(['speed_ref', 'push', 'play_speed', 'paused']);
/** Longest stretch of real time one frame may simulate (a tab in the background, a slow
 * machine): beyond it the simulation runs slower than real time instead of stalling. */
const MAX_FRAME_S = 0.1;
/** Width of the time plots, s. */
const PLOT_WINDOW_S = 10;

const GROUPS = [
  { id: 'start', title: 'Start and drive', fields: ['ctrl', 'pitch0', 'pitch_rate0', 'speed_ref', 'push'] },
  { id: 'robot', title: 'Robot', fields: ['preset', 'plant', ...ROBOT_FIELDS] },
  { id: 'lfb', title: 'LFB gains', fields: ['theta_tilde', 'k1', 'kv', 'kd', 'kw'] },
  { id: 'lqr', title: 'LQR weights', fields: ['q_speed', 'q_pitch', 'q_rate', 'lqr_r'] },
  { id: 'act', title: 'Actuator and sampling', fields: ['torque_limit', 'control_rate', 'motor', 'supply_voltage'] },
  { id: 'sensing', title: 'Feedback', fields: ['feedback', 'noise_x', 'noise_speed', 'noise_pitch', 'noise_rate', 'delay', 'seed'] },
];

/** The noise fields, used by the noisy state only. */
const NOISE_FIELDS = ['noise_x', 'noise_speed', 'noise_pitch', 'noise_rate'];

const CHOICE_TEXT = {
  ctrl: { both: 'LFB and LQR', lfb: 'LFB only', lqr: 'LQR only' },
  preset: { paper: 'paper (Table I)', hobby: 'hobby (1.3 kg, 90 mm wheels)', custom: 'custom' },
  plant: { paper: 'paper (eqs. 1-2 as printed)', reaction: 'reaction (the body feels −T)' },
  feedback: { exact: 'exact state', noisy: 'noisy state + delay', complementary: 'instruments + complementary', kalman: 'instruments + Kalman' },
  motor: { none: 'none (torque straight to the wheels)', pololu_37d_30: 'Pololu 37D 30:1 (hobby robot)' },
  control_rate: { cont: 'continuous', 1000: '1000 Hz', 500: '500 Hz', 200: '200 Hz', 100: '100 Hz', 50: '50 Hz', 20: '20 Hz', 10: '10 Hz' },
};

const $ = (sel) => document.querySelector(sel);

const page = {
  values: null,
  scenario: null,
  sim: null,
  engine: null,
  target: 0,
  last: null,
  ranges: {},
  cards: [],
  frames: 0,
  stepsThisSecond: 0,
  fps: 0,
  stepsPerFrame: 0,
  perfSince: 0,
  pendingApply: null,
  // settings refused together (a plant whose default tilt this robot does not allow, groups
  // that overflow): kept, so that the next typed value can complete them
  draft: null,
};

function fieldLabel(name) {
  const f = FIELDS[name];
  return f.unit ? `${f.label} <span class="unit">${f.unit}</span>` : f.label;
}

function buildForm() {
  const form = $('#settings');
  form.innerHTML = '';
  for (const g of GROUPS) {
    const fs = document.createElement('fieldset');
    fs.id = `g-${g.id}`;
    fs.innerHTML = `<legend>${g.title}</legend>`;
    for (const name of g.fields) {
      const f = FIELDS[name];
      const row = document.createElement('div');
      row.className = 'field';
      const id = `f-${name}`;
      let control;
      if (f.type === 'choice') {
        const opts = f.choices.map((c) => `<option value="${c}">${CHOICE_TEXT[name]?.[c] ?? c}</option>`).join('');
        control = `<select id="${id}" name="${name}">${opts}</select>`;
      } else {
        control = `<input id="${id}" name="${name}" type="text" inputmode="decimal" spellcheck="false" aria-describedby="e-${name} h-${name}">`;
      }
      const hint = f.type === 'number'
        ? `<small class="hint" id="h-${name}">${f.doc}; ${rangeText(name)}${f.optional ? ', or empty' : ''}</small>`
        : f.doc ? `<small class="hint" id="h-${name}">${f.doc}</small>` : '';
      row.innerHTML = `<label for="${id}" title="${f.doc ?? ''}">${fieldLabel(name)}</label>${control}${hint}<div class="error" id="e-${name}" role="alert"></div>`;
      fs.appendChild(row);
    }
    const extra = document.createElement('div');
    extra.className = 'derived';
    extra.id = `d-${g.id}`;
    fs.appendChild(extra);
    const err = document.createElement('div');
    err.className = 'group-error';
    err.id = `ge-${g.id}`;
    err.setAttribute('role', 'alert');
    fs.appendChild(err);
    form.appendChild(fs);
  }
  const ps = $('#play_speed');
  ps.innerHTML = PLAY_SPEEDS.map((s) => `<option value="${s}">${s}×</option>`).join('');
  form.addEventListener('input', onInput);
  form.addEventListener('change', onInput);
  form.addEventListener('submit', (e) => e.preventDefault());
  ps.addEventListener('change', () => setValue('play_speed', ps.value));
}

function fillForm() {
  for (const name of Object.keys(FIELDS)) {
    const el = document.getElementById(`f-${name}`);
    if (!el) continue;
    el.value = formatValue(name, page.values[name]);
    el.removeAttribute('aria-invalid');
    document.getElementById(`e-${name}`).textContent = '';
  }
  $('#play_speed').value = page.values.play_speed;
  updatePlaceholders();
}

function updatePlaceholders() {
  const sc = page.scenario;
  if (!sc) return;
  const g = sc.lfb;
  $('#f-kd').placeholder = `designed: ${g.designed.kd.toPrecision(4)}`;
  $('#f-kw').placeholder = `designed: ${g.designed.kw.toPrecision(4)}`;
  $('#f-k1').placeholder = `from θ̃: ${g.gains.k1.toPrecision(5)}`;
  $('#f-torque_limit').placeholder = 'none';
  ['q_speed', 'q_pitch', 'q_rate'].forEach((name, i) => {
    $(`#f-${name}`).placeholder = `robot's default: ${sc.lqr.q[i].toPrecision(4)}`;
  });
  $('#f-lqr_r').placeholder = `robot's default: ${sc.lqr.r.toPrecision(4)}`;
  const tt = $('#f-theta_tilde');
  tt.disabled = page.values.k1 !== null;
  if (page.values.k1 !== null) tt.value = (g.singularity * DEG).toFixed(2);
  // the range of theta_tilde is the plant's (on the reaction plant the robot's)
  const range = thetaTildeRange(page.values.plant, sc.params);
  if (range) $('#h-theta_tilde').textContent = `${FIELDS.theta_tilde.doc}; ${thetaTildeRangeText(range)} on the ${page.values.plant} plant`;
}

function onInput(ev) {
  const el = ev.target;
  const name = el.name;
  if (!(name in FIELDS)) return;
  const res = validateField(name, el.value);
  const err = document.getElementById(`e-${name}`);
  if (!res.ok) {
    el.setAttribute('aria-invalid', 'true');
    err.textContent = res.error;
    return;
  }
  el.removeAttribute('aria-invalid');
  err.textContent = '';
  if (res.value === page.values[name] && ev.type === 'input') return;
  if (ev.type === 'input' && el.tagName === 'INPUT') {
    clearTimeout(page.pendingApply);
    page.pendingApply = setTimeout(() => setValue(name, res.value), 300);
  } else {
    clearTimeout(page.pendingApply);
    setValue(name, res.value);
  }
}

function setValue(name, value) {
  const base = LIVE.has(name) ? page.values : (page.draft ?? page.values);
  const next = { ...base, [name]: value };
  if (name === 'preset' && Object.hasOwn(PRESETS, value)) Object.assign(next, PRESETS[value]);
  if (ROBOT_FIELDS.includes(name)) next.preset = 'custom';
  if (name === 'theta_tilde') next.k1 = null;
  // each plant's LFB design has its own default tilt (the library's)
  if (name === 'plant') next.theta_tilde = PLANT_THETA_TILDE[value];
  apply(next, name);
}

/** Fields whose message came from the scenario (derived values), cleared on the next build. */
let scenarioFieldErrors = [];

function showGroupErrors(errors) {
  for (const g of GROUPS) $(`#ge-${g.id}`).textContent = errors[g.id] ?? '';
  for (const name of scenarioFieldErrors) document.getElementById(`e-${name}`).textContent = '';
  scenarioFieldErrors = Object.keys(errors).filter((k) => k in FIELDS);
  for (const name of scenarioFieldErrors) document.getElementById(`e-${name}`).textContent = errors[name];
}

/** Take new settings: live ones change the running simulation, the others restart it. */
function apply(next, changed) {
  if (LIVE.has(changed)) {
    page.values = next;
    if (changed === 'speed_ref') page.sim.setSpeedRef(next.speed_ref);
    if (changed === 'push') page.scenario.push = next.push;
    if (changed === 'paused') updatePlayButton();
    $('#play_speed').value = next.play_speed;
    writeUrl();
    return;
  }
  const built = buildScenario(next);
  showGroupErrors(built.errors);
  if (!built.ok) {
    page.draft = next;
    // the tilt a refused plant switch asked for is shown with its message
    if (changed === 'plant') $('#f-theta_tilde').value = formatValue('theta_tilde', next.theta_tilde);
    return;
  }
  page.draft = null;
  const previous = page.scenario;
  try {
    startScenario(built.scenario);
  } catch (err) {
    // the library refused what the page let through: keep the running scenario, say why
    $(`#ge-${GROUPS.find((g) => g.fields.includes(changed))?.id ?? 'start'}`).textContent = `not applied: ${err.message}`;
    startScenario(previous);
    return;
  }
  page.values = next;
  if (['preset', 'plant', 'k1', 'theta_tilde'].includes(changed) || ROBOT_FIELDS.includes(changed)) fillFormKeepFocus();
  writeUrl();
}

function fillFormKeepFocus() {
  const active = document.activeElement;
  for (const name of ['preset', 'plant', 'theta_tilde', ...ROBOT_FIELDS]) {
    const el = document.getElementById(`f-${name}`);
    if (el !== active) el.value = formatValue(name, page.values[name]);
  }
  updatePlaceholders();
}

function writeUrl() {
  const q = toQuery(page.values);
  history.replaceState(null, '', q ? `?${q}` : location.pathname);
}

function startScenario(scenario) {
  page.scenario = scenario;
  page.sim = new Simulation(page.engine, scenario);
  page.target = 0;
  page.ranges = {};
  buildCards();
  updateDerived();
  updatePlaceholders();
}

function updateDerived() {
  const sc = page.scenario;
  const d = derived(sc.params);
  const onReaction = sc.plant === 'reaction';
  const rho = onReaction ? `, ρ = r/l = ${reactionGroups(sc.params).rho.toPrecision(3)}` : '';
  $('#d-robot').innerHTML = `a = ${d.a.toPrecision(3)}, δ = ${d.delta.toPrecision(3)}, b = ${d.b.toPrecision(3)}${rho};
    √(l/g) = ${(d.timeScale * 1e3).toPrecision(3)} ms, Mgr = ${d.torqueScale.toPrecision(3)} N m`;
  const g = sc.lfb.gains;
  const rate = sc.lfb.rateBound;
  const law = onReaction
    ? `the law re-derived for the reaction plant (docs/reaction-plant.md): singular at ${(sc.lfb.singularity * DEG).toFixed(2)}°, certified tilt ${(sc.lfb.thetaTilde * DEG).toFixed(2)}° (at most 90°)`
    : `θ̃ = ${(sc.lfb.singularity * DEG).toFixed(2)}° (certified tilt ${(sc.lfb.thetaTilde * DEG).toFixed(3)}°, where the guard stops the law)`;
  $('#d-lfb').innerHTML = `k1 = ${g.k1.toPrecision(5)}, kd = ${g.kd.toPrecision(4)}, kv = ${g.kv}, kw = ${g.kw.toPrecision(4)};
    ${law}, Ω1: V1 &lt; ${sc.lfb.omega1Level.toPrecision(4)};
    no LFB gains with this θ̃ decay faster than ${rate.toPrecision(3)} s⁻¹`;
  const K = sc.lqr.K;
  const slow = Math.max(...sc.lqr.eig.map((e) => e.re));
  $('#d-lqr').innerHTML = `K = [${K.map((k) => k.toPrecision(4)).join(', ')}] on (ẋ − ẋref, θ, θ̇), designed on the ${sc.plant} plant's linearisation;
    slowest pole ${slow.toPrecision(3)} s⁻¹`;
  $('#d-sensing').textContent = feedbackText(sc);
  for (const name of [...NOISE_FIELDS, 'delay', 'seed']) {
    const used = name === 'delay' ? true : name === 'seed' ? sc.feedback.mode !== 'exact' : sc.feedback.mode === 'noisy';
    document.getElementById(`f-${name}`).disabled = !used;
  }
  const held = sc.holdSteps ? `torque held ${sc.holdSteps} ms between updates` : 'law evaluated at every RK4 stage (1 ms step)';
  $('#d-act').textContent = sc.motor ? `${held.replace('torque', 'voltage')}; ${motorText(sc.motor)}` : held;
  document.getElementById('f-supply_voltage').disabled = !sc.motor;
}

/** The motors in a line: what they can give at the wheels at this supply. */
function motorText(m) {
  const stall = wheelTorquePerAmp(m) * Math.min(m.supply_voltage / m.resistance, m.current_limit);
  const free = m.supply_voltage / backEmfPerWheelSpeed(m);
  return `two motors through ${m.gear_ratio}:1 gears at ${m.supply_voltage} V: stall ${stall.toPrecision(3)} N m at the wheels (current limit ${m.current_limit} A), no-load ${free.toPrecision(3)} rad/s at the wheel; the plots show the motors' torque`;
}

/** What the law sees, in a line: the feedback path and where its numbers come from. */
function feedbackText(sc) {
  const fb = sc.feedback;
  const late = fb.delay ? `, its torque applied ${fb.delay} control period${fb.delay > 1 ? 's' : ''} later (zero torque before)` : '';
  if (fb.mode === 'exact') return fb.delay || fb.motor ? `the law sees the true state${late}` : 'the law sees the true state (the library\'s rollout)';
  if (fb.mode === 'noisy') return `the law sees the true state plus white noise drawn at each control instant (seed ${fb.seed})${late}, as twr simulate --noise --delay`;
  const filter = fb.mode === 'kalman'
    ? `the steady-state Kalman filter on the ${sc.plant} plant's linearisation (torque noise ${KALMAN.torque_std} N m)`
    : `the complementary filter (time constant ${COMPLEMENTARY.time_constant} s, gyro-bias integral${COMPLEMENTARY.compensate ? ', the body\'s acceleration taken out' : ''})`;
  const imu = `an MPU-6050-class IMU ${INSTRUMENTS.accelerometer.height} m above the axle and ${INSTRUMENTS.encoder.counts_per_rev}-count encoders`;
  return `the law sees ${filter} reading ${imu} (seed ${fb.seed})${late}, as twr simulate --sensors mpu6050 --estimator ${fb.mode}`;
}

function buildCards() {
  const box = $('#robots');
  box.innerHTML = '';
  page.cards = page.sim.runs.map((run) => {
    const el = document.createElement('article');
    el.className = `robot ${run.name}`;
    el.dataset.robot = run.name;
    const what = run.name === 'lfb' ? 'Lyapunov-function-based' : 'linear quadratic regulator';
    const onPlant = page.scenario.plant === 'reaction' ? ', reaction plant' : '';
    el.innerHTML = `<header><h2>${NAMES[run.name]} <small>${what}${onPlant}</small></h2>
      <span class="badge" data-status="">…</span><span class="chip" data-on="0">torque saturated</span></header>
      <canvas></canvas>
      <div class="metrics">
        <div>back within 1° at<b class="m-settle">–</b></div>
        <div>peak |torque|<b class="m-torque">–</b></div>
        <div>peak speed<b class="m-speed">–</b></div>
        <div class="m-extra-label">${run.name === 'lfb' ? 'V1 / K (certified &lt; 1)' : 'pitch now'}<b class="m-extra">–</b></div>
      </div>`;
    box.appendChild(el);
    return {
      run, el, canvas: el.querySelector('canvas'), badge: el.querySelector('.badge'), chip: el.querySelector('.chip'),
      settle: el.querySelector('.m-settle'), torque: el.querySelector('.m-torque'), speed: el.querySelector('.m-speed'),
      extra: el.querySelector('.m-extra'),
    };
  });
}

/** The indicator of a robot: fallen, singular, numerical failure, or for a running LFB
 * certified / not certified (LQR: no certificate). */
export function badgeOf(run) {
  if (run.status === SIM.FELL) return ['fallen', 'fallen'];
  if (run.status === SIM.SINGULAR) return ['singular', 'singular: γ = 0 at |θ| = θ̃'];
  if (run.status === SIM.NONFINITE) return ['nonfinite', 'numerical failure'];
  if (run.status === OUT_OF_RANGE) return ['out-of-range', 'stopped: left the physical range'];
  if (run.status === NUMERICAL) return ['numerical', 'not integrated: step too coarse for this loop'];
  if (run.name === 'lqr') return ['no-certificate', 'no certificate'];
  return run.certified ? ['certified', 'certified (in Ω1)'] : ['not-certified', 'not certified'];
}

function updateCards() {
  const sc = page.scenario;
  for (const c of page.cards) {
    const run = c.run;
    const [status, text] = badgeOf(run);
    if (c.badge.dataset.status !== status) {
      c.badge.dataset.status = status;
      c.badge.textContent = text;
      c.badge.title = run.message ?? ''; // what failed and what step it would need
    }
    c.chip.dataset.on = run.saturatedNow ? '1' : '0';
    const st = run.settleTime;
    c.settle.textContent = !run.running ? `${text} at ${run.endTime.toFixed(2)} s` : st === null ? 'not yet' : `${st.toFixed(2)} s`;
    c.settle.dataset.value = st === null || !run.running ? '' : String(st);
    c.torque.textContent = `${run.peakTorque.toPrecision(3)} N m`;
    c.speed.textContent = `${run.peakSpeed.toPrecision(3)} m/s`;
    if (run.name === 'lfb') {
      const ratio = run.V1 === null ? null : run.V1 / sc.lfb.omega1Level;
      c.extra.textContent = ratio === null || !Number.isFinite(ratio) ? '–' : ratio.toPrecision(3);
    } else if (run.state) {
      c.extra.textContent = `${(run.state[2] * DEG).toFixed(1)}°`;
    }
  }
}

function robotScale() {
  const c = page.cards[0]?.canvas;
  if (!c) return 100;
  const p = page.scenario.params;
  const hgt = c.clientHeight - 34 - 14;
  return Math.min((0.88 * hgt) / (2 * p.l + 2 * p.r), (0.3 * c.clientWidth) / (2 * p.l));
}

let pushFlash = null;

function draw() {
  const sc = page.scenario;
  const sim = page.sim;
  const scale = robotScale();
  for (const c of page.cards) {
    const run = c.run;
    const [status] = badgeOf(run);
    const torque = run.torque.length ? run.torque[run.torque.length - 1] : 0;
    const flash = pushFlash && sim.time - pushFlash.t < 0.4 ? { direction: pushFlash.direction, alpha: 1 - (sim.time - pushFlash.t) / 0.4 } : null;
    drawRobot(c.canvas, {
      name: run.name, state: run.state, params: sc.params,
      thetaTilde: run.name === 'lfb' ? sc.lfb.thetaTilde : null,
      torque: run.running ? torque : 0, torqueLimit: sc.torqueLimit,
      view: { scale, camX: run.state ? run.state[0] : 0 }, pushFlash: run.running ? flash : null, status,
    });
  }
  drawPlots($('#plots'), {
    runs: sim.runs, time: sim.time, window: PLOT_WINDOW_S, speedRef: sim.speedRef,
    torqueLimit: sc.torqueLimit, ranges: page.ranges, pushes: sim.pushes,
  });
  drawPhase($('#phase'), {
    runs: sim.runs, params: sc.params, lfb: sc.lfb, showRegion: sc.controllers.includes('lfb'),
    speedRef: sim.speedRef, ranges: page.ranges,
  });
  $('#clock').textContent = sim.time.toFixed(2);
}

function frame(now) {
  const paused = page.values.paused === '1';
  if (page.last !== null && !paused) {
    const real = Math.min((now - page.last) / 1000, MAX_FRAME_S);
    page.target += real * Number(page.values.play_speed);
    const before = page.sim.steps;
    page.sim.advanceTo(page.target);
    page.stepsThisSecond += page.sim.steps - before;
  }
  page.last = now;
  page.frames += 1;
  if (now - page.perfSince >= 1000) {
    const secs = (now - page.perfSince) / 1000;
    page.fps = page.frames / secs;
    page.stepsPerFrame = page.frames ? page.stepsThisSecond / page.frames : 0;
    $('#perf').textContent = `${page.fps.toFixed(0)} fps · ${page.stepsPerFrame.toFixed(1)} physics steps/frame per robot`;
    page.frames = 0;
    page.stepsThisSecond = 0;
    page.perfSince = now;
  }
  updateCards();
  draw();
  requestAnimationFrame(frame);
}

function updatePlayButton() {
  $('#play').textContent = page.values.paused === '1' ? '▶ Play' : 'Pause';
}

function push(direction) {
  page.sim.push(direction);
  pushFlash = { t: page.sim.time, direction };
}

function bindControls() {
  $('#play').addEventListener('click', () => setValue('paused', page.values.paused === '1' ? '0' : '1'));
  $('#reset').addEventListener('click', () => startScenario(page.scenario));
  $('#push-fwd').addEventListener('click', () => push(+1));
  $('#push-back').addEventListener('click', () => push(-1));
  document.addEventListener('keydown', (e) => {
    if (e.target.closest && e.target.closest('input, select, textarea')) return;
    if (e.key === ' ') { e.preventDefault(); $('#play').click(); }
    else if (e.key === 'r') startScenario(page.scenario);
    else if (e.key === 'ArrowRight') push(+1);
    else if (e.key === 'ArrowLeft') push(-1);
  });
}

async function main() {
  buildForm();
  const bytes = await (await fetch(new URL('../twr.wasm', import.meta.url))).arrayBuffer();
  page.engine = await createEngine(bytes);
  // A scenario the library refuses falls back to the defaults like any unusable link.
  const { values, built, warnings } = resolveLink(location.search, (sc) => new Simulation(page.engine, sc));
  page.values = values;
  if (warnings.length) {
    const w = $('#warnings');
    w.hidden = false;
    w.textContent = warnings.join(' · ');
  }
  startScenario(built.scenario);
  fillForm();
  updatePlayButton();
  bindControls();
  page.perfSince = performance.now();
  requestAnimationFrame(frame);
  // A small handle for the end-to-end tests and for the curious (read-only use).
  window.twrPage = {
    get time() { return page.sim.time; },
    get fps() { return page.fps; },
    get stepsPerFrame() { return page.stepsPerFrame; },
    get values() { return { ...page.values }; },
    runs() {
      return page.sim.runs.map((r) => ({
        name: r.name, status: badgeOf(r)[0], settleTime: r.settleTime, running: r.running,
        theta: r.state ? r.state[2] : null, peakTheta: Math.max(0, ...r.theta.map(Math.abs)),
        certified: r.certified, saturated: r.saturatedNow, peakTorque: r.peakTorque,
      }));
    },
  };
  document.body.dataset.ready = '1';
}

main().catch((err) => {
  const w = $('#warnings');
  w.hidden = false;
  w.textContent = `The page could not start: ${err.message}`;
  throw err;
});
