"""Sliding-mode control with a boundary layer: the sliding surface from the upright
linearisation in regular form, the switching gain from a bound on the model error over a
stated region of the state.

Regular form (Utkin, Sliding Modes in Control and Optimization, 1992; the linear rows
of :mod:`.linear_model`): w = (xdot - xdot_ref) - m thetadot with m = b_v / b is not driven by
the torque (w' = g_eff theta on the linearisation), so (w, theta) is the unactuated part and
thetadot the actuated one. The sliding variable (rad/s) is

    s = thetadot + c1 theta + c0 w,

and on s = 0 the linear motion is w' = g_eff theta, theta' = -c1 theta - c0 w, with the
characteristic polynomial l^2 + c1 l + c0 g_eff. Rule: a double pole at -lambda_s with
lambda_s = ratio p (the mirror of the unstable pole p at ratio 1): c1 = 2 lambda_s,
c0 = lambda_s^2 / g_eff.

The law (Slotine and Li, Applied Nonlinear Control, 1991, 7.1-7.2)::

    T = -(f_l + K sat(s / phi)) / b,    f_l = (a + c0 g_eff) theta + c1 thetadot,

where f_l + b T is s' on the linearisation. On the plant s' = f_n + g_n T (both functions of
theta and thetadot only; the plants are affine in T), so with gamma = g_n / b,
s' = Delta - gamma K sat(s/phi), Delta = f_n - gamma f_l the model error. The gain is
K = max over the region of (|Delta| + eta) / gamma with eta = margin max|Delta|
(margin 0.1): outside the layer s s' <= -eta |s| everywhere in the region, which
:func:`reaching_margin` checks. The region is |theta| <= tilt_bound (0.3 rad) and
|thetadot| <= rate_bound (default 2 p tilt_bound), on a grid of 101 x 101 points.
The layer phi = K / lambda_bl makes the law linear inside it with s' = -lambda_bl s on the
linearisation, lambda_bl = layer_ratio lambda_s (3), so there the closed loop has the poles
-lambda_s (twice) and -lambda_bl. The law is a pure function of the state and six constants
(:func:`smc_torque`). Application to wheeled inverted pendulums: Huang et al., Sliding-mode
velocity control of mobile-wheeled inverted-pendulum systems, IEEE Trans. Robotics 26 (2010).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.controllers.linear_model import upright_model
from twr.params import RobotParams, finite_real
from twr.plants import Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT

__all__ = [
    "SlidingGains",
    "sliding_variable",
    "smc_torque",
    "surface_rates",
    "model_error",
    "reaching_margin",
    "design_sliding_gains",
    "SlidingModeController",
    "design_sliding_mode",
]

REFERENCE = (
    "Utkin, Sliding Modes in Control and Optimization (Springer, 1992): regular form; Slotine "
    "and Li, Applied Nonlinear Control (1991), ch. 7: boundary layer and the gain from the "
    "model-error bound; Huang, Guan, Matsuno, Fukuda and Sekiyama, IEEE Trans. Robotics 26 "
    "(2010): SMC of wheeled inverted pendulums"
)
#: Points per axis of the grid the model-error bound is taken on.
GRID_POINTS = 101


@dataclass(frozen=True)
class SlidingGains:
    """The law's constants (SI): c0 rad/m, c1 1/s, speed_mix m (b_v/b), theta_gain 1/s^2
    (a + c0 g_eff), b rad/s^2/(N m), K rad/s^2, phi rad/s; and the rule's lambda_s,
    lambda_bl (1/s), the bound max|Delta| (rad/s^2) and the region (rad, rad/s)."""

    c0: float
    c1: float
    speed_mix: float
    theta_gain: float
    b: float
    K: float
    phi: float
    sliding_rate: float
    layer_rate: float
    error_bound: float
    tilt_bound: float
    rate_bound: float


def sliding_variable(state, speed_ref: float, gains: SlidingGains):
    """s = thetadot + c1 theta + c0 ((xdot - xdot_ref) - m thetadot), rad/s."""
    state = np.asarray(state, dtype=float)
    rate = state[..., THETADOT]
    w = state[..., XDOT] - speed_ref - gains.speed_mix * rate
    return rate + gains.c1 * state[..., THETA] + gains.c0 * w


def smc_torque(state, speed_ref: float, gains: SlidingGains):
    """T = -(f_l + K sat(s / phi)) / b, N m."""
    state = np.asarray(state, dtype=float)
    s = sliding_variable(state, speed_ref, gains)
    f_l = gains.theta_gain * state[..., THETA] + gains.c1 * state[..., THETADOT]
    return -(f_l + gains.K * np.clip(s / gains.phi, -1.0, 1.0)) / gains.b


def surface_rates(params: RobotParams, plant: Plant, c0, c1, speed_mix, theta, rate):
    """(f_n, g_n): s' = f_n + g_n T on the plant at (theta rad, thetadot rad/s), from its
    accelerations (affine in T)."""
    xdd0, tdd0 = plant.accelerations(params, theta, rate, np.zeros_like(theta))
    xdd1, tdd1 = plant.accelerations(params, theta, rate, np.ones_like(theta))

    def s_rate(xdd, tdd, with_rate):
        return (1.0 - c0 * speed_mix) * tdd + c0 * xdd + (c1 * rate if with_rate else 0.0)

    f_n = s_rate(xdd0, tdd0, True)
    return f_n, s_rate(xdd1, tdd1, False) - s_rate(xdd0, tdd0, False)


def model_error(params, plant, c0, c1, speed_mix, theta_gain, b, theta, rate):
    """(Delta, gamma) of the module at (theta, thetadot)."""
    f_n, g_n = surface_rates(params, plant, c0, c1, speed_mix, theta, rate)
    gamma = g_n / b
    return f_n - gamma * (theta_gain * theta + c1 * rate), gamma


def reaching_margin(params: RobotParams, plant, gains: SlidingGains, theta, rate):
    """-(s s') / |s| outside the layer at sign(s) = +1 and -1 (rad/s^2, (..., 2)): at least
    eta = margin max|Delta| wherever the bound holds."""
    delta, gamma = model_error(
        params, get_plant(plant), gains.c0, gains.c1, gains.speed_mix, gains.theta_gain,
        gains.b, np.asarray(theta, float), np.asarray(rate, float),
    )  # fmt: skip
    return np.stack([gamma * gains.K - delta, gamma * gains.K + delta], axis=-1)


def design_sliding_gains(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    ratio: float = 1.0,
    layer_ratio: float = 3.0,
    tilt_bound: float = 0.3,
    rate_bound: float | None = None,
    margin: float = 0.1,
) -> SlidingGains:
    """The rule of the module for ``plant``'s linearisation."""
    plant = get_plant(plant)
    ratio = finite_real(ratio, "ratio", positive=True)
    layer_ratio = finite_real(layer_ratio, "layer_ratio", positive=True)
    tilt_bound = finite_real(tilt_bound, "tilt_bound", "rad", positive=True)
    if tilt_bound >= np.pi / 2:
        raise ValueError(f"tilt_bound must be in (0, pi/2) rad; got {tilt_bound!r}")
    margin = finite_real(margin, "margin", positive=True)
    model = upright_model(params, plant)
    lam = ratio * model.unstable_pole
    if rate_bound is None:
        rate_bound = 2.0 * model.unstable_pole * tilt_bound
    rate_bound = finite_real(rate_bound, "rate_bound", "rad/s", positive=True)
    c1, c0 = 2.0 * lam, lam * lam / model.g_eff
    theta_gain = model.a + c0 * model.g_eff
    theta, rate = np.meshgrid(
        np.linspace(-tilt_bound, tilt_bound, GRID_POINTS),
        np.linspace(-rate_bound, rate_bound, GRID_POINTS),
    )
    delta, gamma = model_error(
        params, plant, c0, c1, model.speed_mix, theta_gain, model.b, theta, rate
    )
    if not np.all(gamma > 0):
        raise ValueError(
            f"the torque's effect on s changes sign inside |theta| <= {tilt_bound:g} rad "
            f"(min g_n/b = {np.min(gamma):.3g}): give a smaller tilt_bound"
        )
    bound = float(np.max(np.abs(delta)))
    K = float(np.max((np.abs(delta) + margin * bound) / gamma))
    layer = layer_ratio * lam
    return SlidingGains(
        c0=c0, c1=c1, speed_mix=model.speed_mix, theta_gain=theta_gain, b=model.b, K=K,
        phi=K / layer, sliding_rate=lam, layer_rate=layer, error_bound=bound,
        tilt_bound=tilt_bound, rate_bound=rate_bound,
    )  # fmt: skip


class SlidingModeController:
    """The sliding-mode law (:func:`smc_torque`) as a controller; no memory."""

    def __init__(self, params: RobotParams, gains: SlidingGains, *, plant="paper") -> None:
        self.params, self.gains = params, gains
        self.plant = get_plant(plant)
        self.name = "sliding mode"
        self.control_period = None

    def describe(self) -> dict:
        """The rule, its reference and the constants."""
        return {
            "law": "sliding mode with a boundary layer, T = -(f_l + K sat(s/phi))/b",
            "rule": (
                "surface from the regular form, sliding poles -lambda_s (double), lambda_s = "
                "ratio x the unstable pole; K from the model-error bound on the region; "
                "phi = K / lambda_bl"
            ),
            "reference": REFERENCE,
            "plant": self.plant.name,
            **{k: float(v) for k, v in asdict(self.gains).items()},
        }

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        with np.errstate(invalid="ignore", over="ignore"):
            torque = smc_torque(state, speed_ref, self.gains)
        status = np.full(torque.shape, ControlStatus.OK, dtype=np.int8)
        torque, status = nonfinite_guard(state, torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def lyapunov(self, state, speed_ref: float = 0.0):
        """s^2 / 2 (rad^2/s^2), the reaching condition's function."""
        return 0.5 * sliding_variable(state, speed_ref, self.gains) ** 2


def design_sliding_mode(
    params: RobotParams, plant: str | Plant = "paper", **options
) -> SlidingModeController:
    """The sliding-mode entrant (options: those of :func:`design_sliding_gains`)."""
    return SlidingModeController(
        params, design_sliding_gains(params, plant, **options), plant=plant
    )
