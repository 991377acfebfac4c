// The page's reaction-plant mathematics (reaction.js, model.js and lqr.js with plant 'reaction')
// and its simulation through the WebAssembly engine, against the Python library's vectors
// (web/tools/reaction_vectors.py, key "reaction" of web/test/vectors/web.json).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as reaction from '../../src/js/reaction.js';
import * as model from '../../src/js/model.js';
import { lqrGain } from '../../src/js/lqr.js';
import { Simulation } from '../../src/js/sim.js';
import { SIM } from '../../src/js/engine.js';
import { FALL_ANGLE } from '../../src/js/scenario.js';
import { DEFAULTS } from '../../src/js/generated.js';
import { loadEngine } from './engine.js';
import { vectors } from './vectors.js';
import { LEVEL_SET, RICCATI, ROOTS, SAME_FORMULA, SIM_VS_PYTHON } from './tolerances.js';

const engine = await loadEngine();
const R = vectors.reaction;
const DEG = Math.PI / 180;

function close(actual, expected, tol, what) {
  const scale = Math.max(1, Math.abs(expected));
  assert.ok(Math.abs(actual - expected) <= tol * scale, `${what}: ${actual} vs ${expected}`);
}

test('the page takes the reaction plant\'s default tilt and guard from the library', () => {
  assert.equal(DEFAULTS.reaction_theta_tilde_deg, R.default_theta_tilde_deg);
  assert.equal(DEFAULTS.singular_guard, R.singular_guard);
  assert.equal(DEFAULTS.plant, 'paper');
});

for (const [name, entry] of Object.entries(R.robots)) {
  const p = entry.params;

  test(`${name}: rho and the reaction plant's linearisation as twr.model.linearise`, () => {
    close(reaction.groups(p).rho, entry.rho, SAME_FORMULA, 'rho');
    const { A, B } = model.linearise(p, 'reaction');
    entry.A.forEach((row, i) => row.forEach((v, j) => close(A[i][j], v, SAME_FORMULA, `A[${i}][${j}]`)));
    entry.B.forEach((v, i) => close(B[i], v, SAME_FORMULA, `B[${i}]`));
    // the reaction changes B: the paper plant's differs
    const paper = model.linearise(p, 'paper');
    assert.ok(Math.abs(paper.B[3] - B[3]) > 1e-6 * Math.abs(B[3]), 'B differs from the paper plant');
  });

  test(`${name}: design_lfb_reaction by the singularity angle and by k1 (one port)`, () => {
    const d = entry.design;
    close(reaction.thetaTildeRangeDeg(p).low, d.theta_tilde_low_deg, SAME_FORMULA, 'lower end of theta_tilde');
    assert.ok(d.by_theta_tilde.length >= 6 && d.by_k1.length >= 5, 'designs on both sides of 90 degrees');
    const check = (e, g) => {
      for (const k of ['k1', 'kd', 'kv', 'kw']) close(g[k], e[k], SAME_FORMULA, `${k}`);
      close(reaction.thetaTilde(g.k1, p), e.theta_tilde_rad, SAME_FORMULA, 'singularity');
      close(reaction.certifiedTilt(g.k1, p), e.certified_tilt_rad, SAME_FORMULA, 'certified tilt');
      close(model.certifiedTilt(p, g.k1, 'reaction'), e.certified_tilt_rad, SAME_FORMULA, 'certified tilt');
      close(reaction.omega0Level(g.k1, p), e.omega0_level, SAME_FORMULA, 'Omega_0 level');
      close(model.omega1LevelOf(p, g, 'reaction'), e.omega1_level, SAME_FORMULA, 'Omega_1 level');
      close(reaction.slowestRateBound(p, g.k1), e.slowest_rate_bound, SAME_FORMULA, 'rate bound');
      // the triple pole at the rate bound (Cardano is ill-conditioned at a triple root)
      const roots = model.cubicRoots(reaction.physicalPolynomial(p, g));
      const mean = roots.reduce((s, r) => s + r.re, 0) / 3;
      const want = e.poles_re.reduce((s, r) => s + r, 0) / 3;
      close(mean, want, ROOTS, 'mean of the poles');
      close(-e.slowest_rate_bound, want, 1e-6, 'triple pole at the bound');
    };
    for (const e of d.by_theta_tilde) {
      check(e, reaction.designLfbReaction(p, { thetaTilde: e.theta_tilde_deg * DEG }, e.kv));
      close(reaction.thetaTilde(e.k1, p) / DEG, e.theta_tilde_deg, 1e-9, 'the singularity sits at the angle');
    }
    for (const e of d.by_k1) check(e, reaction.designLfbReaction(p, { k1: e.k1 }, 1));
    for (const r of d.refused) {
      assert.ok(Number.isNaN(reaction.k1ForThetaTilde(r.theta_tilde_deg * DEG, p)), `${r.theta_tilde_deg} refused`);
      assert.match(r.message, new RegExp(`\\(${reaction.thetaTildeRangeDeg(p).low.toPrecision(4)}, 180\\)`));
    }
  });

  test(`${name}: P, mu, V0, V1, the Omega_1 monitor and the torque of the wasm law at sampled states`, () => {
    const robot = engine.robot(0);
    for (const law of entry.laws) {
      const g = law.gains;
      robot.configure({
        params: p, plant: 'reaction', controller: { kind: 'lfb_reaction', gains: g, guard: R.singular_guard },
        dt: 1e-3, torqueLimit: 0, holdSteps: 0, fallAngle: FALL_ANGLE, speedRef: 0,
      });
      let inside = 0;
      law.states.forEach((s, i) => {
        const n = model.normalise(p, s, law.speed_ref[i]);
        close(reaction.kineticCoefficient(n.theta, g.k1, p), law.P[i], SAME_FORMULA, `P #${i}`);
        close(reaction.mu(n.theta, g.k1, p), law.mu[i], SAME_FORMULA, `mu #${i}`);
        close(reaction.V0(n.theta, n.thp, g.k1, p), law.V0[i], SAME_FORMULA, `V0 #${i}`);
        const region = model.lfbRegion(p, g, s, law.speed_ref[i], 'reaction');
        close(region.V1, law.V1[i], SAME_FORMULA, `V1 #${i}`);
        assert.equal(region.certified, law.in_region[i], `in_region #${i}`);
        inside += law.in_region[i] ? 1 : 0;
        robot.setState(s);
        robot.setSpeedRef(law.speed_ref[i]);
        close(robot.v1(), law.V1[i], SAME_FORMULA, `wasm V1 #${i}`);
        assert.equal(robot.inRegion(), law.in_region[i], `wasm in_region #${i}`);
        close(robot.control().torque, law.torque[i], SIM_VS_PYTHON, `wasm torque #${i}`);
      });
      assert.ok(inside >= 1, `some states inside (${inside})`);
    }
  });

  for (const grid of entry.region_grids) {
    const onEdge = (v, level) => Math.abs(v - level) <= SAME_FORMULA * Math.max(1, level);
    const tt = grid.certified_tilt_rad;
    test(`${name} k1=${grid.gains.k1.toPrecision(4)}: the drawn Omega_0 and Omega_1 slices of the reaction law enclose Python's V0, V1 < level`, () => {
      let inside = 0;
      grid.theta.forEach((th, i) => {
        if (onEdge(grid.V0[i], grid.omega0_level)) return;
        const py = Math.abs(th) < tt && grid.V0[i] < grid.omega0_level;
        const bound = model.omega0RateBound(p, grid.gains.k1, th, 'reaction');
        const js = bound !== null && Math.abs(grid.thetadot[i]) < bound;
        assert.equal(js, py, `Omega_0 at theta ${th}, thetadot ${grid.thetadot[i]}`);
        inside += py ? 1 : 0;
      });
      assert.ok(inside > 50 && grid.theta.length - inside > 50, `${inside} inside`);
      const { timeScale } = model.derived(p);
      for (const [th, rate] of model.omega0Boundary(p, grid.gains.k1, 41, 'reaction')) {
        close(reaction.V0(th, rate * timeScale, grid.gains.k1, p), grid.omega0_level, LEVEL_SET, `V0 on the boundary at ${th}`);
      }
      for (const slice of grid.slices) {
        let in1 = 0;
        grid.theta.forEach((th, i) => {
          if (onEdge(slice.V1[i], grid.omega1_level)) return;
          const py = Math.abs(th) < tt && slice.V1[i] < grid.omega1_level;
          const iv = model.omega1RateInterval(p, grid.gains, slice.speed_error, th, 'reaction');
          const js = iv !== null && grid.thetadot[i] > iv[0] && grid.thetadot[i] < iv[1];
          assert.equal(js, py, `Omega_1 (e ${slice.speed_error}) at theta ${th}, thetadot ${grid.thetadot[i]}`);
          in1 += py ? 1 : 0;
        });
        assert.ok(in1 > 10, `${in1} inside the slice at ${slice.speed_error}`);
        for (const [th, lo, hi] of model.omega1Slice(p, grid.gains, slice.speed_error, 41, 'reaction')) {
          for (const rate of [lo, hi]) {
            close(reaction.V1(slice.speed_error, th, rate * timeScale, grid.gains, p, 0), grid.omega1_level, LEVEL_SET, `V1 on the slice edge at ${th}`);
          }
        }
      }
    });
  }

  for (const e of entry.lqr) {
    test(`${name}: LQR q=${e.q} r=${e.r} on the reaction plant's linearisation as python-control`, () => {
      const sol = lqrGain(p, e.q, e.r, 'reaction');
      const size = Math.max(...e.eig_re.map((re, i) => Math.hypot(re, e.eig_im[i])));
      if (!e.eig_re.every((re) => re < -DEFAULTS.lqr_stable_margin * size)) {
        assert.equal(sol.ok, false, 'python-control finds no stabilising gain: refused');
        assert.match(sol.message, e.q[0] > 0 ? /weights span/ : /Q speed must be > 0/);
        return;
      }
      assert.ok(sol.ok, sol.message);
      const kScale = Math.max(...e.K.map(Math.abs));
      e.K.forEach((k, i) => assert.ok(Math.abs(sol.K[i] - k) <= RICCATI * kScale, `K[${i}] ${sol.K[i]} vs ${k}`));
      const eScale = Math.max(...e.eig_re.map(Math.abs));
      const re = sol.eig.map((x) => x.re).sort((a, b) => a - b);
      [...e.eig_re].sort((a, b) => a - b).forEach((w, i) => assert.ok(Math.abs(re[i] - w) <= (ROOTS + RICCATI) * eScale, `eig ${re[i]} vs ${w}`));
      // and it is not the paper plant's gain
      const paper = lqrGain(p, e.q, e.r, 'paper');
      assert.ok(Math.abs(paper.K[1] - sol.K[1]) > 1e-6 * kScale, 'the gain depends on the plant');
    });
  }

  for (const traj of entry.trajectories) {
    test(`${name}: trajectory "${traj.name}" on the reaction plant as twr.simulate`, () => {
      const scenario = {
        params: p,
        plant: 'reaction',
        lfb: { kind: 'lfb_reaction', gains: traj.gains, guard: traj.singular_guard },
        lqr: { K: traj.K },
        controllers: [traj.controller],
        dt: traj.dt,
        holdSteps: traj.control_period ? Math.round(traj.control_period / traj.dt) : 0,
        chunkSteps: traj.record_every,
        torqueLimit: traj.torque_limit ?? 0,
        fallAngle: FALL_ANGLE,
        x0: traj.initial_state,
        speedRef: traj.speed_ref,
        push: 1,
        pushHeight: 0,
      };
      const sim = new Simulation(engine, scenario);
      sim.advanceTo(traj.t_final);
      const run = sim.runs[0];
      assert.equal(run.status, traj.status, `status ${run.status} vs ${traj.status}`);
      if (traj.status !== SIM.RUNNING) assert.ok(Math.abs(run.endTime - traj.end_time) < 1e-9, `end ${run.endTime} vs ${traj.end_time}`);
      const n = traj.state.filter((s) => s !== null).length;
      assert.equal(run.t.length, n, 'number of samples');
      for (let j = 0; j < n; j++) {
        const want = traj.state[j];
        const got = [run.x[j], run.xdot[j], run.theta[j], run.thetadot[j]];
        const scale = Math.max(1, ...want.map(Math.abs));
        got.forEach((v, q) => assert.ok(Math.abs(v - want[q]) <= SIM_VS_PYTHON * scale, `state[${j}][${q}] ${v} vs ${want[q]}`));
        if (traj.torque[j] !== null) {
          close(run.torque[j], traj.torque[j], SIM_VS_PYTHON, `torque[${j}]`);
        }
      }
    });
  }
}
