// Pure mathematics of the robot and the LFB law that the page needs beside the simulation:
// derived groups, linearisation, V0 / V1, the region levels, the LFB gain design and the
// velocity jump of a push. Same symbols and equations as src/twr (model.py, controllers/lfb.py,
// design.py) and docs/derivation; the unit tests check every function against the Python
// library's vectors (test/vectors/web.json).
//
// State layout (physical, as in twr.plants.model): index 0 x (m), 1 xdot (m/s), 2 theta (rad, 0 upright,
// + leaning forward), 3 thetadot (rad/s).
//
// The region functions take the plant ('paper', the default, or 'reaction') whose LFB law they
// describe: V0 and W have the same shape on both (V0 = P theta'^2/2 + (1 - c)/(1+a),
// W = e/(1+a) + mu theta'), with P and mu of the paper's law here and of the reaction plant's
// law in reaction.js.

import { DEFAULTS } from './generated.js';
import * as reaction from './reaction.js';

export const X = 0;
export const XDOT = 1;
export const THETA = 2;
export const THETADOT = 3;

/** Derived groups of the normalisation (derivation section 2). */
export function derived(p) {
  return {
    a: p.Ip / (p.M * p.l * p.l),
    delta: p.m / p.M,
    b: p.I / (p.M * p.r * p.r),
    timeScale: Math.sqrt(p.l / p.g), // s per normalised time unit
    speedScale: Math.sqrt(p.g * p.l), // m/s per normalised speed unit
    torqueScale: p.M * p.g * p.r, // N m per normalised input unit
  };
}

/** Jacobians (A 4x4, B 4) of the dimensional dynamics at the upright (twr.plants.model.linearise):
 * A is the same on both plants; on the reaction plant B gains the column of the body's -T. */
export function linearise(p, plant = 'paper') {
  const { M, m, I, Ip, l, r, g } = p;
  const a11 = M * l;
  const a12 = M * l * l + Ip;
  const a21 = r * (M + m) + I / r;
  const a22 = M * l * r;
  const det = a11 * a22 - a12 * a21;
  const A = [
    [0, 1, 0, 0],
    [0, 0, (M * g * l * a22) / det, 0],
    [0, 0, 0, 1],
    [0, 0, (-a21 * M * g * l) / det, 0],
  ];
  const k = plant === 'reaction' ? 1 : 0;
  const B = [0, (-a12 - k * a22) / det, 0, (a11 + k * a21) / det];
  return { A, B };
}

/** theta_tilde = arccos(1/sqrt(k1)), rad: the LFB law is singular at |theta| = theta_tilde. */
export function thetaTilde(k1) {
  return Math.acos(1 / Math.sqrt(k1));
}

/** The k1 whose theta_tilde is the given angle (rad, in (0, pi/2)). */
export function k1ForThetaTilde(tt) {
  const c = Math.cos(tt);
  return 1 / (c * c);
}

/** V0 (eq. 10), normalised pitch rate thp = dtheta/dtau. */
export function V0(theta, thp, k1, a) {
  const c = Math.cos(theta);
  return 0.5 * (k1 * c * c - 1) * thp * thp + (1 - c) / (1 + a);
}

/** W of eq. 13 (corrected): (q' - q'_ref)/(1+a) + k1 theta' cos(theta). */
export function W(qp, theta, thp, k1, a, qpRef) {
  return (qp - qpRef) / (1 + a) + k1 * thp * Math.cos(theta);
}

/** V1 = kd V0 + kw W^2 / 2 (eq. 12). */
export function V1(qp, theta, thp, gains, a, qpRef) {
  const w = W(qp, theta, thp, gains.k1, a, qpRef);
  return gains.kd * V0(theta, thp, gains.k1, a) + 0.5 * gains.kw * w * w;
}

/** The certified tilt of the paper's law, rad: arccos(sqrt((1 + guard)/k1)), where
 * |1 - k1 cos^2 theta| reaches the singularity guard (twr.controllers.lfb.certified_tilt). */
export function paperCertifiedTilt(k1, guard = DEFAULTS.singular_guard) {
  return Math.acos(Math.sqrt((1 + guard) / k1));
}

/** Level of Omega_0: V0 < (1 - cos theta_c)/(1+a), theta_c the certified tilt (the corrected
 * constant). */
export function omega0Level(k1, a) {
  return (1 - Math.cos(paperCertifiedTilt(k1))) / (1 + a);
}

/** Level K of Omega_1: V1 < kd times the Omega_0 level. */
export function omega1Level(gains, a) {
  return gains.kd * omega0Level(gains.k1, a);
}

/**
 * The shape of the LFB law of a plant for its region: P(theta) and mu(theta), the certified
 * tilt (rad, where |P| reaches the singularity guard) and the Omega_0 level. Paper:
 * P = k1 c^2 - 1, mu = k1 c, tilt arccos(sqrt((1 + guard)/k1)).
 */
export function lawShape(p, k1, plant = 'paper') {
  if (plant === 'reaction') {
    return {
      a: reaction.groups(p).a,
      P: (th) => reaction.kineticCoefficient(th, k1, p),
      mu: (th) => reaction.mu(th, k1, p),
      tilt: reaction.certifiedTilt(k1, p),
      level0: reaction.omega0Level(k1, p),
    };
  }
  const { a } = derived(p);
  return {
    a,
    P: (th) => k1 * Math.cos(th) * Math.cos(th) - 1,
    mu: (th) => k1 * Math.cos(th),
    tilt: paperCertifiedTilt(k1),
    level0: omega0Level(k1, a),
  };
}

/** The certified tilt (rad) of the LFB law of the plant. */
export function certifiedTilt(p, k1, plant = 'paper') {
  return plant === 'reaction' ? reaction.certifiedTilt(k1, p) : paperCertifiedTilt(k1);
}

/** Level K of Omega_1 of the LFB law of the plant. */
export function omega1LevelOf(p, gains, plant = 'paper') {
  return plant === 'reaction' ? reaction.omega1Level(gains, p) : omega1Level(gains, derived(p).a);
}

/**
 * Largest |thetadot| (rad/s) inside Omega_0 at the pitch theta (rad): V0 < omega0Level with
 * |theta| < the certified tilt, solved for theta'. null where no rate is inside.
 */
export function omega0RateBound(p, k1, theta, plant = 'paper') {
  const { timeScale } = derived(p);
  const law = lawShape(p, k1, plant);
  if (!(Math.abs(theta) < law.tilt)) return null;
  const c = Math.cos(theta);
  const num = 2 * (law.level0 - (1 - c) / (1 + law.a));
  const den = law.P(theta);
  if (!(num > 0 && den > 0)) return null;
  return Math.sqrt(num / den) / timeScale;
}

/**
 * The thetadot (rad/s) inside Omega_1 at the pitch theta (rad) and the normalised speed error
 * e = q' - q'_ref: V1 < the Omega_1 level is a quadratic A t^2 + B t + C < 0 in t = theta'.
 * Returns [lo, hi] (open interval, rad/s), or null where it is empty or |theta| >= the tilt.
 */
export function omega1RateInterval(p, gains, e, theta, plant = 'paper') {
  const { timeScale } = derived(p);
  const { kd, kw } = gains;
  const law = lawShape(p, gains.k1, plant);
  const a = law.a;
  if (!(Math.abs(theta) < law.tilt)) return null;
  const c = Math.cos(theta);
  const m = law.mu(theta);
  const A = 0.5 * kd * law.P(theta) + 0.5 * kw * m * m;
  const B = (kw * e * m) / (1 + a);
  const C = (kd * (1 - c)) / (1 + a) + (0.5 * kw * e * e) / ((1 + a) * (1 + a)) - kd * law.level0;
  const disc = B * B - 4 * A * C;
  if (!(disc > 0 && A > 0)) return null;
  const sq = Math.sqrt(disc);
  return [(-B - sq) / (2 * A) / timeScale, (-B + sq) / (2 * A) / timeScale];
}

/** n pitches spread over the open interval (-tilt, tilt), rad (cell centres). */
function pitchSamples(tilt, n) {
  return Array.from({ length: n }, (_, i) => -tilt + (2 * tilt * (i + 0.5)) / n);
}

/** Upper boundary of Omega_0 for drawing: [[theta rad, thetadot rad/s]] over (-tilt, tilt). */
export function omega0Boundary(p, k1, n = 241, plant = 'paper') {
  return pitchSamples(certifiedTilt(p, k1, plant), n).map((th) => [th, omega0RateBound(p, k1, th, plant) ?? 0]);
}

/** The slice of Omega_1 at the normalised speed error e for drawing: [[theta, lo, hi]] (rad,
 * rad/s) at the pitches where it is not empty. */
export function omega1Slice(p, gains, e, n = 241, plant = 'paper') {
  const out = [];
  for (const th of pitchSamples(certifiedTilt(p, gains.k1, plant), n)) {
    const iv = omega1RateInterval(p, gains, e, th, plant);
    if (iv) out.push([th, iv[0], iv[1]]);
  }
  return out;
}

/** Normalised state (q', theta, theta', q'_ref) of a physical state and speed reference. */
export function normalise(p, state, speedRef) {
  const d = derived(p);
  return {
    qp: state[XDOT] / d.speedScale,
    theta: state[THETA],
    thp: state[THETADOT] * d.timeScale,
    qpRef: speedRef / d.speedScale,
  };
}

/** V1 of a physical state (dimensionless) and whether it lies in Omega_1 (certified), for the
 * LFB law of the plant. */
export function lfbRegion(p, gains, state, speedRef, plant = 'paper') {
  const { a } = derived(p);
  const n = normalise(p, state, speedRef);
  const v1 = plant === 'reaction'
    ? reaction.V1(n.qp, n.theta, n.thp, gains, p, n.qpRef)
    : V1(n.qp, n.theta, n.thp, gains, a, n.qpRef);
  const level = omega1LevelOf(p, gains, plant);
  const inside = Math.abs(n.theta) < certifiedTilt(p, gains.k1, plant) && v1 < level;
  return { V1: v1, level, certified: inside };
}

/**
 * LFB gains that certify |theta| < theta_tilde and put the linearised closed loop at the triple
 * pole -sigma, sigma = 1/sqrt(3 (1+a)(k1-1)) (twr.design.design_lfb).
 */
export function designLfb(p, k1, kv = 1) {
  const { a } = derived(p);
  const sigma = 1 / Math.sqrt(3 * (1 + a) * (k1 - 1));
  return { k1, kd: (8 * sigma * (k1 - 1)) / (3 * kv), kv, kw: sigma / (3 * kv) };
}

/** Largest decay rate (1/s) that any LFB gains can give every linear mode for this k1. */
export function slowestRateBound(p, k1) {
  const { a, timeScale } = derived(p);
  return 1 / Math.sqrt(3 * (1 + a) * (k1 - 1)) / timeScale;
}

/**
 * Coefficients (monic, highest power first, per second) of the linearised LFB closed loop in
 * physical time (twr.design.lfb_physical_polynomial).
 */
export function lfbPhysicalPolynomial(p, gains) {
  const { a, timeScale } = derived(p);
  const { k1, kd, kv, kw } = gains;
  const c0 = (1 + a) * (k1 - 1);
  const c1 = kv * (1 + a) * (kw * (k1 - 1) + kd);
  const w = 1 / timeScale;
  return [1, (c1 / c0) * w, (1 / c0) * w * w, ((kv * kw) / c0) * w * w * w];
}

/** Roots of a monic cubic [1, c1, c2, c3] as {re, im} pairs, sorted by real then imaginary. */
export function cubicRoots([, b, c, d]) {
  // Depressed cubic t^3 + P t + Q with s = t - b/3.
  const P = c - (b * b) / 3;
  const Q = (2 * b * b * b) / 27 - (b * c) / 3 + d;
  const shift = -b / 3;
  const disc = (Q * Q) / 4 + (P * P * P) / 27;
  let roots;
  if (disc > 0) {
    const sq = Math.sqrt(disc);
    const u = Math.cbrt(-Q / 2 + sq);
    const v = Math.cbrt(-Q / 2 - sq);
    const re = -(u + v) / 2 + shift;
    const im = (Math.sqrt(3) / 2) * (u - v);
    roots = [{ re: u + v + shift, im: 0 }, { re, im: -Math.abs(im) }, { re, im: Math.abs(im) }];
  } else {
    const rho = Math.sqrt(Math.max(0, -P / 3));
    const arg = rho > 0 ? Math.max(-1, Math.min(1, (-Q / 2) / (rho * rho * rho))) : 0;
    const phi = Math.acos(arg);
    roots = [0, 1, 2].map((k) => ({ re: 2 * rho * Math.cos((phi - 2 * Math.PI * k) / 3) + shift, im: 0 }));
  }
  return roots.sort((x, y) => x.re - y.re || x.im - y.im);
}

/**
 * Velocity jump of a horizontal impulse J (N s, + forward) applied to the body at height h (m)
 * above the axle. The point's horizontal position is x + h sin(theta), so the generalised
 * impulse on (x, theta) is (J, J h cos(theta)); the jump solves
 * Mq [dxdot, dthetadot] = (J, J h cos(theta)) with the mass matrix of the kinetic energy of
 * twr.plants.model.energy: Mq = [[M + m + I/r^2, M l cos], [M l cos, M l^2 + Ip]].
 */
export function pushJump(p, theta, J, h) {
  const { M, m, I, Ip, l, r } = p;
  const c = Math.cos(theta);
  const m11 = M + m + I / (r * r);
  const m12 = M * l * c;
  const m22 = M * l * l + Ip;
  const det = m11 * m22 - m12 * m12;
  const f1 = J;
  const f2 = J * h * c;
  return { dxdot: (m22 * f1 - m12 * f2) / det, dthetadot: (m11 * f2 - m12 * f1) / det };
}

/** Kinetic plus potential energy (J), as twr.plants.model.energy. */
export function energy(p, state) {
  const { M, m, I, Ip, l, r, g } = p;
  const xd = state[XDOT];
  const th = state[THETA];
  const thd = state[THETADOT];
  return (
    0.5 * (M + m + I / (r * r)) * xd * xd +
    M * l * Math.cos(th) * xd * thd +
    0.5 * (M * l * l + Ip) * thd * thd +
    M * g * l * Math.cos(th)
  );
}
