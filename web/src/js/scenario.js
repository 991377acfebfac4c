// From the page's settings (spec.js) to what the simulation needs: the robot, the LFB gains
// (designed from theta_tilde or k1, with the user's overrides), the LQR gain (Riccati solved
// here), the actuator and timing settings and the initial state. Cross-field problems (a
// Riccati equation without stabilising solution, ...) come back as errors keyed by field.

import { DEFAULTS } from './generated.js';
import { FIELDS, PRESETS, GRAVITY, ROBOT_FIELDS, defaults, inRange, parseQuery, rangeText, shortNumber, thetaTildeProblem } from './spec.js';
import { cubicRoots, designLfb, derived, k1ForThetaTilde, lawShape, lfbPhysicalPolynomial, omega1LevelOf, slowestRateBound, thetaTilde } from './model.js';
import * as reaction from './reaction.js';
import { defaultLqrWeights, eig3, lqrGain, reducedLinearisation } from './lqr.js';
import { rk4Check } from './numerics.js';
import { INSTRUMENTS, KALMAN, kalmanDesign } from './feedback.js';
import { MOTOR_PRESETS, robotProblem } from './motor.js';

/** Physics step of the page, s (the library's default dt). */
export const DT = 1e-3;
/** Period of the recorded samples (plots, metrics), in physics steps, when the control period
 * is shorter: 10 ms. */
export const SAMPLE_STEPS = 10;
/** |theta| at which a robot has fallen, rad (twr.simulate's default fall angle, 90 degrees). */
export const FALL_ANGLE = Math.PI / 2;
/** The LFB law reports SINGULAR where |1 - k1 cos^2 theta| is below this (the library's
 * DEFAULT_SINGULAR_GUARD). */
export const SINGULAR_GUARD = DEFAULTS.singular_guard;
/** Band of the recovery metric: the time after which |theta| stays below 1 degree. */
export const SETTLE_BAND_DEG = 1;
/** Height of the push above the axle, in units of l: the top of the drawn body. */
export const PUSH_HEIGHT_L = 2;

/**
 * Build the scenario. Returns {ok, errors, scenario}; errors maps a field name (or a group:
 * 'lfb', 'lqr') to a message. scenario is complete only when ok.
 */
export function buildScenario(v) {
  const errors = {};
  const preset = Object.hasOwn(PRESETS, v.preset);
  const params = preset ? { ...PRESETS[v.preset] } : { g: GRAVITY };
  if (!preset) for (const k of ROBOT_FIELDS) params[k] = v[k];
  const d = derived(params);

  const badGroups = derivedProblems(d);
  if (badGroups) errors.robot = badGroups;

  // The LFB law of the plant: the paper's (eq. 16) or the one re-derived for the reaction
  // plant, with the gains of its own design (twr.design.design_lfb / design_lfb_reaction).
  const plant = v.plant ?? 'paper';
  const onReaction = plant === 'reaction';
  const ttRad = (v.theta_tilde * Math.PI) / 180;
  if (v.k1 === null && !badGroups) {
    const problem = thetaTildeProblem(plant, params, v.theta_tilde);
    if (problem) errors.theta_tilde = problem;
  }
  const k1 = v.k1 ?? (onReaction ? reaction.k1ForThetaTilde(ttRad, params) : k1ForThetaTilde(ttRad));
  const designed = onReaction ? reaction.designLfbReaction(params, { k1 }, v.kv) : designLfb(params, k1, v.kv);
  const gains = { k1, kv: v.kv, kd: v.kd ?? designed.kd, kw: v.kw ?? designed.kw };
  const singularity = onReaction ? reaction.thetaTilde(k1, params) : thetaTilde(k1);
  if (!errors.theta_tilde && !badGroups) {
    if (!onReaction && !(gains.k1 - 1 > SINGULAR_GUARD)) errors.k1 = `k1 must exceed 1 + ${SINGULAR_GUARD}`;
    // the reaction law's guard must lie below P(0) (twr_lfb_reaction_init)
    const p0 = onReaction ? reaction.kineticCoefficient(0, k1, params) : null;
    if (onReaction && !(p0 > SINGULAR_GUARD)) errors.k1 = `k1 = ${shortNumber(k1)} gives P(0) = ${shortNumber(p0)} on the reaction plant: it must exceed ${SINGULAR_GUARD}`;
  }
  // Designed gains are held to the ranges of typed ones (kv = 1e-320 designs kd = inf).
  for (const name of ['kd', 'kw']) {
    if (v[name] === null && !badGroups && !errors.theta_tilde && !errors.k1 && !inRange(name, designed[name])) {
      errors[name] = `the designed ${FIELDS[name].label} = ${shortNumber(designed[name])} is outside ${rangeText(name)} (with kv = ${shortNumber(v.kv)}, θ̃ = ${shortNumber((singularity * 180) / Math.PI)}°): change kv or θ̃, or give ${FIELDS[name].label}`;
    }
  }
  const level = omega1LevelOf(params, gains, plant);
  if (!badGroups && !errors.kd && !errors.kw && !errors.theta_tilde && !errors.k1 && !(Number.isFinite(level) && level > 0)) {
    errors.lfb = `the certified level K = ${shortNumber(level)} of these gains is not a positive number: change kd or θ̃`;
  }
  const shape = badGroups || errors.theta_tilde ? null : lawShape(params, k1, plant);

  // Empty weights are the robot's default ones (twr.design.lqr_default_weights).
  const auto = badGroups ? { q: [1, 1, 1], r: 1 } : defaultLqrWeights(params);
  const typed = [v.q_speed, v.q_pitch, v.q_rate];
  const lqrWeights = { q: typed.map((w, i) => w ?? auto.q[i]), r: v.lqr_r ?? auto.r };
  const lqr = badGroups
    ? { ok: true, K: [0, 0, 0], eig: [] }
    : lqrGain(params, lqrWeights.q, lqrWeights.r, plant);
  if (!lqr.ok) errors.lqr = lqr.message;

  const holdSteps = v.control_rate === 'cont' ? 0 : Math.round(1 / (Number(v.control_rate) * DT));
  // A sample boundary must be a control instant: the chunk is a multiple of the hold period.
  const chunkSteps = holdSteps > SAMPLE_STEPS ? holdSteps : SAMPLE_STEPS;

  // The wheels' motors (motor.js): a preset of the library at the chosen supply.
  const motorName = v.motor ?? 'none';
  const motor = motorName === 'none' ? null : { ...MOTOR_PRESETS[motorName], supply_voltage: v.supply_voltage ?? MOTOR_PRESETS[motorName].supply_voltage };
  if (motor && !holdSteps) {
    errors.motor = 'the motors\' driver holds a voltage over each control period: choose a control rate other than continuous';
  } else if (motor && !badGroups && robotProblem(motor, params)) {
    errors.motor = `${robotProblem(motor, params)}: raise I or choose no motor`;
  }

  const deg = Math.PI / 180;
  // The feedback path of the sampled loop (feedback.js): the law sees the exact state, a noisy
  // one, or the instruments through an estimator.
  const feedback = {
    mode: v.feedback ?? 'exact',
    noiseStd: [v.noise_x ?? 0, v.noise_speed ?? 0, (v.noise_pitch ?? 0) * deg, (v.noise_rate ?? 0) * deg],
    delay: v.delay ?? 0,
    seed: v.seed ?? 0,
    motor,
  };
  if (feedback.mode !== 'exact' && !holdSteps) {
    errors.feedback = `the ${feedback.mode} feedback path reads its sensors at the control instants: choose a control rate other than continuous`;
  } else if (feedback.delay > 0 && !holdSteps) {
    errors.delay = 'a delay counts control periods: choose a control rate other than continuous';
  } else if (feedback.mode === 'kalman' && !badGroups) {
    const design = kalmanDesign(params, holdSteps * DT, INSTRUMENTS, KALMAN.torque_std, plant, motor);
    if (!design) errors.feedback = 'the Kalman filter has no steady-state gain for this robot and control rate: choose another rate or the complementary filter';
  }
  // RK4 at DT against each loop's linearised modes: the closed loop's when the law acts at
  // every stage, the plant's own when its torque is held over the step (sampled)
  const sampledModes = badGroups ? [] : eig3(reducedLinearisation(params, plant).A);
  const lfbModes = badGroups || !(Number.isFinite(k1) && k1 > 0)
    ? []
    : cubicRoots(onReaction ? reaction.physicalPolynomial(params, gains) : lfbPhysicalPolynomial(params, gains));
  const integration = {
    lfb: rk4Check(holdSteps ? sampledModes : lfbModes, DT),
    lqr: rk4Check(holdSteps ? sampledModes : (lqr.eig ?? []), DT),
  };
  const scenario = {
    params,
    plant,
    integration,
    derived: d,
    lfb: {
      plant,
      kind: onReaction ? 'lfb_reaction' : 'lfb',
      gains,
      designed,
      // the certified tilt (drawn as +-theta_tilde: where |P| reaches the singularity guard,
      // at most 90 deg) and the angle where the law is singular
      thetaTilde: shape ? shape.tilt : 0,
      singularity,
      omega0Level: shape ? shape.level0 : 0,
      omega1Level: level,
      rateBound: onReaction ? reaction.slowestRateBound(params, k1) : slowestRateBound(params, k1),
      guard: SINGULAR_GUARD,
    },
    lqr: { K: lqr.K, eig: lqr.eig, q: lqrWeights.q, r: lqrWeights.r },
    controllers: v.ctrl === 'both' ? ['lfb', 'lqr'] : [v.ctrl],
    dt: DT,
    holdSteps,
    chunkSteps,
    torqueLimit: v.torque_limit ?? 0,
    fallAngle: FALL_ANGLE,
    x0: [0, 0, v.pitch0 * deg, v.pitch_rate0 * deg],
    speedRef: v.speed_ref,
    feedback,
    motor,
    push: v.push,
    pushHeight: PUSH_HEIGHT_L * params.l,
  };
  return { ok: Object.keys(errors).length === 0, errors, scenario };
}

/** Derived groups of the normalisation (model.js derived()) with the fields they come from. */
const GROUPS = [
  ['a', 'a = Ip/(M l²)', 'Ip, M and l'],
  ['delta', 'δ = m/M', 'm and M'],
  ['b', 'b = I/(M r²)', 'I, M and r'],
  ['timeScale', '√(l/g)', 'l'],
  ['speedScale', '√(g l)', 'l'],
  ['torqueScale', 'M g r', 'M and r'],
];

/** A message naming the derived groups that overflow or vanish (each must be a positive
 * finite number), or null. Values in each field's range can still do so: M = 1e-300 with
 * l = 1e-300 gives a = inf. */
function derivedProblems(d) {
  const bad = GROUPS.filter(([k]) => !(Number.isFinite(d[k]) && d[k] > 0));
  if (!bad.length) return null;
  const which = bad.map(([k, text]) => `${text} = ${shortNumber(d[k])}`).join(', ');
  const fields = [...new Set(bad.map(([, , f]) => f))].join('; ');
  return `the robot's derived groups must be positive finite numbers (${which}): choose ${fields} closer in scale`;
}

/**
 * The page state of a link (a URL query string): its values, the scenario built from them,
 * and the banner's warnings. A link whose values pass field by field but make no usable
 * scenario falls back to the defaults, with the reasons in the banner. tryScenario(scenario)
 * may throw to refuse a scenario (the page passes one that configures the simulation).
 */
export function resolveLink(search, tryScenario = () => {}) {
  const { values, warnings } = parseQuery(search);
  let built = buildScenario(values);
  let problem = built.ok ? null : Object.values(built.errors).join('; ');
  if (built.ok) {
    try {
      tryScenario(built.scenario);
    } catch (err) {
      problem = `the simulation refused them: ${err.message}`;
    }
  }
  if (problem === null) return { values, built, warnings };
  const fallback = defaults();
  return {
    values: fallback,
    built: buildScenario(fallback),
    warnings: [...warnings, `the linked settings are not usable (${problem}); the defaults are shown`],
  };
}
