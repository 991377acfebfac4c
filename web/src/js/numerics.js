// Whether the page's fixed-step RK4 can integrate a loop at its step (twr.sim.numerics): the
// linearised closed loop's modes against RK4's region of absolute stability. RK4 multiplies a
// mode lambda by R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 per step, z = lambda dt; a mode that
// decays in the loop but has |R(z)| > 1 grows in the integration, and the run would end as a
// "fall" the robot does not make. Such a loop is not run: its status is NUMERICAL.

/** |z| at which RK4's stability region meets the negative real axis: R(-2.7853) = 1. */
export const RK4_REAL_LIMIT = 2.785293563405282;
/** |R(z)| above this is growth, not the rounding of |R| = 1 on the boundary. */
const GROWTH = 1 + 1e-9;

/** |R(z)| at z = re + i im, RK4's growth factor per step. */
export function rk4Amplification(re, im) {
  // Horner in complex arithmetic: 1 + z (1 + z (1/2 + z (1/6 + z/24)))
  let pr = 1 / 6 + re / 24;
  let pi = im / 24;
  for (const c of [0.5, 1, 1]) {
    const r = c + (re * pr - im * pi);
    const i = re * pi + im * pr;
    pr = r;
    pi = i;
  }
  return Math.hypot(pr, pi);
}

/**
 * The check of one loop: modes ({re, im} in 1/s) of its linearisation at the step dt (s).
 * unstable: a decaying mode lies outside RK4's region; fastest: the largest |lambda| dt;
 * stableDt: a step (s) that puts the fastest mode inside the real-axis limit; message: one
 * line saying so. Modes that are not finite leave the loop to run as it is.
 */
export function rk4Check(modes, dt) {
  const finite = modes.length > 0 && modes.every((m) => Number.isFinite(m.re) && Number.isFinite(m.im));
  const fastest = finite ? Math.max(...modes.map((m) => Math.hypot(m.re, m.im))) * dt : 0;
  const unstable = finite && modes.some((m) => m.re < 0 && rk4Amplification(m.re * dt, m.im * dt) > GROWTH);
  const stableDt = fastest > 0 ? (0.9 * RK4_REAL_LIMIT * dt) / fastest : Infinity;
  const message = unstable
    ? `not integrated: the linearised loop's fastest mode has |λ| dt = ${fastest.toPrecision(3)} at dt = ${dt * 1e3} ms, outside RK4's stability region (${RK4_REAL_LIMIT.toFixed(3)} on the real axis); a step of ${stableDt.toPrecision(2)} s would be needed`
    : '';
  return { unstable, fastest, stableDt, message };
}
