// Every setting of the page: its URL name, label, unit, allowed range and default, and the
// parsing and validation of a typed or linked value. The URL holds the whole state of the page
// (only the values that differ from the defaults), so a link reproduces a scenario. The names
// are documented in docs/web.md. The defaults that the library also has (the robot, the
// certified tilt, the LQR weights) come from it through generated.js.

import { DEFAULTS } from './generated.js';
import { thetaTildeRangeDeg } from './reaction.js';

/** The robot presets of the page (twr.params.PRESETS, `twr --preset`), SI units: Table I of
 * the paper, and the hobby-class robot of docs/hardware.md. */
export const PRESETS = {
  paper: { ...DEFAULTS.presets.paper },
  hobby: { ...DEFAULTS.presets.hobby },
};

/** Gravitational acceleration of every robot of the page, m/s^2 (the paper's value). */
export const GRAVITY = DEFAULTS.robot.g;

/** The robot fields with the ranges of twr.params.RobotParams.field_specs(): (low, high]. */
export const ROBOT_FIELDS = ['M', 'm', 'I', 'Ip', 'l', 'r'];

/** Control rates the page offers (Hz; 'cont' evaluates the law at every RK4 stage). Each
 * period is a whole number of 1 ms physics steps that divides or is a multiple of 10 ms. */
export const CONTROL_RATES = ['cont', '1000', '500', '200', '100', '50', '20', '10'];

/** The feedback paths of a sampled loop (feedback.js) and what each means. */
export const FEEDBACK_HELP =
  'exact: the law sees the true state (with the delay below, if any). noisy: the state plus white noise (the standard deviations below), ' +
  'its torque applied a delay later (twr simulate --noise --delay). complementary / Kalman: an MPU-6050-class IMU ' +
  '(gyro bias, bias walk and noise; accelerometer 0.1 m above the axle) and 1920-count encoders read through ' +
  'the library\'s filter (twr simulate --sensors mpu6050 --estimator). All but the exact state need a control rate other than continuous';

export const PLAY_SPEEDS = ['0.1', '0.25', '0.5', '1', '2', '4', '8'];

/** The motors of the page: none (the law's torque reaches the wheels) or a preset of
 * twr.hardware.motor.MOTOR_PRESETS (motor.js), and where their numbers come from. */
export const MOTORS = ['none', 'pololu_37d_30'];
export const MOTOR_HELP =
  'none: the wheels get the law\'s torque. pololu_37d_30: the hobby robot\'s two Pololu 37D 30:1 metal gearmotors ' +
  '(twr --preset hobby; Pololu, 37D Metal Gearmotors datasheet Rev 1.2: 330 rpm and 0.2 A free run, 14 kgf cm and 5.5 A stall at 12 V; ' +
  'the rotor inertia 2e-6 kg m² is an estimate; docs/hardware.md): the driver turns the torque request into a voltage clipped to the supply, ' +
  'the back-EMF and the 5.5 A current limit cap the torque (twr simulate --motor). Needs a control rate other than continuous';

/** The plants (twr.plants.PLANTS) and what each means, for the help text of the switch. */
export const PLANTS = ['paper', 'reaction'];
export const PLANT_HELP =
  'paper: eqs. 1-2 as printed; the body does not feel the wheel torque. ' +
  'reaction: the motor\'s stator is fixed to the body, so the body feels −T, as on a real robot';

/** The default certified tilt (degrees) of each plant's LFB design, from the library
 * (twr.design.DEFAULT_THETA_TILDE_DEG and DEFAULT_REACTION_THETA_TILDE_DEG). */
export const PLANT_THETA_TILDE = { paper: DEFAULTS.theta_tilde_deg, reaction: DEFAULTS.reaction_theta_tilde_deg };

/** The range of theta_tilde on the paper plant, degrees (k1 = 1/cos^2 theta_tilde). */
export const PAPER_THETA_TILDE = { low: 2, high: 89.9 };

const num = (def, low, high, extra = {}) => ({
  type: 'number', def, low, high, lowOpen: false, highOpen: false, ...extra,
});

/**
 * The settings. type 'number' has a range [low, high] (lowOpen/highOpen make an end open) and
 * optional: true when empty means "not set" (a derived value is used then).
 */
export const FIELDS = {
  preset: { type: 'choice', def: 'paper', choices: ['paper', 'hobby', 'custom'], label: 'robot' },
  plant: { type: 'choice', def: DEFAULTS.plant, choices: PLANTS, label: 'plant', doc: PLANT_HELP },
  M: num(PRESETS.paper.M, 1e-3, 1e4, { lowOpen: true, unit: 'kg', label: 'M', doc: 'body mass' }),
  m: num(PRESETS.paper.m, 1e-4, 1e4, { lowOpen: true, unit: 'kg', label: 'm', doc: 'mass of both wheels' }),
  I: num(PRESETS.paper.I, 1e-10, 1e3, { lowOpen: true, unit: 'kg m²', label: 'I', doc: 'inertia of both wheels about the axle' }),
  Ip: num(PRESETS.paper.Ip, 1e-10, 1e4, { lowOpen: true, unit: 'kg m²', label: 'Ip', doc: 'body inertia about its centre of mass' }),
  l: num(PRESETS.paper.l, 1e-3, 100, { lowOpen: true, unit: 'm', label: 'l', doc: 'centre-of-mass height above the axle' }),
  r: num(PRESETS.paper.r, 1e-3, 10, { lowOpen: true, unit: 'm', label: 'r', doc: 'wheel radius' }),
  ctrl: { type: 'choice', def: 'both', choices: ['both', 'lfb', 'lqr'], label: 'controllers' },
  // the range of either plant; thetaTildeProblem() holds a value to its plant's own range
  theta_tilde: num(DEFAULTS.theta_tilde_deg, 2, 179.9, { unit: '°', label: 'θ̃', doc: 'where the LFB law is singular (paper: k1 = 1/cos²θ̃); certified up to where its guard starts, a little inside θ̃ (at most 90° on the reaction plant)' }),
  k1: num(null, 1.01, 1e6, { optional: true, unit: '', label: 'k1', doc: 'shape of V0 (overrides θ̃)' }),
  kv: num(1, 0, 1e6, { lowOpen: true, unit: '', label: 'kv', doc: 'damping gain of the law' }),
  kd: num(null, 0, 1e6, { lowOpen: true, optional: true, unit: '', label: 'kd', doc: 'weight of V0 in V1' }),
  kw: num(null, 0, 1e6, { lowOpen: true, optional: true, unit: '', label: 'kw', doc: 'weight of W² in V1' }),
  q_speed: num(null, 0, 1e8, { optional: true, unit: '(m/s)⁻²', label: 'Q speed', doc: 'LQR weight of the speed error (empty: the robot\'s default)' }),
  q_pitch: num(null, 0, 1e8, { optional: true, unit: 'rad⁻²', label: 'Q pitch', doc: 'LQR weight of the pitch (empty: the robot\'s default)' }),
  q_rate: num(null, 0, 1e8, { optional: true, unit: '(rad/s)⁻²', label: 'Q rate', doc: 'LQR weight of the pitch rate (empty: the robot\'s default)' }),
  lqr_r: num(null, 0, 1e8, { lowOpen: true, optional: true, unit: '(N m)⁻²', label: 'R', doc: 'LQR weight of the torque (empty: the robot\'s default, Bryson\'s rule on its speed, tilt, rate and torque scales)' }),
  torque_limit: num(null, 0, 1e5, { lowOpen: true, optional: true, unit: 'N m', label: 'torque limit', doc: '|T| ≤ limit (empty: none)' }),
  control_rate: { type: 'choice', def: 'cont', choices: CONTROL_RATES, label: 'control rate' },
  motor: { type: 'choice', def: 'none', choices: MOTORS, label: 'motor', doc: MOTOR_HELP },
  supply_voltage: num(DEFAULTS.motors.pololu_37d_30.supply_voltage, 0, 1e4, { lowOpen: true, unit: 'V', label: 'supply', doc: 'battery voltage at the driver (the motor\'s rating: 12 V)' }),
  feedback: { type: 'choice', def: 'exact', choices: ['exact', 'noisy', 'complementary', 'kalman'], label: 'feedback', doc: FEEDBACK_HELP },
  noise_x: num(0, 0, 10, { unit: 'm', label: 'noise x', doc: 'std of the position noise (noisy state)' }),
  noise_speed: num(0.02, 0, 10, { unit: 'm/s', label: 'noise ẋ', doc: 'std of the speed noise (noisy state)' }),
  noise_pitch: num(0.5, 0, 45, { unit: '°', label: 'noise θ', doc: 'std of the pitch noise (noisy state)' }),
  noise_rate: num(2, 0, 1000, { unit: '°/s', label: 'noise θ̇', doc: 'std of the pitch-rate noise (noisy state)' }),
  delay: num(0, 0, 100, { integer: true, unit: 'control periods', label: 'delay', doc: 'from measurement to torque (zero torque until the first arrives; sampled loops)' }),
  seed: num(0, 0, 4294967295, { integer: true, unit: '', label: 'seed', doc: 'of the page\'s noise generator: a link reproduces a run' }),
  pitch0: num(30, -89, 89, { unit: '°', label: 'pitch θ0', doc: 'initial pitch from the upright' }),
  pitch_rate0: num(0, -1000, 1000, { unit: '°/s', label: 'pitch rate θ̇0', doc: 'initial pitch rate' }),
  speed_ref: num(0, -10, 10, { unit: 'm/s', label: 'speed reference', doc: 'desired forward speed' }),
  push: num(10, 0, 200, { lowOpen: true, unit: 'N s', label: 'push', doc: 'impulse at the top of the body' }),
  play_speed: { type: 'choice', def: '1', choices: PLAY_SPEEDS, label: 'playback speed' },
  paused: { type: 'choice', def: '0', choices: ['0', '1'], label: 'paused' },
};

/** URL names in the order they are written. */
export const FIELD_NAMES = Object.keys(FIELDS);

/** The default value of every field on the plant (the certified tilt depends on it). */
export function defaults(plant = FIELDS.plant.def) {
  return { ...Object.fromEntries(FIELD_NAMES.map((k) => [k, FIELDS[k].def])), plant, theta_tilde: PLANT_THETA_TILDE[plant] };
}

/**
 * The allowed theta_tilde (degrees) on a plant for a robot: [2, 89.9] on the paper plant; on
 * the reaction plant above the robot's lowest designable angle (P(0) at the singularity
 * guard: twr.controllers.lfb_reaction.tilt_range), up to the field's 179.9 or the robot's own
 * upper end. {low, high, lowOpen}, or null when the robot's
 * groups give no angle (a robot whose groups overflow, reported on its own).
 */
export function thetaTildeRange(plant, params) {
  if (plant !== 'reaction') return { ...PAPER_THETA_TILDE, lowOpen: false };
  const { low, high: top } = thetaTildeRangeDeg(params);
  if (!Number.isFinite(low)) return null;
  const high = Math.min(FIELDS.theta_tilde.high, top);
  return low >= 2 ? { low, high, lowOpen: true } : { low: 2, high, lowOpen: false };
}

/** The range text of thetaTildeRange, e.g. "(78.14, 179.9] °". */
export function thetaTildeRangeText(range) {
  return `${range.lowOpen ? '(' : '['}${Number(range.low.toPrecision(4))}, ${range.high}] °`;
}

/** A message when theta_tilde (degrees) is outside its plant's range for the robot, else null. */
export function thetaTildeProblem(plant, params, deg) {
  const range = thetaTildeRange(plant, params);
  if (!range) return null;
  if (!(range.low < range.high)) {
    return `θ̃ on the reaction plant: this robot's law is singular at no designable tilt (P > 0 everywhere), so no θ̃ sets it; give k1 instead; got ${deg}`;
  }
  const ok = (range.lowOpen ? deg > range.low : deg >= range.low) && deg <= range.high;
  if (ok) return null;
  const where = plant === 'reaction' ? 'on the reaction plant for this robot' : 'on the paper plant';
  return `θ̃ ${where} must be in ${thetaTildeRangeText(range)}; got ${deg}`;
}

const DECIMAL = /^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/;

function fmt(v) {
  if (v === 0) return '0';
  const a = Math.abs(v);
  return a >= 1e6 || a < 1e-3 ? v.toExponential().replace('e+', 'e') : String(v);
}

/** The allowed range of a number field as text, e.g. "(0, 10000] kg". */
export function rangeText(name) {
  const f = FIELDS[name];
  const lo = f.lowOpen ? '(' : '[';
  const hi = f.highOpen ? ')' : ']';
  const show = f.integer ? String : fmt;
  return `${f.integer ? 'an integer in ' : ''}${lo}${show(f.low)}, ${show(f.high)}${hi}${f.unit ? ` ${f.unit}` : ''}`;
}

/**
 * Parse and validate one field from text. Returns {ok: true, value} or {ok: false, error} with
 * an error that names the allowed range. Empty text is valid (value null) for optional fields.
 */
export function validateField(name, text) {
  const f = FIELDS[name];
  if (!f) return { ok: false, error: `unknown setting ${name}` };
  const t = String(text ?? '').trim();
  if (f.type === 'choice') {
    if (f.choices.includes(t)) return { ok: true, value: t };
    return { ok: false, error: `${f.label} must be one of ${f.choices.join(', ')}` };
  }
  if (t === '') {
    if (f.optional) return { ok: true, value: null };
    return { ok: false, error: `${f.label} is required: a number in ${rangeText(name)}` };
  }
  const v = DECIMAL.test(t) ? Number(t) : NaN;
  if (!inRange(name, v)) {
    const what = Number.isFinite(v) ? `got ${t}` : `"${t}" is not a number`;
    return { ok: false, error: `${f.label} must be in ${rangeText(name)}; ${what}` };
  }
  return { ok: true, value: v };
}

/** Whether a number lies in the allowed range of a number field (finite, ends as declared). */
export function inRange(name, v) {
  const f = FIELDS[name];
  return (
    Number.isFinite(v) &&
    (!f.integer || Number.isInteger(v)) &&
    (f.lowOpen ? v > f.low : v >= f.low) &&
    (f.highOpen ? v < f.high : v <= f.high)
  );
}

/** Short text of a computed number for a message (4 significant digits). */
export function shortNumber(v) {
  if (Number.isNaN(v)) return 'not a number';
  if (!Number.isFinite(v)) return v > 0 ? '∞' : '−∞';
  return fmt(Number(v.toPrecision(4)));
}

/** Text of a value for a form field or the URL ('' for an unset optional number). */
export function formatValue(name, value) {
  if (value === null || value === undefined) return '';
  return FIELDS[name].type === 'number' ? String(value) : value;
}

/**
 * Read the page state from a URL query string. Unknown names and invalid values are reported
 * in warnings and replaced by defaults. lqr_q=Q1,Q2,Q3 is accepted for the three LQR weights
 * (an empty one keeps the robot's default weight).
 * A robot field given without preset makes the preset "custom".
 */
export function parseQuery(search) {
  const params = new URLSearchParams(search);
  // the plant first: the default certified tilt is the plant's
  const plantRes = params.has('plant') ? validateField('plant', params.get('plant')) : { ok: true, value: FIELDS.plant.def };
  const values = defaults(plantRes.ok ? plantRes.value : FIELDS.plant.def);
  const warnings = [];
  let robotGiven = false;
  for (const [key, raw] of params) {
    if (key === 'lqr_q') {
      const parts = raw.split(',');
      if (parts.length !== 3) {
        warnings.push(`lqr_q must be three numbers Q1,Q2,Q3; got "${raw}"`);
        continue;
      }
      ['q_speed', 'q_pitch', 'q_rate'].forEach((k, i) => {
        const res = validateField(k, parts[i]);
        if (res.ok) values[k] = res.value;
        else warnings.push(`lqr_q: ${res.error}`);
      });
      continue;
    }
    if (!(key in FIELDS)) {
      warnings.push(`unknown URL parameter "${key}" ignored`);
      continue;
    }
    const res = validateField(key, raw);
    if (!res.ok) {
      warnings.push(`URL parameter ${key}: ${res.error}; the default is used`);
      continue;
    }
    values[key] = res.value;
    if (ROBOT_FIELDS.includes(key)) robotGiven = true;
  }
  if (values.preset === 'paper' && !params.has('preset') && robotGiven) values.preset = 'custom';
  if (Object.hasOwn(PRESETS, values.preset)) Object.assign(values, robotOf(PRESETS[values.preset]));
  if (params.has('theta_tilde') && values.theta_tilde !== PLANT_THETA_TILDE[values.plant]) {
    const problem = thetaTildeProblem(values.plant, { ...robotOf(values), g: GRAVITY }, values.theta_tilde);
    if (problem) {
      warnings.push(`URL parameter theta_tilde: ${problem}; the default is used`);
      values.theta_tilde = PLANT_THETA_TILDE[values.plant];
    }
  }
  return { values, warnings };
}

function robotOf(p) {
  return Object.fromEntries(ROBOT_FIELDS.map((k) => [k, p[k]]));
}

/** The query string (without "?") of a page state: the values that differ from the defaults. */
export function toQuery(values) {
  // the tilt is compared with its plant's default, the plant with the page's
  const d = { ...defaults(values.plant), plant: FIELDS.plant.def };
  const params = new URLSearchParams();
  const custom = values.preset === 'custom';
  for (const name of FIELD_NAMES) {
    if (ROBOT_FIELDS.includes(name)) {
      if (custom) params.set(name, formatValue(name, values[name]));
      continue;
    }
    if (['q_speed', 'q_pitch', 'q_rate'].includes(name)) continue;
    if (values[name] !== d[name]) params.set(name, formatValue(name, values[name]));
  }
  const q = [values.q_speed, values.q_pitch, values.q_rate];
  if (q[0] !== d.q_speed || q[1] !== d.q_pitch || q[2] !== d.q_rate) {
    params.set('lqr_q', q.map((v, i) => formatValue(['q_speed', 'q_pitch', 'q_rate'][i], v)).join(','));
  }
  return params.toString();
}
