"""A numerical search for the fastest-settling certified LFB gains (a search, not a proof).

The slowest-rate bound of :mod:`twr.design` bounds the decay rate of the slowest *linear mode*
for a given theta_tilde (the other modes decay faster); it does not bound the settling time of
one signal from a large tilt (a slow mode may hardly show in the pitch, and the transient from
85 degrees is nonlinear). So the
question "can certified gains settle within 10 s?" is answered here by searching: for a fixed
k1 (theta_tilde), :func:`scipy.optimize.differential_evolution` over (log10 kd, log10 kw)
minimises the 2 % settling time of the pitch, or of the whole loop (the later of pitch and
speed), of the nonlinear loop simulated on the C engine from the start state.

kv is fixed to 1 without loss: scaling (kd, kw) by c and kv by 1/c leaves the law
(kv Z) and the certified region (V1 < kd level scales with c) unchanged.

A candidate counts only if the start state is certified (inside Omega_1); a candidate that
does not settle within the horizon scores the horizon plus how far it still is from the
target, so the search has a slope to follow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .controllers.lfb import LFBController, LFBGains, k1_for_theta_tilde
from .design import design_lfb
from .matching import loop_settling_time
from .params import RobotParams

__all__ = ["SearchSettings", "QUANTITIES", "settling_score", "search_fastest_settling"]

#: What is minimised: the pitch's 2 % settling time, or the loop's (pitch and speed).
QUANTITIES = ("pitch", "loop")


@dataclass(frozen=True)
class SearchSettings:
    """Start, horizon and effort of the search.

    Attributes
    ----------
    pitch0_deg : float
        Initial pitch from rest, degrees.
    speed_ref_m_s : float
        Speed reference, m/s.
    t_final_pitch_s, t_final_loop_s : float
        Horizon of each candidate run when minimising the pitch's or the loop's settling, s.
    dt_s : float
        RK4 step, s.
    log10_kd, log10_kw : (float, float)
        Search box of the gains (decades).
    popsize, maxiter : int
        Differential evolution's population multiplier and generations.
    seed : int
        Seed of the search (the result is reproducible).
    """

    pitch0_deg: float = 85.0
    speed_ref_m_s: float = 0.5
    t_final_pitch_s: float = 20.0
    t_final_loop_s: float = 60.0
    dt_s: float = 2e-3
    log10_kd: tuple[float, float] = (-1.0, 4.0)
    log10_kw: tuple[float, float] = (-4.0, 2.0)
    popsize: int = 8
    maxiter: int = 12
    seed: int = 2026

    def __post_init__(self) -> None:
        if not 0.0 < self.pitch0_deg < 90.0:
            raise ValueError(f"pitch0_deg must be in (0, 90) degrees; got {self.pitch0_deg}")
        for name in ("t_final_pitch_s", "t_final_loop_s", "dt_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0 s; got {getattr(self, name)}")
        if self.popsize < 2 or self.maxiter < 1:
            raise ValueError("popsize must be >= 2 and maxiter >= 1")


def settling_score(
    params: RobotParams, gains: LFBGains, settings: SearchSettings, quantity: str = "pitch"
) -> tuple[float, dict]:
    """Score (s) of one candidate and what was measured: the settling time of ``quantity``
    (:data:`QUANTITIES`) if it settled within the horizon, else the horizon plus the final
    distance (pitch over its start, speed error in m/s); inf if the start is not certified
    or the run fell."""
    from .simulate import SimStatus, simulate_substepped

    if quantity not in QUANTITIES:
        raise ValueError(f"quantity must be one of {QUANTITIES}; got {quantity!r}")
    ctrl = LFBController(params, gains)
    theta0 = math.radians(settings.pitch0_deg)
    x0 = np.array([0.0, 0.0, theta0, 0.0])
    ref = settings.speed_ref_m_s
    info = {"certified": bool(ctrl.in_region(x0, ref))}
    if not info["certified"]:
        return math.inf, info
    t_final = settings.t_final_pitch_s if quantity == "pitch" else settings.t_final_loop_s
    # a candidate RK4 cannot integrate at dt runs at a finer step, not as a fall
    tr = simulate_substepped(
        params=params,
        controller=ctrl,
        initial_state=x0,
        t_final=t_final,
        dt=settings.dt_s,
        record_every=5,
        speed_ref=ref,
        engine="c",
    )
    info["substeps"] = tr.meta["substeps"]
    if tr.status != SimStatus.COMPLETED:
        return math.inf, {**info, "status": int(tr.status)}
    info["pitch_s"] = loop_settling_time(tr, "pitch")
    info["loop_s"] = loop_settling_time(tr, "loop")
    t = info[f"{quantity}_s"]
    if math.isfinite(t):
        return t, info
    far = abs(tr.theta[-1]) / theta0
    if quantity == "loop":
        far += abs(tr.xdot[-1] - ref)
    return t_final * (1.0 + far), info


def search_fastest_settling(
    params: RobotParams, theta_tilde_deg: float, settings: SearchSettings, quantity: str
) -> dict:
    """Differential evolution over (log10 kd, log10 kw), kv = 1, k1 from ``theta_tilde_deg``:
    the best gains found for ``quantity`` and their pitch and loop settling times (NaN: not
    settled within the horizon), with the number of runs. The designed gains
    (:func:`twr.design.design_lfb`) seed the population."""
    from scipy.optimize import differential_evolution

    if not settings.pitch0_deg < theta_tilde_deg < 90.0:
        raise ValueError(
            f"theta_tilde_deg must be in ({settings.pitch0_deg:g}, 90) to certify the start; "
            f"got {theta_tilde_deg}"
        )
    k1 = k1_for_theta_tilde(math.radians(theta_tilde_deg))
    runs = 0

    designed = design_lfb(params, math.radians(theta_tilde_deg))
    start = np.clip(
        np.log10([designed.kd * designed.kv, designed.kw * designed.kv]),
        [settings.log10_kd[0], settings.log10_kw[0]],
        [settings.log10_kd[1], settings.log10_kw[1]],
    )

    def gains_of(x) -> LFBGains:
        return LFBGains(k1=k1, kd=10.0 ** x[0], kv=1.0, kw=10.0 ** x[1])

    def score(x) -> float:
        nonlocal runs
        runs += 1
        s, _ = settling_score(params, gains_of(x), settings, quantity)
        return s if math.isfinite(s) else 1e6

    best = differential_evolution(
        score,
        bounds=[settings.log10_kd, settings.log10_kw],
        popsize=settings.popsize,
        maxiter=settings.maxiter,
        seed=settings.seed,
        polish=False,
        tol=0.0,
        init="sobol",
        x0=start,  # the designed gains (kv folded in) are one member: the search can only improve
    )
    gains = gains_of(best.x)
    score_s, info = settling_score(params, gains, settings, quantity)
    return {
        "score_s": score_s,
        "theta_tilde_deg": float(theta_tilde_deg),
        "quantity": quantity,
        "k1": k1,
        "kd": gains.kd,
        "kv": gains.kv,
        "kw": gains.kw,
        "certified": info["certified"],
        "pitch_settling_s": info.get("pitch_s", math.nan),
        "loop_settling_s": info.get("loop_s", math.nan),
        "runs": runs,
    }
