"""The LFB law's certified stability region (eqs. 17-18) against what converges in simulation.

- :func:`levels`: theta_tilde and the Omega_0 / Omega_1 levels, corrected and as printed.
- :func:`level_set_grid`: V0 and V1 on a (theta, thetadot) grid at a given speed, with the
  certified masks of both constants.
- :func:`classify`: the outcome of each simulated member (converged, in transit, failed).
- :func:`empirical_roa`: one batch simulation over a grid of initial states, the converged
  fraction with a Wilson 95 % interval and, for the LFB law, the confusion matrix of
  certified against converged.
- :func:`search_printed_counterexample`: states the printed constants certify and the
  corrected ones do not, simulated until one fails (a trajectory that disproves the printed
  region).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twr.controllers import lfb_reaction
from twr.controllers.lfb import V0, LFBController, omega0_level
from twr.params import RobotParams, finite_real, real_array, whole_number
from twr.plants import Plant
from twr.plants.model import THETA, THETADOT, XDOT
from twr.sim.mujoco import SPEED_REF_MAX
from twr.sim.simulate import SimStatus, Trajectory, simulate

__all__ = [
    "Outcome",
    "CONVERGENCE_BALL",
    "levels",
    "level_set_grid",
    "wilson_interval",
    "classify",
    "confusion_matrix",
    "RoaResult",
    "empirical_roa",
    "search_printed_counterexample",
    "max_lyapunov_increase",
]


class Outcome:
    """Outcome codes of a simulated member."""

    CONVERGED = 0  #: completed, and the final state is inside :data:`CONVERGENCE_BALL`
    TRANSIT = 1  #: completed (did not fall), but not yet inside the ball at the horizon
    FAILED = 2  #: fell, reached the law's singularity or became non-finite
    NAMES = ("converged", "in transit", "failed")


#: The final state counts as converged inside this ball around the equilibrium: |theta| below
#: 2 deg, |thetadot| below 10 deg/s and |xdot - xdot_ref| below 0.5 m/s.
CONVERGENCE_BALL = {"pitch_deg": 2.0, "pitch_rate_deg_s": 10.0, "speed_m_s": 0.5}


def levels(params: RobotParams, lfb: LFBController) -> dict[str, float]:
    """theta_tilde and the certified tilt where the guard stops the law (deg), and the levels
    of Omega_0 and Omega_1 with both constants (for the reaction plant's law, which has no
    printed constant, the corrected ones only)."""
    out = {
        "theta_tilde_deg": math.degrees(lfb.theta_tilde),
        "certified_tilt_deg": math.degrees(lfb.certified_tilt),
        "omega0_level": lfb.omega0_level(),
        "omega1_level": lfb.omega1_level(),
    }
    if isinstance(lfb, lfb_reaction.LFBReactionController):
        return out
    return {
        **out,
        "omega0_level_printed": lfb.omega0_level("printed"),
        "omega1_level_printed": lfb.omega1_level("printed"),
        "printed_over_corrected": lfb.omega0_level("printed") / lfb.omega0_level(),
    }


#: Most values of one axis of a plane grid (a grid of 1e4 x 1e4 states is 3.2 GB).
MAX_AXIS = 10_000


def _plane_states(theta_deg, rate_deg_s, speed=0.0):
    speed = finite_real(speed, "speed", "m/s")
    axes = [
        real_array(v, name) for v, name in ((theta_deg, "theta_deg"), (rate_deg_s, "rate_deg_s"))
    ]
    for axis, name in zip(axes, ("theta_deg", "rate_deg_s"), strict=True):
        if axis.ndim != 1 or axis.size > MAX_AXIS:
            raise ValueError(f"{name} must be 1-D with at most {MAX_AXIS} values; got {axis.shape}")
    th, rt = np.meshgrid(np.radians(axes[0]), np.radians(axes[1]), indexing="ij")
    states = np.zeros(th.shape + (4,))
    states[..., XDOT] = speed
    states[..., THETA] = th
    states[..., THETADOT] = rt
    return states


def level_set_grid(
    params: RobotParams,
    lfb: LFBController,
    theta_deg,
    rate_deg_s,
    *,
    speed: float = 0.0,
    speed_ref: float = 0.0,
) -> dict[str, np.ndarray]:
    """V0 and V1 on the grid theta_deg x rate_deg_s (physical units) at wheel speed ``speed``
    (m/s), and whether each point is certified (in Omega_1) with each constant (for the
    reaction plant's law, which has no printed constant, ``certified_printed`` is None)."""
    states = _plane_states(theta_deg, rate_deg_s, speed)
    speed_ref = finite_real(speed_ref, "speed_ref", "m/s")
    thetap = states[..., THETADOT] * params.time_scale
    reaction = isinstance(lfb, lfb_reaction.LFBReactionController)
    if reaction:
        v0 = lfb_reaction.V0(states[..., THETA], thetap, lfb.gains.k1, params)
    else:
        v0 = V0(states[..., THETA], thetap, lfb.gains.k1, params.a)
    return {
        "theta_deg": np.asarray(theta_deg, dtype=float),
        "rate_deg_s": np.asarray(rate_deg_s, dtype=float),
        "V0": np.where(np.abs(states[..., THETA]) < lfb.certified_tilt, v0, np.nan),
        "V1": np.where(
            np.abs(states[..., THETA]) < lfb.certified_tilt,
            lfb.lyapunov(states, speed_ref),
            np.nan,
        ),
        "certified": lfb.in_region(states, speed_ref),
        "certified_printed": None if reaction else lfb.in_region(states, speed_ref, "printed"),
    }


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % for the default z)."""
    n = whole_number(n, "n")
    if n == 0:  # no trials: no interval
        return (math.nan, math.nan)
    successes = whole_number(successes, "successes", high=n)
    z = finite_real(z, "z", positive=True, high=100.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def classify(traj: Trajectory, ball: dict | None = None) -> np.ndarray:
    """Outcome code (:class:`Outcome`) of each member of a batch trajectory."""
    ball = ball or CONVERGENCE_BALL
    status = np.atleast_1d(np.asarray(traj.status))
    state = traj.state if traj.batched else traj.state[None]
    last = state[:, -1, :]
    ref = traj.meta["speed_ref"]
    inside = (
        (np.abs(np.degrees(last[:, THETA])) < ball["pitch_deg"])
        & (np.abs(np.degrees(last[:, THETADOT])) < ball["pitch_rate_deg_s"])
        & (np.abs(last[:, XDOT] - ref) < ball["speed_m_s"])
    )
    out = np.where(inside, Outcome.CONVERGED, Outcome.TRANSIT)
    return np.where(status != SimStatus.COMPLETED, Outcome.FAILED, out).astype(int)


def confusion_matrix(certified, outcome) -> dict[str, int]:
    """Counts of certified / not certified against converged / in transit / failed."""
    certified = np.asarray(certified, dtype=bool).ravel()
    outcome = real_array(outcome, "outcome").ravel()
    if outcome.shape != certified.shape:
        raise ValueError(f"outcome must hold one code per certified flag; got {outcome.shape}")
    out = {}
    for cname, cmask in (("certified", certified), ("not_certified", ~certified)):
        for code, oname in enumerate(Outcome.NAMES):
            out[f"{cname}_{oname.replace(' ', '_')}"] = int(np.sum(cmask & (outcome == code)))
    return out


def max_lyapunov_increase(traj: Trajectory, mask=None) -> float:
    """Largest rise of the Lyapunov function from one integration step to the next, over the
    members selected by ``mask`` (all by default); V1 must never rise along the LFB loop.
    From the engine's step metrics (``lyapunov_max_rise``); a trajectory without them (read
    from a file) falls back to its recorded samples, which can miss a rise between them."""
    sm = traj.step_metrics
    if sm is not None and "lyapunov_max_rise" in sm:
        rise = np.atleast_1d(np.asarray(sm["lyapunov_max_rise"], dtype=float))
        if mask is not None:
            rise = rise[np.asarray(mask, dtype=bool).ravel()]
        rise = rise[np.isfinite(rise)]
        return float(rise.max()) if rise.size else 0.0
    lyap = traj.lyapunov if traj.batched else traj.lyapunov[None]
    if mask is not None:
        lyap = lyap[np.asarray(mask, dtype=bool)]
    if lyap.size == 0 or lyap.shape[-1] < 2:
        return 0.0
    with np.errstate(invalid="ignore"):
        rise = np.diff(lyap, axis=-1)
    rise = rise[np.isfinite(rise)]
    return float(rise.max()) if rise.size else 0.0


@dataclass
class RoaResult:
    """Empirical region of attraction on a (theta, thetadot) grid."""

    theta_deg: np.ndarray
    rate_deg_s: np.ndarray
    outcome: np.ndarray  # (n_theta, n_rate) Outcome codes
    converged_fraction: float
    interval: tuple[float, float]
    certified: np.ndarray | None = None
    confusion: dict | None = None
    max_v1_increase_certified: float = math.nan

    def to_dict(self) -> dict:
        d = {
            "n_states": int(self.outcome.size),
            "converged_fraction": self.converged_fraction,
            "converged_fraction_ci95": list(self.interval),
            "transit_fraction": float(np.mean(self.outcome == Outcome.TRANSIT)),
            "failed_fraction": float(np.mean(self.outcome == Outcome.FAILED)),
        }
        if self.confusion is not None:
            d["confusion"] = self.confusion
            d["certified_failed"] = self.confusion["certified_failed"]
            d["certified_fraction"] = float(np.mean(self.certified))
            d["max_v1_increase_certified"] = self.max_v1_increase_certified
        return d


def empirical_roa(
    params: RobotParams,
    controller,
    theta_deg,
    rate_deg_s,
    *,
    t_final: float,
    dt: float = 2e-3,
    record_every: int = 50,
    speed: float = 0.0,
    speed_ref: float = 0.0,
    ball: dict | None = None,
    engine: str | None = None,
    robot: RobotParams | None = None,
    plant: str | Plant = "paper",
    torque_limit: float | None = None,
) -> RoaResult:
    """Simulate every grid state as one batch and classify it. For an LFB controller (either
    plant's law) the certified mask (corrected constants) and the confusion matrix are
    included; a certified state that fails is a bug of the certificate and shows in
    ``confusion["certified_failed"]``. ``robot`` (default ``params``) is the simulated robot,
    ``plant`` its plant model (a :class:`twr.plants.Plant` or its name), ``torque_limit``
    (N m) the motors' symmetric limit (None: unlimited)."""
    states = _plane_states(theta_deg, rate_deg_s, speed)
    shape = states.shape[:-1]
    kwargs = {} if engine is None else {"engine": engine}
    traj = simulate(
        params=robot if robot is not None else params,
        controller=controller,
        initial_state=states.reshape(-1, 4),
        t_final=t_final,
        dt=dt,
        record_every=record_every,
        speed_ref=speed_ref,
        plant=plant,
        torque_limit=torque_limit,
        **kwargs,
    )
    outcome = classify(traj, ball).reshape(shape)
    conv = int(np.sum(outcome == Outcome.CONVERGED))
    result = RoaResult(
        theta_deg=np.asarray(theta_deg, dtype=float),
        rate_deg_s=np.asarray(rate_deg_s, dtype=float),
        outcome=outcome,
        converged_fraction=conv / outcome.size,
        interval=wilson_interval(conv, outcome.size),
    )
    if isinstance(controller, LFBController | lfb_reaction.LFBReactionController):
        cert = controller.in_region(states, speed_ref)
        result.certified = cert
        result.confusion = confusion_matrix(cert, outcome)
        result.max_v1_increase_certified = max_lyapunov_increase(traj, cert.ravel())
    return result


#: Most samples of the counterexample search (each is a run of the batch).
MAX_SAMPLES = 10**6


def search_printed_counterexample(
    params: RobotParams,
    lfb: LFBController,
    *,
    n_samples: int = 400,
    t_final: float = 5.0,
    dt: float = 1e-3,
    seed: int = 0,
    speed_ref: float = 0.0,
):
    """Sample states (at zero speed error) that the printed constants certify and the
    corrected ones do not, simulate them as one batch, and return a dict with the number
    sampled, the number that failed and the first failing state and its trajectory (None if
    none failed). Points are drawn uniformly in |theta| < theta_tilde and |theta'| below the
    printed Omega_0 bound, and kept when in the printed-only part of Omega_1."""
    n_samples = whole_number(n_samples, "n_samples", low=1, high=MAX_SAMPLES)
    # the reference of the sampled runs; a huge one overflows V1 at every sample
    speed_ref = finite_real(speed_ref, "speed_ref", "m/s", low=-SPEED_REF_MAX, high=SPEED_REF_MAX)
    rng = np.random.default_rng(whole_number(seed, "seed", high=2**63 - 1))
    k1, a = lfb.gains.k1, params.a
    tt = lfb.theta_tilde
    level_p = omega0_level(k1, a, "printed")
    keep = []
    while sum(len(k) for k in keep) < n_samples:
        th = rng.uniform(-tt, tt, 4 * n_samples)
        c2 = k1 * np.cos(th) ** 2 - 1.0
        bound = np.sqrt(2 * level_p / np.maximum(c2, 1e-12))
        thp = rng.uniform(-1.0, 1.0, th.size) * bound
        st = np.zeros((th.size, 4))
        st[:, XDOT] = speed_ref
        st[:, THETA] = th
        st[:, THETADOT] = thp / params.time_scale
        sel = lfb.in_region(st, speed_ref, "printed") & ~lfb.in_region(st, speed_ref)
        keep.append(st[sel])
    states = np.concatenate(keep)[:n_samples]
    traj = simulate(
        params=params,
        controller=lfb,
        initial_state=states,
        t_final=t_final,
        dt=dt,
        record_every=10,
        speed_ref=speed_ref,
    )
    failed = np.asarray(traj.status) != SimStatus.COMPLETED
    out = {
        "n_sampled": int(len(states)),
        "n_failed": int(failed.sum()),
        "failed_fraction": float(failed.mean()),
        "state": None,
        "trajectory": None,
    }
    if failed.any():
        i = int(np.nonzero(failed)[0][0])
        out["state"] = states[i]
        out["trajectory"] = traj[i]
        out["V1"] = float(lfb.lyapunov(states[i], speed_ref))
        out["status"] = SimStatus(int(traj.status[i])).name.lower()
    return out
