// Every tolerance of the page's unit tests, each with the reason for its size.

/** Same formula in JavaScript and Python doubles (rounding of ~10 operations; libm may differ
 * by an ulp). Relative. */
export const SAME_FORMULA = 1e-12;
/** A Riccati solution by a different algorithm (sign function + Newton-Kleinman here, Schur
 * vectors in python-control): both near machine precision times the condition of the CARE. */
export const RICCATI = 1e-8;
/** Roots of a cubic from Cardano's formula against numpy's companion-matrix eigenvalues. */
export const ROOTS = 1e-9;
/** The same RK4 on the same law in JavaScript or C (WebAssembly) and Python: each step rounds
 * differently by an ulp; over 1500 steps of a stable loop the difference stays near 1e-12
 * relative to the state's size, and near the fall (unstable) it grows, hence 1e-9. */
export const SIM_VS_PYTHON = 1e-9;
/** The shared vectors (tests/vectors) in the WebAssembly double build, as C_VS_PYTHON of
 * tests/tolerances.py for the native one: same algorithm and operation order as Python, libm
 * (wasi-libc here) may differ by an ulp. Relative, times max(1, cond) of each case. */
export const C_VS_PYTHON = 1e-12;
/** Final states of the rollout vectors (0.5 s of closed loop), as ROLLOUT_GROWTH of
 * tests/tolerances.py: ulp-level differences of one step grow along the trajectory by ~1e3. */
export const ROLLOUT_GROWTH = 1e3;
/** A point solved onto a level set (a square root of a difference of nearly equal terms near
 * the ends of the interval) and evaluated back: the cancellation costs up to ~1e3 ulps. */
export const LEVEL_SET = 1e-9;
/** Newton-Kleinman's Lyapunov solves for an LQR whose closed-loop poles spread over many
 * decades: their condition grows as the square of the spread max|pole|/min|pole|, so the gain
 * is good to a few ulps times spread^2 (relative; never tighter than RICCATI). */
export const LYAPUNOV_SPREAD2 = 1e-15;
/** The zero-order hold of the Kalman filter's model: a Taylor series with scaling and squaring
 * here, scipy's Pade approximant there, both to a few ulps of the largest entry. Relative to
 * the matrix's largest entry. */
export const EXPM = 1e-13;
/** The steady-state Kalman gain and covariance: the doubling algorithm here, scipy's
 * generalised Schur vectors there. Both solve the Riccati equation to rounding (residuals: 9e-16
 * here, up to 7e-12 in scipy, relative to max |P|), but with exact instruments (variances of
 * 1e-8) the equation is ill conditioned and K differs by up to 1e-8 of its column's largest
 * entry (the small robot, reaction plant, 20 ms). Relative to each column's (P: the matrix's)
 * largest entry. */
export const KALMAN_GAIN = 1e-7;
/** The residual of the page's own Riccati solution, relative to max |P|: a few ulps of the
 * five-term sums (measured 9e-16). */
export const RICCATI_RESIDUAL = 1e-13;
/** A noisy, delayed or estimated run of the page's loop against the numpy engine, fed the
 * same numbers: the law and the RK4 step in C (WebAssembly), the filters in JavaScript, each
 * rounding by an ulp differently from numpy (sin, cos, atan2, the order of the Kalman
 * filter's sums); over 1.5 s of a stable loop these grow like SIM_VS_PYTHON. Through the
 * motors (motor.js) the same: the motor's formulas in numpy's operation order, the RK4
 * combination in JavaScript over the library's derivative (web_dynamics), the Kalman gain
 * through the motors to KALMAN_GAIN (measured 9e-12 on the motor runs). Relative to the
 * state's size; the torque relative to max(1, |torque|). */
export const FEEDBACK_VS_PYTHON = 1e-9;
/** Encoder counts: a reading this close to a count boundary (in counts; the two loops' states
 * differ by about 1e-8 counts at FEEDBACK_VS_PYTHON) may floor to either count, and a flipped
 * count changes the rest of the run by a whole count. The test compares a run up to such a
 * reading only, and reports it (none of the vectors' runs has one). */
export const COUNT_FLIP_MARGIN = 1e-6;
/** The page's loop in Chromium against the same loop in node (the e2e tests): Math.sin, cos,
 * atan2 and log are implementation-approximated in ECMAScript, and the two V8 builds may round
 * them by an ulp differently; the closed loop then grows that as SIM_VS_PYTHON does (measured
 * 3e-14 relative over 5 s). Relative to max(1, |value|). */
export const BROWSER_VS_NODE = 1e-9;
