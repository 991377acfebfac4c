// LQR gain of the page: the continuous-time algebraic Riccati equation
//   A'P + P A - P B R^-1 B' P + Q = 0
// for the reduced linearisation on z = (xdot - xdot_ref, theta, thetadot), the feedback state of
// twr.controllers.lqr. The page solves it because the user changes the robot and the weights
// live; a table of precomputed gains could not cover that. Method: the matrix sign function of
// the Hamiltonian (Newton iteration with determinant scaling) gives P from the stable invariant
// subspace, and two Newton-Kleinman steps polish it to full precision. The unit tests compare
// K, P and the closed-loop eigenvalues with python-control's solver (test/vectors/web.json).

import { cubicRoots, linearise } from './model.js';

const SIGN_TOL = 1e-13;
const SIGN_MAX_ITER = 100;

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

/** Solve A X = B (A n x n, B n x m) by Gaussian elimination with partial pivoting; null if singular. */
export function solve(A, B) {
  const n = A.length;
  const m = B[0].length;
  const M = A.map((row, i) => [...row, ...B[i]]);
  const scale = Math.max(...A.flat().map(Math.abs)) || 1;
  for (let col = 0; col < n; col++) {
    let piv = col;
    for (let i = col + 1; i < n; i++) if (Math.abs(M[i][col]) > Math.abs(M[piv][col])) piv = i;
    if (!(Math.abs(M[piv][col]) > 1e-14 * scale)) return null;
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
  const x = solve(L, rhs);
  if (!x) return null;
  const X = zeros(n, n);
  for (let i = 0; i < n; i++) for (let j = 0; j < n; j++) X[i][j] = x[i * n + j][0];
  return X;
}

/**
 * Solve the CARE for (A n x n, B n-vector, Q n x n, scalar R > 0). Returns {ok, P, K, message}
 * with K the row gain R^-1 B'P (u = -K z). ok is false, with a message, when there is no
 * stabilising solution (the Hamiltonian has eigenvalues on the imaginary axis).
 */
export function care(A, B, Q, R) {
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
    const Zinv = solve(Z, I2);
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
  const fail = { ok: false, P: null, K: null, message: 'no stabilising LQR gain for these weights (is the speed weight 0?)' };
  if (!converged) return fail;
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
  let P = solve(matmul(Nt, Nm), matmul(Nt, Mm));
  if (!P) return fail;
  // Newton-Kleinman polish: K = R^-1 B'P, (A - BK)'P+ + P+(A - BK) = -(Q + K'RK).
  for (let it = 0; it < 3; it++) {
    P = P.map((row, i) => row.map((v, j) => 0.5 * (v + P[j][i])));
    const K = B.reduce((acc, b, k) => acc.map((v, j) => v + (b * P[k][j]) / R), new Array(n).fill(0));
    const F = A.map((row, i) => row.map((v, j) => v - B[i] * K[j]));
    const C = Q.map((row, i) => row.map((v, j) => v + R * K[i] * K[j]));
    const next = lyapunov(F, C);
    if (!next) return fail;
    P = next;
  }
  P = P.map((row, i) => row.map((v, j) => 0.5 * (v + P[j][i])));
  const K = B.reduce((acc, b, k) => acc.map((v, j) => v + (b * P[k][j]) / R), new Array(n).fill(0));
  return { ok: true, P, K, message: '' };
}

/** (A 3x3, B 3) of the linearisation on z = (xdot - xdot_ref, theta, thetadot). */
export function reducedLinearisation(p) {
  const { A, B } = linearise(p);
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
 * LQR of the page: Q = diag(q) on z (units (m/s)^-2, rad^-2, (rad/s)^-2), R = r (1/(N m)^2).
 * Returns {ok, K, P, eig, message}; ok is false when no stabilising gain exists.
 */
export function lqrGain(p, q, r) {
  const { A, B } = reducedLinearisation(p);
  const Q = [[q[0], 0, 0], [0, q[1], 0], [0, 0, q[2]]];
  const sol = care(A, B, Q, r);
  if (!sol.ok) return { ...sol, eig: null };
  const F = A.map((row, i) => row.map((v, j) => v - B[i] * sol.K[j]));
  const eig = eig3(F);
  const scale = Math.max(...eig.map((e) => Math.hypot(e.re, e.im)));
  if (!(eig.every((e) => e.re < -1e-9 * scale) && sol.K.every(Number.isFinite))) {
    return { ok: false, K: null, P: null, eig, message: 'no stabilising LQR gain for these weights (is the speed weight 0?)' };
  }
  return { ok: true, K: sol.K, P: sol.P, eig, message: '' };
}
