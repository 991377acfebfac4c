// The reaction plant (the motor's stator is fixed to the body, so the body feels -T) and the LFB
// law re-derived for it: a port of twr.plants.reaction and twr.controllers.lfb_reaction, in the
// normalised variables of docs/reaction-plant.md, with their symbols. The unit tests check every
// function against the Python library's vectors (web/test/vectors/web.json, key "reaction").
//
// With e = 1 + delta + b, rho = r/l, c = cos theta, n = c + rho e:
//   P  = k1 n^2 - (1 + a + 2 rho c + rho^2 e)/(1+a)      V0 = 1/2 P theta'^2 + (1 - c)/(1+a)
//   mu = k1 n - rho/(1+a)                                W  = (q' - q'_ref)/(1+a) + mu theta'
//   V1 = kd V0 + kw W^2 / 2
// The law is singular where P = 0; its certified tilt is min(that angle, 90 degrees). At
// rho = 0 every expression is the paper's (model.js).
//
// No import of model.js: model.js draws the region of either law through this module.

import { DEFAULTS } from './generated.js';

/** Tilt (rad) at which the body reaches the floor: the certificate never extends past it. */
export const FALL_TILT = Math.PI / 2;

/** (a, e, rho) = (Ip/(M l^2), 1 + delta + b, r/l), the groups the law depends on. */
export function groups(p) {
  return {
    a: p.Ip / (p.M * p.l * p.l),
    e: 1 + p.m / p.M + p.I / (p.M * p.r * p.r),
    rho: p.r / p.l,
  };
}

/** P, the factor of theta'^2/2 in V0 (zero at the singularity). */
export function kineticCoefficient(theta, k1, p) {
  const { a, e, rho } = groups(p);
  const c = Math.cos(theta);
  const n = c + rho * e;
  return k1 * n * n - (1 + a + 2 * rho * c + rho * rho * e) / (1 + a);
}

/** Coefficient of theta' in W: k1 (c + rho e) - rho/(1+a). */
export function mu(theta, k1, p) {
  const { a, e, rho } = groups(p);
  return k1 * (Math.cos(theta) + rho * e) - rho / (1 + a);
}

/** Pitch Lyapunov function V0 (normalised pitch rate thp = dtheta/dtau). */
export function V0(theta, thp, k1, p) {
  const { a } = groups(p);
  return 0.5 * kineticCoefficient(theta, k1, p) * thp * thp + (1 - Math.cos(theta)) / (1 + a);
}

/** W = (q' - q'_ref)/(1+a) + mu theta'. */
export function W(qp, theta, thp, k1, p, qpRef = 0) {
  const { a } = groups(p);
  return (qp - qpRef) / (1 + a) + mu(theta, k1, p) * thp;
}

/** V1 = kd V0 + kw W^2 / 2. */
export function V1(qp, theta, thp, gains, p, qpRef = 0) {
  const w = W(qp, theta, thp, gains.k1, p, qpRef);
  return gains.kd * V0(theta, thp, gains.k1, p) + 0.5 * gains.kw * w * w;
}

/**
 * Smallest |theta| (rad) where P = level (>= 0); pi when P > level everywhere. (1+a)(P - level)
 * is the quadratic A c^2 + B c + C in c = cos theta; the tilt is the arccos of its larger root.
 */
function tiltWhereP(level, k1, p) {
  const { a, e, rho } = groups(p);
  const qa = k1 * (1 + a);
  const qb = 2 * rho * (k1 * (1 + a) * e - 1);
  const qc = k1 * (1 + a) * rho * rho * e * e - (1 + a) - rho * rho * e - (1 + a) * level;
  const disc = qb * qb - 4 * qa * qc;
  if (disc < 0) return Math.PI;
  const root = (-qb + Math.sqrt(disc)) / (2 * qa);
  return root <= -1 ? Math.PI : Math.acos(Math.min(root, 1));
}

/** Smallest |theta| (rad) where P = 0 and the law is singular; pi when P > 0 everywhere. */
export function thetaTilde(k1, p) {
  return tiltWhereP(0, k1, p);
}

/** The tilt bound of the certified region, rad: where P reaches the singularity guard (the
 * guarded law gives no torque beyond it), at most 90 degrees (lfb_reaction.certified_tilt). */
export function certifiedTilt(k1, p, guard = DEFAULTS.singular_guard) {
  return Math.min(tiltWhereP(guard, k1, p), FALL_TILT);
}

/** k1_min = (1 + a + 2 rho + rho^2 e)/((1+a)(1 + rho e)^2): P(0) = (k1 - k1_min)(1 + rho e)^2,
 * so V0 is positive definite for k1 > k1_min only; below 1 for every rho > 0
 * (twr.controllers.lfb_reaction.k1_lower_bound). */
export function k1LowerBound(p) {
  const { a, e, rho } = groups(p);
  return (1 + a + 2 * rho + rho * rho * e) / ((1 + a) * (1 + rho * e) ** 2);
}

/** The open range (degrees) of singularity angles the design accepts for this robot: above the
 * angle of the k1 at which P(0) equals the singularity guard, below 180 degrees or the angle
 * where c + rho e vanishes (twr.controllers.lfb_reaction.tilt_range). */
export function thetaTildeRangeDeg(p, guard = DEFAULTS.singular_guard) {
  const { e, rho } = groups(p);
  const floor = k1LowerBound(p) + guard / (1 + rho * e) ** 2;
  const high = rho * e >= 1 ? Math.PI : Math.acos(-rho * e);
  return { low: (thetaTilde(floor, p) * 180) / Math.PI, high: (high * 180) / Math.PI };
}

/** The k1 whose singularity sits at tt (rad): P = 0 there, solved for k1, the smallest that
 * keeps the singularity outside |theta| < tt. NaN outside the range of thetaTildeRangeDeg. */
export function k1ForThetaTilde(tt, p) {
  const { low, high } = thetaTildeRangeDeg(p);
  const deg = (tt * 180) / Math.PI;
  if (!(deg > low && deg < high)) return NaN;
  const { a, e, rho } = groups(p);
  const c = Math.cos(tt);
  return (1 + a + 2 * rho * c + rho * rho * e) / ((1 + a) * (c + rho * e) ** 2);
}

/** Level of Omega_0: V0 < (1 - cos theta_c)/(1+a), theta_c the certified tilt. */
export function omega0Level(k1, p) {
  return (1 - Math.cos(certifiedTilt(k1, p))) / (1 + groups(p).a);
}

/** Level K of Omega_1: V1 < kd times the Omega_0 level. */
export function omega1Level(gains, p) {
  return gains.kd * omega0Level(gains.k1, p);
}

/** p0 = (1+a) P(0), the leading coefficient of the linearised loop. */
function p0Of(k1, p) {
  return (1 + groups(p).a) * kineticCoefficient(0, k1, p);
}

/**
 * The design of the reaction plant's LFB gains (twr.controllers.lfb_reaction.design_lfb_reaction),
 * the page's one port of it: k1 from the singularity angle tt (rad) or given, and the linearised
 * loop at the triple pole -sigma, sigma = 1/sqrt(3 p0): kv kw = sigma/3 and
 * kv kd = 8 sigma p0 / (3 (1+a) (1 + rho e)^2). Give {thetaTilde} or {k1}, and kv.
 */
export function designLfbReaction(p, { thetaTilde: tt = null, k1 = null }, kv = 1) {
  const k = k1 ?? k1ForThetaTilde(tt, p);
  const { a, e, rho } = groups(p);
  const p0 = p0Of(k, p);
  const sigma = 1 / Math.sqrt(3 * p0);
  const kd = (8 * sigma * p0) / (3 * (1 + a) * (1 + rho * e) ** 2 * kv);
  return { k1: k, kd, kv, kw: sigma / (3 * kv) };
}

/** Largest decay rate (1/s) that any gains give every linear mode: 1/sqrt(3 p0) sqrt(g/l). */
export function slowestRateBound(p, k1) {
  return 1 / Math.sqrt(3 * p0Of(k1, p)) / Math.sqrt(p.l / p.g);
}

/**
 * Coefficients (monic, highest power first, per second) of the linearised closed loop of the
 * reaction law in physical time: p0 s^3 + kv (kw p0 + kd (1+a)(1 + rho e)^2) s^2 + s + kv kw
 * in normalised time (twr.controllers.lfb_reaction.characteristic_polynomial).
 */
export function physicalPolynomial(p, gains) {
  const { a, e, rho } = groups(p);
  const { k1, kd, kv, kw } = gains;
  const p0 = p0Of(k1, p);
  const n0 = 1 + rho * e;
  const c1 = kv * (kw * p0 + kd * (1 + a) * n0 * n0);
  const w = Math.sqrt(p.g / p.l);
  return [1, (c1 / p0) * w, (1 / p0) * w * w, ((kv * kw) / p0) * w * w * w];
}
