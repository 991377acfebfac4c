"""Gain design for the LFB law from its linearised closed loop (derivation section 6).

At the upright the closed-loop characteristic polynomial of (q', theta, theta') in
normalised time, multiplied by (1+a)(k1-1), is

    (1+a)(k1-1) s^3 + kv (1+a)(kw (k1-1) + kd) s^2 + s + kv kw.

Its s^1 coefficient does not depend on the gains, so the sum of pairwise products of the
poles is fixed at 1/((1+a)(k1-1)) and no gains make every mode decay faster than
sigma = 1/sqrt(3 (1+a)(k1-1)) (normalised time). A triple pole at -sigma reaches the bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from twr.controllers.lfb import (
    DEFAULT_SINGULAR_GUARD,
    LFBController,
    LFBGains,
    k1_for_theta_tilde,
    theta_tilde,
)
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.controllers.lfb_turning import LFBTurningController
from twr.controllers.lqr_turning import LQRTurningController
from twr.params import RobotParams, finite_real, real_array
from twr.plants import Plant, get_plant

__all__ = [
    "lfb_characteristic_polynomial",
    "lfb_physical_polynomial",
    "lfb_poles",
    "slowest_rate_bound",
    "design_lfb",
    "paper_scaling_gains",
    "DEFAULT_THETA_TILDE_DEG",
    "DEFAULT_REACTION_THETA_TILDE_DEG",
    "default_theta_tilde_deg",
    "LFBLaw",
    "LFB_LAWS",
    "lfb_law",
    "GAIN_PRESETS",
    "DEFAULT_GAIN_PRESET",
    "lfb_gains",
    "LQR_BASE_WEIGHTS",
    "lqr_default_weights",
    "lqr_family",
    "settling_lower_bound",
    "slowest_rate",
    "tradeoff_curve",
    "PAPER_THETA_TILDE_DEG",
    "default_yaw_gain",
    "lfb_turning",
    "lqr_turning_default_weights",
    "lqr_turning",
]

#: Default certified tilt of the gain presets, degrees, for the command line, the page and the
#: export: its designed gains bring the paper's robot back from 30 degrees in about 7 s, where
#: 86 degrees (which the paper's 85 degree start needs) takes about a minute. The reproductions
#: state their own tilt in their scenario files.
DEFAULT_THETA_TILDE_DEG = 70.0

#: The certified tilt the paper's 85 degree start needs (its experiments use it), degrees; the
#: shared test vectors are built at it.
PAPER_THETA_TILDE_DEG = 86.0

#: Default certified tilt of the reaction plant's LFB law, degrees (every robot has a k1 for
#: it: :func:`twr.controllers.lfb_reaction.k1_for_theta_tilde`); 89 degrees brings the paper's
#: robot back from 30 degrees in about 4.3 s and from 85 degrees in about 4.1 s (numpy RK4 at
#: 2 ms).
DEFAULT_REACTION_THETA_TILDE_DEG = 89.0


def default_theta_tilde_deg(plant: str | Plant = "paper") -> float:
    """The default certified tilt (degrees) of the LFB law designed for ``plant``."""
    return lfb_law(plant).default_theta_tilde_deg


def lfb_characteristic_polynomial(params: RobotParams, gains: LFBGains) -> np.ndarray:
    """Coefficients (highest power first) of the linearised LFB loop in normalised time,
    scaled by (1+a)(k1-1) as in the derivation."""
    a, k1, kd, kv, kw = params.a, gains.k1, gains.kd, gains.kv, gains.kw
    return np.array([(1 + a) * (k1 - 1), kv * (1 + a) * (kw * (k1 - 1) + kd), 1.0, kv * kw])


def lfb_physical_polynomial(params: RobotParams, gains: LFBGains) -> np.ndarray:
    """The same polynomial in physical time (s = s_tau sqrt(g/l)), monic, per second."""
    c = lfb_characteristic_polynomial(params, gains)
    w = 1.0 / params.time_scale
    return np.array([1.0, c[1] / c[0] * w, c[2] / c[0] * w**2, c[3] / c[0] * w**3])


def lfb_poles(params: RobotParams, gains: LFBGains) -> np.ndarray:
    """Linearised closed-loop poles of the LFB loop, 1/s."""
    return np.roots(lfb_physical_polynomial(params, gains))


def slowest_rate_bound(params: RobotParams, k1: float) -> float:
    """Largest decay rate any LFB gains can give the slowest linear mode, 1/s (no gains make
    all three modes decay faster than this):
    sqrt(g/l) / sqrt(3 (1+a)(k1-1))."""
    k1 = finite_real(k1, "k1")
    if not k1 > 1.0:
        raise ValueError(f"k1 must be greater than 1 for a rate bound; got {k1!r}")
    return 1.0 / math.sqrt(3.0 * (1.0 + params.a) * (k1 - 1.0)) / params.time_scale


def design_lfb(
    params: RobotParams,
    theta_tilde: float | None = None,
    *,
    k1: float | None = None,
    kv: float = 1.0,
) -> LFBGains:
    """Gains that certify |theta| < theta_tilde (rad) and put the linearised closed loop at a
    triple pole -sigma, the fastest the structure allows (:func:`slowest_rate_bound`).

    Matching (s + sigma)^3 with the polynomial above gives kv kw = sigma/3 and
    kv kd = 8 sigma (k1 - 1)/3 in normalised time. Give either ``theta_tilde`` or ``k1``.
    """
    if (theta_tilde is None) == (k1 is None):
        raise ValueError("give exactly one of theta_tilde (rad) and k1")
    kv = finite_real(kv, "kv", positive=True)
    if k1 is None:
        k1 = k1_for_theta_tilde(theta_tilde)
    sigma = 1.0 / math.sqrt(3.0 * (1.0 + params.a) * (k1 - 1.0))
    kd, kw = 8.0 * sigma * (k1 - 1.0) / (3.0 * kv), sigma / (3.0 * kv)
    if not all(math.isfinite(g) and g > 0 for g in (kd, kw)):  # kv near 0 or near overflow
        raise ValueError(
            f"kv must be a finite number > 0 that keeps kd and kw finite and > 0; kv = {kv:g} "
            f"makes kd = {kd:g} and kw = {kw:g}: give a kv of order 1"
        )
    return LFBGains(k1=k1, kd=kd, kv=kv, kw=kw)


def paper_scaling_gains(params: RobotParams, theta_tilde: float | None = None) -> LFBGains:
    """The paper's scaling (kv = 1, kw = 1/(1+a)^2) with k1 from ``theta_tilde`` (rad, default
    :data:`DEFAULT_THETA_TILDE_DEG`) and the kd that makes the slowest linear mode fastest
    under that scaling."""
    from scipy.optimize import minimize_scalar

    if theta_tilde is None:
        theta_tilde = math.radians(DEFAULT_THETA_TILDE_DEG)
    k1 = k1_for_theta_tilde(theta_tilde)

    def slowest(log_kd: float) -> float:
        gains = LFBGains.paper_scaling(params, k1, math.exp(log_kd))
        return float(np.max(np.roots(lfb_characteristic_polynomial(params, gains)).real))

    best = minimize_scalar(
        slowest, bounds=(math.log(1e-4), math.log(1e5)), method="bounded", options={"xatol": 1e-10}
    )
    return LFBGains.paper_scaling(params, k1, math.exp(best.x))


#: Named LFB gain presets: "designed" (:func:`design_lfb`, a triple linear pole at the rate
#: bound) and "paper" (:func:`paper_scaling_gains`, the paper's scaling with its best kd).
GAIN_PRESETS = ("designed", "paper")
#: The preset of the command line and of every use that is not a reproduction of the paper
#: (the reproductions name their preset in their scenario files).
DEFAULT_GAIN_PRESET = "designed"


@dataclass(frozen=True)
class LFBLaw:
    """The LFB law derived for one plant (:data:`LFB_LAWS`).

    Attributes
    ----------
    controller : type
        Its controller class, built as ``controller(params, gains)`` (the paper's law also
        takes ``variant``).
    default_theta_tilde_deg : float
        Default certified tilt of its gain presets, degrees.
    presets : dict
        Gain preset name -> ``design(params, theta_tilde)`` (theta_tilde in rad).
    variants : tuple of str
        The law's variants (the corrected law first).
    printed_constants : bool
        Whether its region has the paper's printed constants beside the corrected ones.
    tilt_limit : str
        What bounds its certified tilt, in words.
    gains_for_k1 : callable
        ``(params, preset, k1) -> LFBGains``: the preset's gains at a given k1, a
        ``ValueError`` naming k1 and its range when the law has no certified tilt there.
    """

    controller: type
    default_theta_tilde_deg: float
    presets: dict[str, Callable[[RobotParams, float], LFBGains]]
    variants: tuple[str, ...]
    printed_constants: bool
    tilt_limit: str
    gains_for_k1: Callable[[RobotParams, str, float], LFBGains]

    def build(self, params: RobotParams, gains: LFBGains, variant: str = "corrected"):
        """The controller of ``gains``; ``variant`` one of :attr:`variants`."""
        if variant not in self.variants:
            raise ValueError(f"LFB variant must be one of {self.variants}; got {variant!r}")
        if len(self.variants) > 1:
            return self.controller(params, gains, variant=variant)
        return self.controller(params, gains)


def _paper_gains_for_k1(params: RobotParams, preset: str, k1: float) -> LFBGains:
    """The paper's law's preset at the certified tilt arccos(1/sqrt(k1))."""
    if not k1 > 1.0 + DEFAULT_SINGULAR_GUARD:
        raise ValueError(
            f"k1 must be greater than {1.0 + DEFAULT_SINGULAR_GUARD:g} (1 + the law's "
            f"singularity guard; closer to 1 the law is singular near upright); got {k1!r}"
        )
    return lfb_gains(params, preset, theta_tilde(k1), "paper")


#: The LFB law derived for each plant, by plant name: the paper's (eqs. 9-16 corrected) and
#: the law re-derived for the reaction plant (:mod:`twr.controllers.lfb_reaction`), which has
#: the ``designed`` preset only (the paper's scaling belongs to the paper's plant).
LFB_LAWS: dict[str, LFBLaw] = {
    "paper": LFBLaw(
        controller=LFBController,
        default_theta_tilde_deg=DEFAULT_THETA_TILDE_DEG,
        presets={"designed": design_lfb, "paper": paper_scaling_gains},
        variants=("corrected", "printed"),
        printed_constants=True,
        tilt_limit="the law is singular there",
        gains_for_k1=_paper_gains_for_k1,
    ),
    "reaction": LFBLaw(
        controller=LFBReactionController,
        default_theta_tilde_deg=DEFAULT_REACTION_THETA_TILDE_DEG,
        presets={"designed": design_lfb_reaction},
        variants=("corrected",),
        printed_constants=False,
        tilt_limit="its singularity or the floor",
        gains_for_k1=lambda params, _preset, k1: design_lfb_reaction(params, k1=k1),
    ),
}


def lfb_law(plant: str | Plant) -> LFBLaw:
    """The LFB law derived for ``plant``; a ``ValueError`` naming a plant that has none."""
    plant = get_plant(plant)
    try:
        return LFB_LAWS[plant.name]
    except KeyError:
        raise ValueError(
            f"no LFB law is derived for the plant {plant.name!r} (there is one for "
            f"{sorted(LFB_LAWS)})"
        ) from None


def lfb_gains(
    params: RobotParams,
    preset: str = DEFAULT_GAIN_PRESET,
    theta_tilde: float | None = None,
    plant: str | Plant = "paper",
) -> LFBGains:
    """The gains of the named preset (:data:`GAIN_PRESETS`) certifying |theta| < theta_tilde
    (rad; default :func:`default_theta_tilde_deg` of the plant) for the LFB law of ``plant``
    (:data:`LFB_LAWS`).

    The reaction plant's law has the ``designed`` preset only
    (:func:`twr.controllers.lfb_reaction.design_lfb_reaction`): the paper's scaling belongs
    to the paper's plant.
    """
    plant = get_plant(plant)
    law = lfb_law(plant)
    if theta_tilde is None:
        theta_tilde = math.radians(law.default_theta_tilde_deg)
    try:
        design = law.presets[preset]
    except (KeyError, TypeError):
        names = tuple(law.presets)
        if len(names) == 1:
            raise ValueError(
                f"LFB gain preset of the {plant.name} plant must be {names[0]!r}; got {preset!r}"
            ) from None
        raise ValueError(f"LFB gain preset must be one of {names}; got {preset!r}") from None
    return design(params, theta_tilde)


# --- LQR families and the certified-tilt trade-off --------------------------------------------

#: Baseline LQR weights on z = (xdot - xdot_ref, theta, thetadot) and the torque, by Bryson's
#: rule: 1 m/s of speed error, 0.01 rad of pitch, 1 rad/s of pitch rate and 10 N m of torque
#: cost alike. Q = diag(q_speed, q_pitch, q_rate) in (m/s)^-2, rad^-2, (rad/s)^-2; R = r in
#: (N m)^-2. It is the experiments' baseline for the paper's robot (stated in the report);
#: the default of every other use scales with the robot (:func:`lqr_default_weights`).
LQR_BASE_WEIGHTS: dict[str, float] = {"q_speed": 1.0, "q_pitch": 1.0e4, "q_rate": 1.0, "r": 1.0e-2}


def lqr_default_weights(
    params: RobotParams, theta_tilde: float | None = None
) -> tuple[tuple[float, float, float], float]:
    """(diagonal of Q, R) of the default LQR for the robot ``params``, by Bryson's rule on the
    robot's own scales: its speed scale sqrt(g l) (m/s), the tilt ``theta_tilde`` (rad;
    default :data:`DEFAULT_THETA_TILDE_DEG`), its natural pitch rate sqrt(g/l) (rad/s) and its
    torque scale M g r (N m) each cost 1. Q is in (m/s)^-2, rad^-2, (rad/s)^-2 on
    (xdot - xdot_ref, theta, thetadot), R in (N m)^-2.

    (Scaling the torque by the holding torque at the default tilt instead, about 16 M g r for
    the paper's robot, puts a closed-loop pole near -230 /s that a 100 Hz sampled loop
    cannot follow.)
    """
    if theta_tilde is None:
        theta_tilde = math.radians(DEFAULT_THETA_TILDE_DEG)
    theta_tilde = finite_real(theta_tilde, "theta_tilde", "rad", positive=True, high=math.pi / 2)
    scales = (params.speed_scale, theta_tilde, 1.0 / params.time_scale)
    return tuple(1.0 / s**2 for s in scales), 1.0 / params.torque_scale**2


#: Largest weight of a family's LQR: the Riccati equation is unsolvable in double precision
#: once the weights' ratios pass about 1e16 (and the baseline's q_pitch is 1e4).
MAX_LQR_WEIGHT = 1e12


def lqr_family(params: RobotParams, plant: str | Plant = "paper", **weights: float):
    """LQR on the upright linearisation of ``plant`` with the weights of
    :data:`LQR_BASE_WEIGHTS`, any of them overridden by keyword (``q_speed``, ``q_pitch``,
    ``q_rate``, ``r``).

    The families the comparisons tune are one-parameter slices of this: ``q_speed`` sets how
    fast the speed (the slowest mode) is regulated, ``r`` how much torque the law spends.
    """
    from twr.controllers.lqr import LQRController

    unknown = set(weights) - set(LQR_BASE_WEIGHTS)
    if unknown:
        raise ValueError(
            f"unknown LQR weights {sorted(unknown)}; allowed {sorted(LQR_BASE_WEIGHTS)}"
        )
    for name, value in weights.items():
        finite_real(value, name, positive=True, high=MAX_LQR_WEIGHT)
    w = {**LQR_BASE_WEIGHTS, **weights}
    q = (w["q_speed"], w["q_pitch"], w["q_rate"])
    ctrl = LQRController.lqr(params, q=q, r=w["r"], plant=plant)
    ctrl.weights = w
    return ctrl


def settling_lower_bound(rate: float, band: float = 0.02) -> float:
    """Shortest time (s) in which a mode decaying at ``rate`` (1/s) shrinks to ``band`` of its
    start: ln(1/band)/rate. Any loop whose slowest mode decays at ``rate`` needs at least this
    long to settle within the band (from a generic initial state)."""
    rate = finite_real(rate, "rate", "1/s", positive=True)
    band = finite_real(band, "band", positive=True, high=1.0)
    return math.log(1.0 / band) / rate


def slowest_rate(params: RobotParams, gains: LFBGains) -> float:
    """Decay rate of the slowest linearised mode of the LFB loop, 1/s (-max Re of the poles)."""
    return float(-np.max(lfb_poles(params, gains).real))


def tradeoff_curve(
    params: RobotParams,
    theta_tilde_deg,
    *,
    margin_deg: float = 1.0,
    reference_pitch_deg: float = 28.0,
) -> dict:
    """What a certified tilt costs, for each theta_tilde (degrees, in (0, 90)).

    Returns arrays keyed by name: ``k1``; ``rate_bound_per_s`` (:func:`slowest_rate_bound`,
    reached by :func:`design_lfb`); ``rate_paper_scaling_per_s`` (best slowest rate with kv = 1,
    kw = 1/(1+a)^2); ``settling_bound_s`` (:func:`settling_lower_bound` of the bound);
    ``initial_torque_Nm`` (the designed law's torque at rest at theta_tilde - margin_deg);
    ``holding_torque_Nm`` (static torque at that tilt); ``reference_torque_Nm`` (the designed
    law's torque at rest at ``reference_pitch_deg``, NaN where that is not certified).
    """
    from twr.controllers.lfb import LFBController
    from twr.plants.model import holding_torque

    tt = real_array(theta_tilde_deg, "theta_tilde_deg")
    if tt.ndim != 1:
        raise ValueError(f"theta_tilde_deg must be 1-D (degrees); got shape {tt.shape}")
    margin_deg = finite_real(margin_deg, "margin_deg", "degrees", low=0.0, high=90.0)
    reference_pitch_deg = finite_real(
        reference_pitch_deg, "reference_pitch_deg", "degrees", low=-90.0, high=90.0
    )
    out = {
        k: np.empty_like(tt)
        for k in (
            "k1",
            "rate_bound_per_s",
            "rate_paper_scaling_per_s",
            "settling_bound_s",
            "initial_torque_Nm",
            "holding_torque_Nm",
            "reference_torque_Nm",
        )
    }
    for i, deg in enumerate(tt):
        rad = math.radians(deg)
        designed = design_lfb(params, rad)
        out["k1"][i] = designed.k1
        out["rate_bound_per_s"][i] = slowest_rate_bound(params, designed.k1)
        out["rate_paper_scaling_per_s"][i] = slowest_rate(params, paper_scaling_gains(params, rad))
        out["settling_bound_s"][i] = settling_lower_bound(out["rate_bound_per_s"][i])
        theta0 = math.radians(max(deg - margin_deg, 0.5 * deg))
        ctrl = LFBController(params, designed)
        out["initial_torque_Nm"][i] = float(ctrl([0.0, 0.0, theta0, 0.0]).torque)
        out["holding_torque_Nm"][i] = float(holding_torque(params, theta0))
        ref = math.radians(reference_pitch_deg)
        out["reference_torque_Nm"][i] = (
            float(ctrl([0.0, 0.0, ref, 0.0]).torque) if ref < theta0 else math.nan
        )
    out["theta_tilde_deg"] = tt
    out["theta0_deg"] = np.maximum(tt - margin_deg, 0.5 * tt)
    return out


# --- the turning plant ------------------------------------------------------------------------


def default_yaw_gain(params: RobotParams) -> float:
    """Rate of the turning LFB's yaw-rate loop, 1/s: the robot's natural rate sqrt(g/l) (7.2 /s
    for the paper's robot, 10.5 /s for the hobby robot), the scale its pitch moves on."""
    return 1.0 / params.time_scale


def lfb_turning(
    params: RobotParams,
    theta_tilde: float | None = None,
    *,
    gains: LFBGains | None = None,
    yaw_gain: float | None = None,
    variant: str = "turning",
) -> LFBTurningController:
    """The turning LFB law (:mod:`twr.controllers.lfb_turning`): the reaction law's designed
    gains for ``theta_tilde`` (rad; default :data:`DEFAULT_REACTION_THETA_TILDE_DEG`), or the
    ``gains`` given, and the yaw-rate loop at ``yaw_gain`` (1/s; default
    :func:`default_yaw_gain`)."""
    if gains is None:
        gains = lfb_gains(params, DEFAULT_GAIN_PRESET, theta_tilde, "reaction")
    if yaw_gain is None:
        yaw_gain = default_yaw_gain(params)
    return LFBTurningController(params, gains, yaw_gain, variant=variant)


def lqr_turning_default_weights(
    params: RobotParams, theta_tilde: float | None = None
) -> tuple[tuple[float, float, float, float], float]:
    """(diagonal of Q on (v - v_ref, theta, thetadot, psidot - psidot_ref), R per wheel) of the
    default turning LQR: the planar default weights (:func:`lqr_default_weights`), the yaw
    rate's by Bryson's rule on sqrt(g/l), and R = 2 r per wheel, so that its T channel is the
    planar default LQR of the reaction plant (:mod:`twr.controllers.lqr_turning`)."""
    q, r = lqr_default_weights(params, theta_tilde)
    return (*q, params.time_scale**2), 2.0 * r


def lqr_turning(params: RobotParams, q=None, r: float | None = None) -> LQRTurningController:
    """The turning LQR of the weights ``q`` (4) and ``r`` (per wheel), each defaulting to
    :func:`lqr_turning_default_weights`."""
    q_default, r_default = lqr_turning_default_weights(params)
    return LQRTurningController.lqr(
        params, q_default if q is None else q, r_default if r is None else r
    )
