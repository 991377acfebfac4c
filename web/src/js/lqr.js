// LQR gain of the page: the continuous-time algebraic Riccati equation
//   A'P + P A - P B R^-1 B' P + Q = 0
// for the reduced linearisation on z = (xdot - xdot_ref, theta, thetadot), the feedback state of
// twr.controllers.lqr. The page solves it because the user changes the robot and the weights
// live; a table of precomputed gains could not cover that. Method: the matrix sign function of
// the Hamiltonian (Newton iteration with determinant scaling) gives P from the stable invariant
// subspace, and two Newton-Kleinman steps polish it to full precision. The unit tests compare
// K, P and the closed-loop eigenvalues with python-control's solver (test/vectors/web.json).

import { DEFAULTS } from './generated.js';
import { cubicRoots, derived, linearise } from './model.js';

const SIGN_TOL = 1e-13;
const SIGN_MAX_ITER = 100;
/** Newton-Kleinman stops when K changes by less than this, relative (rounding level). */
const NK_TOL = 1e-15;
/** Newton-Kleinman from a pole-placement gain converges monotonically but, far from the
 * solution, only about a factor 2 per step: enough steps for weights spread over 1e16. */
const NK_MAX_ITER = 200;
/** A Riccati solution is used when its residual is below this, relative to its largest term;
 * otherwise the gain comes from the symmetric root locus (rootLocusGain). */
const RESIDUAL_OK = 1e-10;

function zeros(n, m) {
  return Array.from({ length: n }, () => new Array(m).fill(0));
}

function identity(n) {
  const I = zeros(n, n);
  for (let i = 0; i < n; i++) I[i][i] = 1;
  return I;
}

function matmul(A, B) {
  const n = A.length;
  const k = B.length;
  const m = B[0].length;
  const C = zeros(n, m);
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < m; j++) {
      let s = 0;
      for (let t = 0; t < k; t++) s += A[i][t] * B[t][j];
      C[i][j] = s;
    }
  }
  return C;
}

function transpose(A) {
  return A[0].map((_, j) => A.map((row) => row[j]));
}

/** Solve A X = B (A n x n, B n x m) by Gaussian elimination with partial pivoting; null if
 * singular: a pivot at or below rel times the largest |entry| (rel = 1e-14 by default; the
 * Riccati steps pass 0 and check their results instead, as their matrices mix scales). */
export function solve(A, B, rel = 1e-14) {
  const n = A.length;
  const m = B[0].length;
  const M = A.map((row, i) => [...row, ...B[i]]);
  const scale = Math.max(...A.flat().map(Math.abs)) || 1;
  for (let col = 0; col < n; col++) {
    let piv = col;
    for (let i = col + 1; i < n; i++) if (Math.abs(M[i][col]) > Math.abs(M[piv][col])) piv = i;
    if (!(Math.abs(M[piv][col]) > rel * scale)) return null;
    [M[col], M[piv]] = [M[piv], M[col]];
    for (let i = 0; i < n; i++) {
      if (i === col) continue;
      const f = M[i][col] / M[col][col];
      if (f === 0) continue;
      for (let j = col; j < n + m; j++) M[i][j] -= f * M[col][j];
    }
  }
  return M.map((row, i) => row.slice(n).map((v) => v / M[i][i]));
}

function determinant(A) {
  const n = A.length;
  const M = A.map((row) => [...row]);
  let det = 1;
  for (let col = 0; col < n; col++) {
    let piv = col;
    for (let i = col + 1; i < n; i++) if (Math.abs(M[i][col]) > Math.abs(M[piv][col])) piv = i;
    if (M[piv][col] === 0) return 0;
    if (piv !== col) {
      [M[col], M[piv]] = [M[piv], M[col]];
      det = -det;
    }
    det *= M[col][col];
    for (let i = col + 1; i < n; i++) {
      const f = M[i][col] / M[col][col];
      for (let j = col; j < n; j++) M[i][j] -= f * M[col][j];
    }
  }
  return det;
}

function norm1(A) {
  let best = 0;
  for (let j = 0; j < A[0].length; j++) {
    let s = 0;
    for (let i = 0; i < A.length; i++) s += Math.abs(A[i][j]);
    best = Math.max(best, s);
  }
  return best;
}

/** Solve the Lyapunov equation F'X + X F = -C (n x n) through its Kronecker form. */
function lyapunov(F, C) {
  const n = F.length;
  const N = n * n;
  const L = zeros(N, N);
  const rhs = zeros(N, 1);
  // (F' X + X F)_{ij} = sum_k F_ki X_kj + X_ik F_kj; unknown X_ab at index a*n+b.
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      const row = i * n + j;
      for (let k = 0; k < n; k++) {
        L[row][k * n + j] += F[k][i];
        L[row][i * n + k] += F[k][j];
      }
      rhs[row][0] = -C[i][j];
    }
  }
  const x = solve(L, rhs, 0);
  if (!x) return null;
  const X = zeros(n, n);
  for (let i = 0; i < n; i++) for (let j = 0; j < n; j++) X[i][j] = x[i * n + j][0];
  return X;
}

/** Newton-Kleinman steps from the gain K (must be stabilising): P solves
 * (A - BK)'P + P(A - BK) = -(Q + K'RK), then K = R^-1 B'P; until K stops changing. */
function newtonKleinman(A, B, Q, R, K0, maxIter) {
  const n = A.length;
  let K = K0;
  let P = null;
  for (let it = 0; it < maxIter; it++) {
    const F = A.map((row, i) => row.map((v, j) => v - B[i] * K[j]));
    const C = Q.map((row, i) => row.map((v, j) => v + R * K[i] * K[j]));
    const next = lyapunov(F, C);
    if (!next || !next.flat().every(Number.isFinite)) return null;
    P = next.map((row, i) => row.map((v, j) => 0.5 * (v + next[j][i])));
    const Kn = B.reduce((acc, b, k) => acc.map((v, j) => v + (b * P[k][j]) / R), new Array(n).fill(0));
    const change = Math.max(...Kn.map((v, i) => Math.abs(v - K[i])));
    K = Kn;
    if (change <= NK_TOL * Math.max(...K.map(Math.abs))) break;
  }
  return { P, K };
}

/** The stable invariant subspace of the Hamiltonian by its matrix sign function: P, or null
 * when the iteration does not converge. */
function signFunctionRiccati(A, B, Q, R) {
  const n = A.length;
  const Bc = B.map((b) => [b]);
  const S = matmul(Bc, transpose(Bc)).map((row) => row.map((v) => v / R));
  const H = zeros(2 * n, 2 * n);
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      H[i][j] = A[i][j];
      H[i][j + n] = -S[i][j];
      H[i + n][j] = -Q[i][j];
      H[i + n][j + n] = -A[j][i];
    }
  }
  let Z = H;
  let converged = false;
  const I2 = identity(2 * n);
  for (let it = 0; it < SIGN_MAX_ITER; it++) {
    const Zinv = solve(Z, I2, 0);
    if (!Zinv) break;
    const det = Math.abs(determinant(Z));
    const c = det > 0 && Number.isFinite(det) ? det ** (-1 / (2 * n)) : 1;
    const next = Z.map((row, i) => row.map((v, j) => 0.5 * (c * v + Zinv[i][j] / c)));
    const change = norm1(next.map((row, i) => row.map((v, j) => v - Z[i][j])));
    Z = next;
    if (!Z.flat().every(Number.isFinite)) break;
    if (change <= SIGN_TOL * norm1(Z)) {
      converged = true;
      break;
    }
  }
  if (!converged) return null;
  // (sign(H) + I) [I; P] = 0  =>  [W12; W22 + I] P = -[W11 + I; W21], in the least-squares sense.
  const Nm = zeros(2 * n, n);
  const Mm = zeros(2 * n, n);
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      Nm[i][j] = Z[i][j + n];
      Nm[i + n][j] = Z[i + n][j + n] + (i === j ? 1 : 0);
      Mm[i][j] = -(Z[i][j] + (i === j ? 1 : 0));
      Mm[i + n][j] = -Z[i + n][j];
    }
  }
  const Nt = transpose(Nm);
  return solve(matmul(Nt, Nm), matmul(Nt, Mm));
}

/** The gain of a single-input 3-state system that puts the closed-loop characteristic
 * polynomial at s^3 + c[0] s^2 + c[1] s + c[2] (Ackermann's formula), or null. */
function ackermann(A, B, c) {
  const A2 = matmul(A, A);
  const A3 = matmul(A2, A);
  const I3 = identity(3);
  const phi = A3.map((row, i) => row.map((v, j) => v + c[0] * A2[i][j] + c[1] * A[i][j] + c[2] * I3[i][j]));
  const AB = A.map((row) => row.reduce((acc, v, k) => acc + v * B[k], 0));
  const A2B = A.map((row) => row.reduce((acc, v, k) => acc + v * AB[k], 0));
  const ctrb = [0, 1, 2].map((i) => [B[i], AB[i], A2B[i]]);
  // K = e3' ctrb^-1 phi(A): solve ctrb' y = e3, K = y' phi
  const y = solve(transpose(ctrb), [[0], [0], [1]], 0);
  if (!y) return null;
  return [0, 1, 2].map((j) => y.reduce((acc, yi, i) => acc + yi[0] * phi[i][j], 0));
}

/** A stabilising gain: the closed-loop poles at -w, -2w, -3w, w the largest open-loop
 * |eigenvalue| (at least 1). */
function placementGain(A, B) {
  const w = Math.max(1, ...eig3(A).map((e) => Math.hypot(e.re, e.im)));
  // (s + w)(s + 2w)(s + 3w) = s^3 + 6w s^2 + 11w^2 s + 6w^3
  return ackermann(A, B, [6 * w, 11 * w * w, 6 * w * w * w]);
}

// Complex numbers as [re, im], for the roots of the symmetric root locus.
const cmul = (a, b) => [a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]];
const cdiv = (a, b) => {
  const d = b[0] * b[0] + b[1] * b[1];
  return [(a[0] * b[0] + a[1] * b[1]) / d, (a[1] * b[0] - a[0] * b[1]) / d];
};
const csqrt = ([re, im]) => {
  const m = Math.hypot(re, im);
  const r = Math.sqrt((m + re) / 2);
  const i = Math.sign(im || 1) * Math.sqrt(Math.max(0, (m - re) / 2));
  return [r, i];
};

/** Polish a root x of the monic cubic [1, b, c, d] by Newton steps (complex). */
function polishRoot([, b, c, d], x) {
  let z = x;
  for (let it = 0; it < 8; it++) {
    const z2 = cmul(z, z);
    const f = [z2[0] * z[0] - z2[1] * z[1] + b * z2[0] + c * z[0] + d, z2[0] * z[1] + z2[1] * z[0] + b * z2[1] + c * z[1]];
    const df = [3 * z2[0] + 2 * b * z[0] + c, 3 * z2[1] + 2 * b * z[1]];
    if (df[0] === 0 && df[1] === 0) break;
    const step = cdiv(f, df);
    z = [z[0] - step[0], z[1] - step[1]];
    if (Math.hypot(step[0], step[1]) <= 1e-16 * Math.hypot(z[0], z[1])) break;
  }
  return z;
}

/**
 * Roots [re, im] of the monic cubic [1, c2, c1, c0]: the largest by Cardano and Newton, the
 * other two from the deflated quadratic w^2 + beta w + gamma with gamma = -c0/W1 and
 * beta = (gamma - c1)/W1 (Vieta, no cancellation when W1 dominates), so that roots spread over
 * many decades, or a double root (the paper's robot at Q = 1e8, R = 1e-8), keep their digits.
 */
function symmetricRoots(poly) {
  const all = cubicRoots(poly);
  const big = all.reduce((m, r) => (Math.hypot(r.re, r.im) > Math.hypot(m.re, m.im) ? r : m));
  const W1 = polishRoot(poly, [big.re, big.im]);
  if (W1[1] !== 0 || W1[0] === 0) return all.map((r) => polishRoot(poly, [r.re, r.im]));
  const [, , c1, c0] = poly;
  const gamma = -c0 / W1[0];
  const beta = (gamma - c1) / W1[0];
  const disc = beta * beta - 4 * gamma;
  if (disc >= 0) {
    const qq = -0.5 * (beta + Math.sign(beta || 1) * Math.sqrt(disc));
    return [W1, [qq, 0], [qq !== 0 ? gamma / qq : 0, 0]];
  }
  const im = 0.5 * Math.sqrt(-disc);
  return [W1, [-0.5 * beta, im], [-0.5 * beta, -im]];
}

/**
 * LQR of a single-input 3-state system with diagonal Q by the symmetric root locus
 * (Chang-Letov): the optimal closed-loop poles are the stable roots of
 *   a(s) a(-s) + (1/R) sum_i Q_ii N_i(s) N_i(-s),
 * a(s) = det(sI - A), N(s) = adj(sI - A) B. That is a cubic in w = s^2, whose roots span as
 * many decades as the poles do, where the Hamiltonian's sign function and Newton-Kleinman
 * lose precision (a 1 mm robot: poles from -1 to -2e9 1/s). The gain places those poles.
 * Returns K or null.
 */
export function rootLocusGain(A, B, q, R) {
  const tr = A[0][0] + A[1][1] + A[2][2];
  const minors =
    A[0][0] * A[1][1] - A[0][1] * A[1][0] + A[0][0] * A[2][2] - A[0][2] * A[2][0] + A[1][1] * A[2][2] - A[1][2] * A[2][1];
  const al = [-tr, minors, -determinant(A)]; // a(s) = s^3 + al0 s^2 + al1 s + al2
  const AB = A.map((row) => row.reduce((acc, v, k) => acc + v * B[k], 0));
  const A2B = A.map((row) => row.reduce((acc, v, k) => acc + v * AB[k], 0));
  // N(s) = s^2 B + s (AB + al0 B) + (A^2 B + al0 AB + al1 B)
  const n2 = B;
  const n1 = B.map((b, i) => AB[i] + al[0] * b);
  const n0 = B.map((b, i) => A2B[i] + al[0] * AB[i] + al[1] * b);
  // Delta(w) = -w (w + al1)^2 + (al0 w + al2)^2 + (1/R) sum q_i [(n2_i w + n0_i)^2 - n1_i^2 w]
  // as -(w^3 + c2 w^2 + c1 w + c0)
  let c2 = 2 * al[1] - al[0] * al[0];
  let c1 = al[1] * al[1] - 2 * al[0] * al[2];
  let c0 = -al[2] * al[2];
  for (let i = 0; i < 3; i++) {
    c2 -= (q[i] * n2[i] * n2[i]) / R;
    c1 -= (q[i] * (2 * n2[i] * n0[i] - n1[i] * n1[i])) / R;
    c0 -= (q[i] * n0[i] * n0[i]) / R;
  }
  const poly = [1, c2, c1, c0];
  const poles = symmetricRoots(poly).map((w) => {
    const s = csqrt(w);
    return s[0] > 0 ? [-s[0], -s[1]] : s;
  });
  if (!poles.every((s) => s[0] < 0 && Number.isFinite(s[0]) && Number.isFinite(s[1]))) return null;
  // (s - p1)(s - p2)(s - p3): real coefficients for real or conjugate poles
  const sum = poles.reduce((acc, s) => [acc[0] + s[0], acc[1] + s[1]], [0, 0]);
  const pair = cmul(poles[0], poles[1]);
  const pairs = [pair[0] + cmul(poles[0], poles[2])[0] + cmul(poles[1], poles[2])[0]];
  const prod = cmul(pair, poles[2]);
  const K = ackermann(A, B, [-sum[0], pairs[0], -prod[0]]);
  return K && K.every(Number.isFinite) ? K : null;
}

/**
 * Solve the CARE for (A n x n, B n-vector, Q n x n, scalar R > 0). Returns {ok, P, K, message}
 * with K the row gain R^-1 B'P (u = -K z). The sign function of the Hamiltonian gives a first
 * P; Newton-Kleinman steps polish it (or, when the sign iteration fails on a badly scaled
 * problem, start from a pole-placement gain for n = 3). ok is false when neither converges.
 */
export function care(A, B, Q, R) {
  const n = A.length;
  const fail = { ok: false, P: null, K: null, message: 'the Riccati equation could not be solved for these weights' };
  let P = signFunctionRiccati(A, B, Q, R);
  let sol = null;
  if (P && P.flat().every(Number.isFinite)) {
    P = P.map((row, i) => row.map((v, j) => 0.5 * (v + P[j][i])));
    const K0 = B.reduce((acc, b, k) => acc.map((v, j) => v + (b * P[k][j]) / R), new Array(n).fill(0));
    if (isStabilising(A, B, K0)) sol = newtonKleinman(A, B, Q, R, K0, 8);
  }
  if (!sol && n === 3) {
    const K0 = placementGain(A, B);
    if (K0 && K0.every(Number.isFinite)) sol = newtonKleinman(A, B, Q, R, K0, NK_MAX_ITER);
  }
  if (!sol || !sol.K.every(Number.isFinite)) return fail;
  return { ok: true, P: sol.P, K: sol.K, message: '' };
}

/** Riccati residual A'P + PA - PBR^-1B'P + Q of a solution, relative to its largest term. */
function residual(A, B, Q, R, P) {
  let worst = 0;
  let size = 0;
  const n = A.length;
  const pb = P.map((row) => row.reduce((acc, v, k) => acc + v * B[k], 0));
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      let atp = 0;
      for (let k = 0; k < n; k++) atp += A[k][i] * P[k][j] + P[i][k] * A[k][j];
      const quad = (pb[i] * pb[j]) / R;
      worst = Math.max(worst, Math.abs(atp - quad + Q[i][j]));
      size = Math.max(size, Math.abs(atp), Math.abs(quad), Math.abs(Q[i][j]));
    }
  }
  return size > 0 ? worst / size : worst;
}

function isStabilising(A, B, K) {
  if (A.length !== 3 || !K.every(Number.isFinite)) return K.every(Number.isFinite);
  const F = A.map((row, i) => row.map((v, j) => v - B[i] * K[j]));
  return eig3(F).every((e) => e.re < 0);
}

/** (A 3x3, B 3) of the plant's linearisation on z = (xdot - xdot_ref, theta, thetadot). */
export function reducedLinearisation(p, plant = 'paper') {
  const { A, B } = linearise(p, plant);
  const keep = [1, 2, 3];
  return { A: keep.map((i) => keep.map((j) => A[i][j])), B: keep.map((i) => B[i]) };
}

/** Eigenvalues {re, im} of a 3x3 matrix from its characteristic polynomial. */
export function eig3(F) {
  const tr = F[0][0] + F[1][1] + F[2][2];
  const minors =
    F[0][0] * F[1][1] - F[0][1] * F[1][0] +
    F[0][0] * F[2][2] - F[0][2] * F[2][0] +
    F[1][1] * F[2][2] - F[1][2] * F[2][1];
  return cubicRoots([1, -tr, minors, -determinant(F)]);
}

/**
 * The default LQR weights of a robot (twr.design.lqr_default_weights): Bryson's rule on the
 * robot's own scales, its speed scale sqrt(g l), the default certified tilt, its natural pitch
 * rate sqrt(g/l) and its torque scale M g r each cost 1. Returns {q: [3], r} in (m/s)^-2,
 * rad^-2, (rad/s)^-2 and (N m)^-2.
 */
export function defaultLqrWeights(p) {
  const d = derived(p);
  const tilt = (DEFAULTS.theta_tilde_deg * Math.PI) / 180;
  const scales = [d.speedScale, tilt, 1 / d.timeScale];
  return { q: scales.map((s) => 1 / (s * s)), r: 1 / (d.torqueScale * d.torqueScale) };
}

/**
 * LQR of the page: Q = diag(q) on z (units (m/s)^-2, rad^-2, (rad/s)^-2), R = r (1/(N m)^2).
 * Returns {ok, K, P (null when the root locus gave K), eig, message}; ok is false, with the
 * cause, when no stabilising gain
 * exists (Q speed = 0 leaves the speed, an integrator, out of the cost) or the solver cannot
 * reach one. The equation is solved in the robot's normalised units (speed sqrt(g l), time
 * sqrt(l/g), torque M g r) with R scaled to 1, where robots of every size are alike; the
 * gain is mapped back. plant: 'paper' (eqs. 1-2) or 'reaction', whose linearisation it is
 * designed on (LQRController.lqr(..., plant=)).
 */
export function lqrGain(p, q, r, plant = 'paper') {
  if (!(q[0] > 0)) {
    return { ok: false, K: null, P: null, eig: null, message: NO_SPEED_WEIGHT };
  }
  const { A, B } = reducedLinearisation(p, plant);
  const d = derived(p);
  const S = [d.speedScale, 1, 1 / d.timeScale]; // z = diag(S) zn
  const T = d.timeScale;
  const U = d.torqueScale;
  const Rn = r * U * U;
  const An = A.map((row, i) => row.map((v, j) => (T * v * S[j]) / S[i]));
  const Bn = B.map((v, i) => (T * U * v) / S[i]);
  const Qn = [0, 1, 2].map((i) => [0, 1, 2].map((j) => (i === j ? (q[i] * S[i] * S[i]) / Rn : 0)));
  const sol = care(An, Bn, Qn, 1);
  let Kn = null;
  let P = null;
  if (sol.ok && residual(An, Bn, Qn, 1, sol.P) <= RESIDUAL_OK) {
    Kn = sol.K;
    // z'Pz = T Rn zn' Pn zn (the cost in physical time, with the R scaling undone)
    P = sol.P.map((row, i) => row.map((v, j) => (T * Rn * v) / (S[i] * S[j])));
  } else {
    Kn = rootLocusGain(An, Bn, [Qn[0][0], Qn[1][1], Qn[2][2]], 1);
  }
  const K = Kn ? Kn.map((k, j) => (U * k) / S[j]) : null;
  if (!K || !K.every(Number.isFinite)) {
    return { ok: false, K: null, P: null, eig: null, message: numericalFailure(q, r) };
  }
  const F = A.map((row, i) => row.map((v, j) => v - B[i] * K[j]));
  const eig = eig3(F);
  const scale = Math.max(...eig.map((e) => Math.hypot(e.re, e.im)));
  if (!eig.every((e) => e.re < -DEFAULTS.lqr_stable_margin * scale)) {
    return { ok: false, K: null, P: null, eig, message: numericalFailure(q, r) };
  }
  return { ok: true, K, P, eig, message: '' };
}

const NO_SPEED_WEIGHT =
  'Q speed must be > 0: without a weight on the speed error the speed (an integrator) is left out of the cost and no LQR gain stabilises it';

function numericalFailure(q, r) {
  const w = [...q.filter((v) => v > 0), r];
  const decades = Math.log10(Math.max(...w) / Math.min(...w));
  return `no stabilising LQR gain could be computed: the weights span ${decades.toFixed(0)} decades for this robot; bring Q and R closer together`;
}
