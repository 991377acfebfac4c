import { test } from 'node:test';
import assert from 'node:assert/strict';
import { lqrGain, care, reducedLinearisation } from '../../src/js/lqr.js';
import { vectors, robot } from './vectors.js';
import { RICCATI, ROOTS } from './tolerances.js';

function close(actual, expected, tol, what) {
  const scale = Math.max(1, Math.abs(expected));
  assert.ok(Math.abs(actual - expected) <= tol * scale, `${what}: ${actual} vs ${expected}`);
}

for (const name of ['paper', 'small']) {
  const p = robot(name).params;
  for (const entry of vectors.lqr[name]) {
    const stabilising = entry.eig_re.every((re) => re < -1e-9);
    test(`LQR ${name} q=${entry.q} r=${entry.r}: ${stabilising ? 'K, P, eigenvalues as python-control' : 'refused (no stabilising gain)'}`, () => {
      const sol = lqrGain(p, entry.q, entry.r);
      if (!stabilising) {
        assert.equal(sol.ok, false);
        assert.match(sol.message, /no stabilising/);
        return;
      }
      assert.ok(sol.ok, sol.message);
      const kScale = Math.max(...entry.K.map(Math.abs));
      entry.K.forEach((k, i) => assert.ok(Math.abs(sol.K[i] - k) <= RICCATI * kScale, `K[${i}] ${sol.K[i]} vs ${k}`));
      const pScale = Math.max(...entry.P.flat().map(Math.abs));
      entry.P.forEach((row, i) => row.forEach((v, j) =>
        assert.ok(Math.abs(sol.P[i][j] - v) <= RICCATI * pScale, `P[${i}][${j}]`)));
      const eScale = Math.max(...entry.eig_re.map(Math.abs));
      const re = sol.eig.map((e) => e.re).sort((a, b) => a - b);
      const want = [...entry.eig_re].sort((a, b) => a - b);
      want.forEach((w, i) => assert.ok(Math.abs(re[i] - w) <= ROOTS * eScale + RICCATI * eScale, `eig ${re[i]} vs ${w}`));
    });
  }
}

test('Riccati residual of the solution is at rounding level', () => {
  const p = robot('paper').params;
  const { A, B } = reducedLinearisation(p);
  const Q = [[3, 0, 0], [0, 40, 0], [0, 0, 2]];
  const R = 0.05;
  const { ok, P } = care(A, B, Q, R);
  assert.ok(ok);
  let worst = 0;
  let size = 0;
  for (let i = 0; i < 3; i++) {
    for (let j = 0; j < 3; j++) {
      let atp = 0;
      let pbbp = 0;
      for (let k = 0; k < 3; k++) atp += A[k][i] * P[k][j] + P[i][k] * A[k][j];
      const pb = (v) => P[v].reduce((s, x, k) => s + x * B[k], 0);
      pbbp = (pb(i) * pb(j)) / R;
      const res = atp - pbbp + Q[i][j];
      worst = Math.max(worst, Math.abs(res));
      size = Math.max(size, Math.abs(atp), Math.abs(pbbp), Math.abs(Q[i][j]));
    }
  }
  assert.ok(worst <= 1e-9 * size, `residual ${worst} of terms ${size}`);
});
