import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as model from '../../src/js/model.js';
import { vectors, robot } from './vectors.js';
import { SAME_FORMULA, ROOTS, LEVEL_SET } from './tolerances.js';

function close(actual, expected, tol, what) {
  const scale = Math.max(1, Math.abs(expected));
  assert.ok(Math.abs(actual - expected) <= tol * scale, `${what}: ${actual} vs ${expected}`);
}

for (const name of ['paper', 'small']) {
  const entry = robot(name);
  const p = entry.params;

  test(`${name}: derived groups and linearisation as twr.params / twr.model`, () => {
    const d = model.derived(p);
    close(d.a, entry.derived.a, SAME_FORMULA, 'a');
    close(d.delta, entry.derived.delta, SAME_FORMULA, 'delta');
    close(d.b, entry.derived.b, SAME_FORMULA, 'b');
    close(d.timeScale, entry.derived.time_scale_s, SAME_FORMULA, 'time scale');
    close(d.speedScale, entry.derived.speed_scale_m_s, SAME_FORMULA, 'speed scale');
    close(d.torqueScale, entry.derived.torque_scale_Nm, SAME_FORMULA, 'torque scale');
    const { A, B } = model.linearise(p);
    entry.A.forEach((row, i) => row.forEach((v, j) => close(A[i][j], v, SAME_FORMULA, `A[${i}][${j}]`)));
    entry.B.forEach((v, i) => close(B[i], v, SAME_FORMULA, `B[${i}]`));
  });

  test(`${name}: LFB design, region levels and poles as twr.design`, () => {
    for (const e of vectors.lfb_design[name]) {
      const k1 = model.k1ForThetaTilde((e.theta_tilde_deg * Math.PI) / 180);
      close(k1, e.k1, SAME_FORMULA, `k1 at ${e.theta_tilde_deg}`);
      close((model.thetaTilde(k1) * 180) / Math.PI, e.theta_tilde_deg, SAME_FORMULA, 'theta_tilde');
      const g = model.designLfb(p, k1, e.kv);
      close(g.kd, e.kd, SAME_FORMULA, 'kd');
      close(g.kw, e.kw, SAME_FORMULA, 'kw');
      const { a } = model.derived(p);
      close(model.omega0Level(k1, a), e.omega0_level, SAME_FORMULA, 'Omega_0 level');
      close(model.omega1Level(g, a), e.omega1_level, SAME_FORMULA, 'Omega_1 level');
      const roots = model.cubicRoots(model.lfbPhysicalPolynomial(p, g));
      const scale = Math.max(...e.poles_re.map(Math.abs));
      // The design puts a triple pole at -sigma: Cardano's formula is ill-conditioned there
      // (a triple root moves by the cube root of the rounding), so compare the mean and the
      // spread loosely and the slowest-rate bound exactly.
      const mean = roots.reduce((s, r) => s + r.re, 0) / 3;
      const want = e.poles_re.reduce((s, r) => s + r, 0) / 3;
      close(mean, want, ROOTS, 'mean of the poles');
      for (const r of roots) assert.ok(Math.abs(r.re - want) <= 1e-4 * scale, `pole ${r.re} vs ${want}`);
      close(-model.slowestRateBound(p, k1), want, 1e-6, 'triple pole at the rate bound');
    }
  });

  test(`${name}: V0, V1 and the Omega_1 monitor at sampled states as twr.controllers.lfb`, () => {
    for (const law of vectors.laws[name].lfb) {
      const { a } = model.derived(p);
      law.states.forEach((s, i) => {
        const n = model.normalise(p, s, law.speed_ref[i]);
        close(model.V0(n.theta, n.thp, law.gains.k1, a), law.V0[i], SAME_FORMULA, `V0 #${i}`);
        const region = model.lfbRegion(p, law.gains, s, law.speed_ref[i]);
        close(region.V1, law.V1[i], SAME_FORMULA, `V1 #${i}`);
        assert.equal(region.certified, law.in_region[i], `in_region #${i}`);
      });
    }
  });
}

test('cubicRoots finds distinct real and complex roots', () => {
  // (s + 1)(s + 2)(s + 3) = s^3 + 6 s^2 + 11 s + 6
  const r = model.cubicRoots([1, 6, 11, 6]).map((x) => x.re);
  [-3, -2, -1].forEach((v, i) => close(r[i], v, ROOTS, 'real root'));
  // (s + 1)(s^2 + 2 s + 5): -1, -1 +- 2i
  const c = model.cubicRoots([1, 3, 7, 5]);
  c.forEach((x) => close(x.re, -1, ROOTS, 'real part'));
  assert.deepEqual(c.map((x) => Math.round(x.im * 1e9) / 1e9).sort(), [-2, 0, 2]);
});

test('a push changes the momenta as the impulse says: Mq dv = (J, J h cos theta)', () => {
  const p = robot('paper').params;
  for (const [theta, J, h] of [[0, 5, 0.38], [0.4, -12, 0.2], [-1.1, 3, 0.05]]) {
    const d = model.pushJump(p, theta, J, h);
    // Momentum conjugate to x and theta, from the kinetic energy of twr.model.energy.
    const c = Math.cos(theta);
    const px = (p.M + p.m + p.I / (p.r * p.r)) * d.dxdot + p.M * p.l * c * d.dthetadot;
    const pt = p.M * p.l * c * d.dxdot + (p.M * p.l * p.l + p.Ip) * d.dthetadot;
    close(px, J, SAME_FORMULA, 'x momentum');
    close(pt, J * h * c, SAME_FORMULA, 'theta momentum');
    // and the energy it adds equals 1/2 dv' Mq dv = 1/2 (J dxdot + J h c dthetadot) from rest.
    const e0 = model.energy(p, [0, 0, theta, 0]);
    const e1 = model.energy(p, [0, d.dxdot, theta, d.dthetadot]);
    close(e1 - e0, 0.5 * (J * d.dxdot + J * h * c * d.dthetadot), SAME_FORMULA, 'energy');
  }
});

// The region the phase plane draws (omega0Boundary / omega1Slice, through omega0RateBound and
// omega1RateInterval) against the Python library's V0 and V1 on (theta, thetadot) grids.
for (const grid of vectors.region_grids) {
  const p = grid.params;
  // the certified tilt, where the guard stops the law (inside theta_tilde)
  const tt = grid.certified_tilt_rad;
  test(`${grid.robot}: the page's certified tilt is the library's`, () => {
    close(model.certifiedTilt(p, grid.gains.k1), tt, SAME_FORMULA, 'certified tilt');
    assert.ok(tt < model.thetaTilde(grid.gains.k1), 'inside the singularity');
  });
  // A point this close to a level (relative) may round to either side of it in two languages.
  const onEdge = (v, level) => Math.abs(v - level) <= SAME_FORMULA * Math.max(1, level);

  test(`${grid.robot}: the drawn Omega_0 encloses the grid points where Python's V0 < level`, () => {
    let inside = 0;
    let checked = 0;
    grid.theta.forEach((th, i) => {
      if (onEdge(grid.V0[i], grid.omega0_level)) return;
      const py = Math.abs(th) < tt && grid.V0[i] < grid.omega0_level;
      const bound = model.omega0RateBound(p, grid.gains.k1, th);
      const js = bound !== null && Math.abs(grid.thetadot[i]) < bound;
      assert.equal(js, py, `theta ${th}, thetadot ${grid.thetadot[i]}: page ${js}, library ${py}`);
      inside += py ? 1 : 0;
      checked += 1;
    });
    // the grid straddles the region: both answers occur often
    assert.ok(inside > 100 && checked - inside > 100, `${inside} inside of ${checked}`);
    // and the drawn boundary lies on the level set of V0
    const { a, timeScale } = model.derived(p);
    for (const [th, rate] of model.omega0Boundary(p, grid.gains.k1, 61)) {
      close(model.V0(th, rate * timeScale, grid.gains.k1, a), grid.omega0_level, LEVEL_SET, `V0 on the boundary at ${th}`);
    }
  });

  for (const slice of grid.slices) {
    test(`${grid.robot}: the drawn Omega_1 slice at speed error ${slice.speed_error} encloses Python's V1 < K`, () => {
      let inside = 0;
      let checked = 0;
      grid.theta.forEach((th, i) => {
        if (onEdge(slice.V1[i], grid.omega1_level)) return;
        const py = Math.abs(th) < tt && slice.V1[i] < grid.omega1_level;
        const iv = model.omega1RateInterval(p, grid.gains, slice.speed_error, th);
        const js = iv !== null && grid.thetadot[i] > iv[0] && grid.thetadot[i] < iv[1];
        assert.equal(js, py, `theta ${th}, thetadot ${grid.thetadot[i]}: page ${js}, library ${py}`);
        inside += py ? 1 : 0;
        checked += 1;
      });
      assert.ok(inside > 20 && checked - inside > 100, `${inside} inside of ${checked}`);
      const slicePts = model.omega1Slice(p, grid.gains, slice.speed_error, 61);
      assert.ok(slicePts.length > 5, 'the slice is drawn');
      const { a, timeScale } = model.derived(p);
      for (const [th, lo, hi] of slicePts) {
        for (const rate of [lo, hi]) {
          close(model.V1(slice.speed_error, th, rate * timeScale, grid.gains, a, 0), grid.omega1_level,
            LEVEL_SET, `V1 on the slice edge at ${th}`);
        }
      }
    });
  }
}
