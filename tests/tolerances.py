"""Every numerical tolerance of the test suite, each with the reason for its size."""

#: Two evaluations of the same formula in double precision (rounding of ~10 operations).
SAME_FORMULA = 1e-12
#: Two algebraically equal formulations (dimensional vs normalised, Cramer vs solve):
#: different operation order, a few ulps times the condition of the 2x2 mass matrix.
EQUIVALENT_FORMULATIONS = 1e-10
#: Same algorithm in C and Python (same operation order, libm may differ by an ulp).
C_VS_PYTHON = 1e-12
#: The fast C batch kernel against the numpy reference (final states of the completing
#: rollout vectors, relative): fused multiply-adds and one division per stage move each
#: stage by a few ulps, and 0.5 s of closed loop amplifies that by up to ~1e3.
FAST_KERNEL = 1e-10
#: Allowed rise of the callgrind instructions per state-step over docs/benchmarks.md (the
#: count is deterministic for one compiler; 10 % leaves room for a compiler update).
CALLGRIND_RISE = 0.10
#: Largest ratio of the fast kernel's instructions per state-step on the reaction plant with its
#: LFB law to those on the paper's plant and law (issue 26's target: the two extra plant terms
#: and the longer law stay within half the paper plant's cost).
FAST_REACTION_MAX_RATIO = 1.5
#: The float build's own sin/cos, max abs error: one float ulp at 1 (2^-23 = 1.19e-7).
FLOAT_SINCOS = 1.2e-7
#: Float (single-precision) C build against the double reference, relative.
FLOAT_BUILD = 1e-5
#: RK4 at dt = 1 ms against DOP853 at rtol 1e-10 over a few seconds of a smooth closed loop:
#: the RK4 global error is C dt^4 with C of order 1e2 for this stiff-ish loop.
RK4_VS_REFERENCE = 1e-6
#: Monotonicity of V1 along RK4 steps: V1 may rise by the local truncation error only.
V1_INCREASE = 1e-9
#: Lyapunov identity V1(t) - V1(0) + integral kv Z^2 dtau, with trapezoidal quadrature of the
#: integral on a 1 ms grid (quadrature error ~ dt^2 |d^2 Z^2/dt^2| T).
V1_IDENTITY = 1e-5
#: Relative energy drift of RK4 at dt = 1 ms over 5 s unforced.
ENERGY_DRIFT = 1e-8
#: Riccati residual relative to the size of the terms.
RICCATI_RESIDUAL = 1e-9
#: Central finite differences with h = 1e-6: truncation ~h^2, rounding ~eps/h = 1e-10.
FINITE_DIFFERENCE = 1e-6
#: Float build of libtwr: cases whose condition estimate (tests/vectors, cond column) exceeds
#: this are checked in double only, since float rounding (6e-8) times cond would exceed
#: FLOAT_BUILD (near the singular guard the law amplifies input rounding by 1e5 and more).
FLOAT_BUILD_MAX_COND = 1e2
#: Final states of the rollout vectors (0.5 s of closed loop) in C against Python: the
#: ulp-level differences of one step grow along the trajectory by up to ~1e3.
ROLLOUT_GROWTH = 1e3
#: Settling-time matching: the settling time is read on the output grid, so two output samples
#: (or 1 % of the target) is as close as a bracketing search on sampled signals can get.
SETTLING_MATCH_SAMPLES = 2
#: Pole placement reproduces a polynomial to rounding of Ackermann's formula on a 3x3 system.
POLYNOMIAL_MATCH = 1e-8
#: Central differences (step 1e-6) of the closed loop against the symbolic polynomial.
NUMERIC_LINEARISATION = 1e-6
#: Brent's method on the LQR torque weight, relative to the matched torque.
TORQUE_MATCH = 1e-6
#: Margins from python-control's polynomial crossings against a brute-force frequency scan
#: refined by Brent's method: both are root finders on the same rational function.
MARGIN_RECOMPUTATION = 1e-6
#: Bisection of a stability threshold is asked for 0.1 % of the threshold.
THRESHOLD_RTOL = 1e-3
#: The roots of a polynomial with a triple root split by about eps^(1/3) ~ 6e-6 relative.
TRIPLE_ROOT = 1e-4
#: A local optimum found by a bounded scalar search (xatol 1e-10 on log kd): a 1 % step away
#: from it must not improve the objective by more than rounding.
LOCAL_OPTIMUM = 1e-12
#: Settling time read on the 1e-4 s grid of tests/test_metrics.py: two grid steps.
SETTLING_ON_FINE_GRID = 2e-4
#: Trapezoidal ISE of exp(-t) on a 1e-4 s grid over 10 s: error h^2/12 |f'| ~ 1e-9, relative.
ISE_QUADRATURE = 1e-8
#: Trapezoidal RMS of a sine on a 1e-4 s grid: endpoint terms of order h/T, relative.
RMS_QUADRATURE = 1e-6
#: A multiplication and a division by the same scale: one rounding each.
ROUND_TRIP = 1e-15
#: Ackermann's formula against the target polynomial (relative and absolute: the
#: coefficients span six decades and the formula inverts a controllability matrix).
POLE_PLACEMENT_REL = 1e-7
POLE_PLACEMENT_ABS = 1e-9
#: Two closed forms of the Wilson score interval (ours and scipy's).
WILSON_VS_SCIPY = 1e-9
#: An eigenvalue of the upright linearisation counts as positive above this, 1/s.
EIGENVALUE_ZERO = 1e-9
#: After 100 s at a decay rate of about 0.2 /s the designed LFB loop is upright and on its
#: speed reference to far better than these (deg, m/s).
CONVERGED_PITCH_DEG = 1e-3
CONVERGED_SPEED = 1e-4
#: A change of the model (plant, sampling) moves the trajectory by far more than the
#: integration error (RK4_VS_REFERENCE): at least this, in state units.
MEASURABLE_CHANGE = 1e-4
#: python-control's input_output_response and twr.simulate(method="reference") both run scipy's
#: DOP853 at rtol 1e-10 on the same right-hand side; they differ only if the step sequences
#: differ, by about the solvers' own error.
INTEROP_VS_REFERENCE = 1e-8
#: control.linearize takes forward differences (step 1e-6): the error is of the order of the
#: step times the second derivative, relative to the coefficient.
FORWARD_DIFFERENCE = 1e-5
#: The Gymnasium environment steps the plant with libtwr's RK4 step; twr.simulate runs the C
#: rollout (or, with a delay, the numpy engine: C_VS_PYTHON per step). Ulp-level differences
#: per step over 2 s of a converging loop (measured: 4e-16).
ENV_VS_SIMULATE = 1e-12
#: JSON output keeps 15 significant digits (twr.util.serialise.SIGNIFICANT_DIGITS): a value read
#: back from a command's JSON is within half a unit of its 15th digit of the double that was
#: computed (5e-15 relative when its leading digit is 1) plus the parse's rounding to the
#: nearest double (1.1e-16); a check at 1e-15 held only where the 16th and 17th digits happened
#: to round that way (-217.480821761981 for -217.4808217619806 failed).
JSON_DIGITS = 5.2e-15
#: Step-accumulated metrics do not depend on record_every: the same additions in the same order
#: (the issue asks for 1e-9 relative; measured: identical).
STEP_METRICS_RECORD = 1e-9
#: Step-accumulated metrics against the trapezoids of the same run recorded at every step: the
#: same sums, accumulated in another order (a few ulp of the largest term).
STEP_METRICS_VS_SAMPLES = 1e-12
#: Step metrics of a C run in many chunks against one call: the accumulators go on from chunk
#: to chunk with the same additions in the same order (the brief asks for 1e-12; measured:
#: identical).
CHUNKED_STEP_METRICS = 1e-12
#: Step metrics of a run that leaves RK4's stability region (issue 21's LQR, |lambda| dt = 3.7
#: at 2 ms, |R(z)| = 3.5 on the real axis), C kernel against the numpy engine: the same
#: algorithm, but each step multiplies the ulp-level differences of the two by |R(z)| until
#: the member ends NUMERICAL; measured 2.9e-12 relative (the torque's variation), 160 steps.
BLOW_UP_C_VS_PYTHON = 1e-10
#: A motor with a winding inductance far below dt (L/R = 20 us, dt = 1 ms) against none: its
#: current is advanced once per step and held over the RK4 stages, a zero-order hold at dt
#: where the instantaneous current follows every stage; over 1 s of the paper's robot this
#: moves the state by about 1 % of its largest value (measured 1.3e-2).
INDUCTANCE_STEP_HOLD = 2e-2
#: Brute-force search of the friction bound over +-1e5 holding torques: where the infimum is
#: only approached as the torque grows (heavy wheels) the gap is ~1e-3/span of the bound; the
#: zoomed grid's final step (1e-11 holding torques) is negligible beside it.
BRUTE_FORCE_MU = 1e-6
#: Central differences of momentum along a DOP853 dense output (rtol 1e-10) with h = 1e-5 s:
#: truncation h^2 |p'''| ~ 1e-7 of the force scale (M + m) g.
MOMENTUM_RATE = 1e-6
#: MuJoCo (soft contact, 2 ms time constant, 0.1 ms steps) against the no-slip equations
#: (DOP853) while the wheels stick: pitch within ~2e-4 rad over 1.5 s; 1e-3 rad leaves room
#: for the contact's sinking and creep.
MUJOCO_PITCH = 1e-3
#: Peak friction demand of MuJoCo's contact forces against the no-slip formulae, relative:
#: the contact forces carry the soft contact's transients (~2 %).
MUJOCO_FRICTION_DEMAND = 5e-2
#: Slip distance (m) below which the wheels count as sticking in MuJoCo (measured ~2e-5 m).
#: The 3-D MuJoCo model against the turning plant (DOP853) while the wheels stick, yaw rate,
#: rad/s: measured 5e-4 (paper robot) and 2.4e-4 (hobby) over 0.4 s of an open-loop turn, the
#: soft contact's sinking and creep; a margin of 4.
MUJOCO_YAW_RATE = 2e-3
#: The 3-D MuJoCo model's normal force on each wheel in a steady turn against the turning
#: plant's roll balance, relative: measured 0.3 % (the soft contact's sinking).
MUJOCO_NORMAL_FORCE = 1e-2
MUJOCO_STICK_SLIP_M = 1e-3
#: Slip model with a friction it never reaches against the no-slip DOP853 run: two adaptive
#: integrations at rtol 1e-9 / 1e-10 of the same equations, read on the same grid.
SLIP_VS_NO_SLIP = 1e-6
#: Energy balance of the slip model, relative to the energy change: trapezoidal quadrature of
#: the power on the ~1 ms sample grid across the kinks at the stick/slip switches.
SLIP_ENERGY = 1e-3
#: Slip distance of twr's Coulomb model against MuJoCo's, relative: measured 1e-3 (MuJoCo's
#: soft contact creeps and sinks a little).
SLIP_VS_MUJOCO = 2e-2
#: Firmware in the loop (twr sil) against the Python sampled loop, largest pitch difference,
#: rad: the float build rounds the gains and each reading once (6e-8 relative) and its law
#: works in float; the stable loop keeps the difference at that level (measured up to 5e-7
#: rad with exact, noisy or estimated readings of ideal encoders); 2e-6 leaves a margin of 4.
SIL_FLOAT = 2e-6
#: The same with encoders that count: a float-sized difference of the wheel angle can move
#: one count (2 pi / 1920 of a turn on the hobby preset) at a control instant, and the law then
#: sees a speed one count per period apart; measured up to 4.2e-4 rad over 3 s.
SIL_ENCODER_COUNT = 1e-3
#: The C complementary filter (double build) against the Python one on the same readings,
#: absolute in state units: same operation order and constants; glibc's and numpy's atan2,
#: sin and cos may differ by an ulp, and the filter is contracting, so it stays at that level.
ESTIMATOR_C_VS_PYTHON = 1e-12
#: The same filter built in float: each update rounds to float (6e-8 relative) and the speed,
#: pitch and bias carry such errors over the 2000 periods of the test (measured 3.9e-6 m/s on
#: the speed, 1.5e-6 rad on the pitch); 2e-5 leaves a margin of 5.
ESTIMATOR_FLOAT = 2e-5
#: The C engine's sampled loop with instruments and an estimator (exact encoders) against the
#: numpy engine, relative to max(1, |value|): the Kalman filter's products are BLAS's in numpy
#: (another summation order) and libm's sin, cos and atan2 may differ from numpy's by an ulp;
#: the estimated loop carries that (measured 7.3e-13 over 10 s on the hobby robot, with and
#: without motors).
ESTIMATED_C_VS_PYTHON = 1e-11
#: The same with encoders that count (1920 per turn), over 3 s: the floor's derivative is zero,
#: so a small difference between the engines' states reads the same count, and it evolves in
#: the loop with the encoder open (the counts do not follow it), which amplifies it (measured
#: about 3 per second) until a count flips (first flips at 4.6-8 s of 10-s runs, once the
#: pitch difference had reached 1e-6..1e-5 rad); measured 2.1e-9 over 3 s (Kalman filter,
#: motors, no flip), 1e-2 and more after 10 s.
ENCODER_C_VS_PYTHON = 1e-7
#: The exported Kalman filter (twr_kalman.h, double build) against the Python one on the same
#: 2000 readings and inputs, absolute in state units: numpy's matrix products (BLAS) sum in
#: another order than the C loops; the filter is contracting, so the difference stays at
#: rounding level (measured 3.3e-15).
KALMAN_C_VS_PYTHON = 1e-13
#: The same filter built in float: each update rounds to float (6e-8 relative) and the
#: estimate carries such errors (measured 2.2e-6 rad/s on the pitch rate, 1.4e-6 m/s on the
#: speed); 2e-5 leaves a margin of 9.
KALMAN_FLOAT = 2e-5

# Results that go through LAPACK or BLAS are the same formula only on the same processor: other
# kernels (OpenBLAS picks them by processor; numpy's SIMD loops too) sum in another order. The
# regeneration checks of the shared vectors compare them to these, relative to the largest entry
# of each array; `make test-other-cpu` moves the kernels as another processor would (measured
# there with OpenBLAS's Sandybridge kernels and numpy's AVX2/AVX-512 loops switched off).
#: The Riccati solutions of the vectors' LQR designs, expm and eigenvalues, and the runs with such
#: gains: the worst-conditioned ordinary design (the small robot's fast LQR, a pole at -6193 /s)
#: moved by 2.3e-12, the runs with such gains by 4e-12.
LAPACK_REGENERATION = 1e-10
#: The Kalman gains of the vectors: the designs with exact instruments (measurement variances
#: near zero) are ill-conditioned; measured 1.0e-8 (web.json) and 9e-12 (sensed_rollout.txt).
KALMAN_REGENERATION = 1e-6
#: python-control's LQR for the page's extreme weights (q and r up to 1e16 apart, robots 1e-3 and
#: 1e3 times the paper's): Riccati problems conditioned to about 1e11; measured 3.5e-5 on K and
#: 5.1e-6 on the poles (relative to the largest pole).
EXTREME_LQR_REGENERATION = 1e-3

# A noise floor is an outcome of a run that crosses encoder count boundaries: the last digits of
# the Kalman gain decide which count is read, so one member's floor moves with the processor.
# Tested as a distribution over seeds, with the margins measured on 32 seeds x 4 starts.
#: The hobby robot with the Kalman filter from 2-20 degrees, pitch in the last 2.5 s of 10 s, deg:
#: ideal torque median 0.031-0.032, 90th percentile 0.040, largest 0.058-0.061; through the 12 V
#: motors median 0.053, 90th percentile 0.071-0.074, largest 0.107-0.119 (both processors).
KALMAN_FLOOR_DEG = {
    "ideal-torque": {"median": 0.05, "p90": 0.07, "max": 0.12},
    "motors": {"median": 0.08, "p90": 0.12, "max": 0.25},
}
#: Relative energy drift of DOP853 (rtol 1e-10) over 0.1 s of the unforced toy cart-pole of
#: tests/test_toy_plant.py: the local error control keeps it at a few rtol.
TOY_ENERGY_DRIFT = 1e-8
#: The SOS loop polynomials (exact rationals, divided by -det) against the plant's Cramer's
#: rule in doubles, relative to the size of the acceleration: the same algebra in another
#: order (measured 1.1e-14).
SOS_POLYNOMIALS_VS_PLANT = 1e-12
#: Relative energy drift of the unforced turning plant under DOP853 at rtol = atol = 1e-12
#: over 1.5 s (the energy's scale: its swing plus its start): ~1e-12 per unit time, times the
#: growth of a pitching, spinning run.
TURNING_ENERGY_DRIFT = 1e-9
#: A figure a page quotes is the computed value rounded to its last printed digit: it may be
#: off by half a unit of that digit (times this, with room for the rounding of the value).
QUOTED_LAST_DIGIT = 0.5 + 1e-9
#: The pose of a steady turn integrated by DOP853 at rtol = atol = 1e-12 over one revolution,
#: against the circle (m, relative to its radius): the integrator's error, well above rounding.
TURNING_POSE = 1e-9
#: Closed-loop poles of a gain from scipy.signal.place_poles against the requested ones,
#: relative: one input, so the gain is exact and the residual is rounding times the
#: conditioning of the controllability matrix (3e2 to 1.4e3 for the presets on both plants).
PLACED_POLES = 1e-8
#: Eigenvalues of a loop linearised by central differences (h = 1e-6) of a smooth law,
#: relative to the largest: the Jacobian's error is about 1e-9 of its size.
LINEARISED_POLES = 1e-6
#: OSQP's moves against the exact QP solution, relative to the largest move: ADMM stopped at
#: eps_abs = eps_rel = 1e-8 on the residuals of a QP of condition about 1e4.
OSQP_SOLUTION = 1e-5
#: The box QP's optimality conditions on OSQP's solution: the projected gradient, relative to
#: the gradient's scale |H| |U| + |F z0| (same stopping rule as OSQP_SOLUTION).
QP_KKT = 1e-5
#: The nonlinear MPC's first move against the linear MPC's at a tilt of 1e-4 rad, relative:
#: the nonlinear terms are of relative size theta (1e-4), IPOPT stops at tol 1e-8.
NMPC_VS_LINEAR = 1e-3
#: Rise of the energy-shaping law's closed-loop energy between RK4 steps (1 ms), relative to
#: its start: the law makes dE/dt = -kd y^2, so E may rise by the local truncation error only.
SHAPED_ENERGY_INCREASE = 1e-9
#: RK4 at dt = 1 ms against DOP853 at rtol 1e-10 over 0.25 s of the turning loop (both laws,
#: turning at 1 rad/s from 10 and 25 degrees), in state units, relative to the largest torque
#: and for the step metrics: measured 7e-11 (LFB) and 3.4e-9 (LQR, whose faster modes carry
#: more of RK4's C dt^4); over 1 s the LQR's reaches 7e-9.
TURNING_RK4_VS_REFERENCE = 1e-7
