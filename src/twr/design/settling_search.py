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

The objective jumps with the gains (the 2 % speed band after an excursion of tens of m/s), so
a result carries its evidence: the best of each seed's search, the number of runs, and the
optimum re-evaluated at a finer step over a longer horizon (``report_dt_s``,
``report_horizon_factor``); a settling time within :data:`HORIZON_HOLD` of the end of its run
is flagged as cut by the horizon (it may leave the band after it), to be read "more than".
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from twr.controllers.lfb import LFBController, LFBGains, k1_for_theta_tilde
from twr.design import design_lfb
from twr.design.matching import loop_settling_time
from twr.params import RobotParams, finite_real, real_array, whole_number

__all__ = [
    "SearchSettings",
    "QUANTITIES",
    "HORIZON_HOLD",
    "settling_score",
    "search_fastest_settling",
    "settling_text",
]

#: What is minimised: the pitch's 2 % settling time, or the loop's (pitch and speed).
QUANTITIES = ("pitch", "loop")
#: A settling time counts as measured only if the signal then stayed in its band for this
#: fraction of the run; closer to the end it is cut by the horizon (SS's 87 degree loop: 59.1 s
#: of a 60 s run, 76.3 s over 200 s).
HORIZON_HOLD = 0.2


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
    seeds : tuple of int
        More seeds, each a search of its own; the best of all is kept, the best of each
        reported.
    budgets : tuple of (int, int)
        More budgets (popsize, maxiter), each searched with every seed: whether a larger or
        smaller budget finds the same optimum is the evidence of how hard the search looked.
    report_dt_s : float
        RK4 step at which the optimum is re-evaluated for the report, s.
    report_horizon_factor : float
        The re-evaluation runs this many times the search's horizon (>= 1).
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
    seeds: tuple[int, ...] = ()
    budgets: tuple[tuple[int, int], ...] = ()
    report_dt_s: float = 1e-3
    report_horizon_factor: float = 2.0

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        pitch = finite_real(self.pitch0_deg, "pitch0_deg", "degrees", positive=True)
        if not pitch < 90.0:
            raise ValueError(f"pitch0_deg must be in (0, 90) degrees; got {self.pitch0_deg}")
        put("pitch0_deg", pitch)
        put("speed_ref_m_s", finite_real(self.speed_ref_m_s, "speed_ref_m_s", "m/s"))
        for name in ("t_final_pitch_s", "t_final_loop_s"):
            put(name, finite_real(getattr(self, name), name, "s", positive=True, high=MAX_T_S))
        for name in ("dt_s", "report_dt_s"):
            put(name, finite_real(getattr(self, name), name, "s", positive=True, high=MAX_DT_S))
        for name in ("log10_kd", "log10_kw"):
            box = real_array(getattr(self, name), name)
            if box.shape != (2,) or not -LOG10_SPAN <= box[0] < box[1] <= LOG10_SPAN:
                raise ValueError(
                    f"{name} must be (low, high) decades with -{LOG10_SPAN:g} <= low < high <= "
                    f"{LOG10_SPAN:g}; got {getattr(self, name)!r}"
                )
            put(name, (float(box[0]), float(box[1])))
        put("seed", whole_number(self.seed, "seed", high=2**63 - 1))
        put("seeds", tuple(whole_number(s, "seeds", high=2**63 - 1) for s in self.seeds))
        put("budgets", tuple(tuple(b) for b in self.budgets))
        for popsize, maxiter in ((self.popsize, self.maxiter), *self.budgets):
            whole_number(popsize, "popsize", low=2, high=MAX_POPSIZE)
            whole_number(maxiter, "maxiter", low=1, high=MAX_MAXITER)
        put(
            "report_horizon_factor",
            finite_real(self.report_horizon_factor, "report_horizon_factor", low=1.0, high=100.0),
        )


#: Bounds of a search: horizons of at most MAX_T_S, steps of at most MAX_DT_S (s), gains
#: within 10^+-LOG10_SPAN, and the differential evolution's budget.
MAX_T_S, MAX_DT_S, LOG10_SPAN = 1e4, 0.1, 12.0
MAX_POPSIZE, MAX_MAXITER = 1000, 10_000


def settling_score(
    params: RobotParams,
    gains: LFBGains,
    settings: SearchSettings,
    quantity: str = "pitch",
    *,
    dt: float | None = None,
    horizon_factor: float = 1.0,
) -> tuple[float, dict]:
    """Score (s) of one candidate and what was measured: the settling time of ``quantity``
    (:data:`QUANTITIES`) if it settled within the horizon, else the horizon plus the final
    distance (pitch over its start, speed error in m/s); inf if the start is not certified
    or the run fell. ``dt`` (default the search's) and ``horizon_factor`` re-evaluate a
    candidate; ``info`` flags a settling time within :data:`HORIZON_HOLD` of the end as
    ``pitch_cut``/``loop_cut`` (True: read it as more than the horizon)."""
    from twr.sim.simulate import SimStatus, simulate_substepped

    if quantity not in QUANTITIES:
        raise ValueError(f"quantity must be one of {QUANTITIES}; got {quantity!r}")
    horizon_factor = finite_real(horizon_factor, "horizon_factor", low=1.0, high=100.0)
    if dt is not None:
        dt = finite_real(dt, "dt", "s", positive=True, high=MAX_DT_S)
    ctrl = LFBController(params, gains)
    theta0 = math.radians(settings.pitch0_deg)
    x0 = np.array([0.0, 0.0, theta0, 0.0])
    ref = settings.speed_ref_m_s
    info = {"certified": bool(ctrl.in_region(x0, ref))}
    if not info["certified"]:
        return math.inf, info
    t_final = settings.t_final_pitch_s if quantity == "pitch" else settings.t_final_loop_s
    t_final *= horizon_factor
    step = settings.dt_s if dt is None else dt
    t_final = round(t_final / step) * step
    info["t_final_s"] = t_final
    # a candidate RK4 cannot integrate at dt runs at a finer step, not as a fall
    tr = simulate_substepped(
        params=params,
        controller=ctrl,
        initial_state=x0,
        t_final=t_final,
        dt=step,
        record_every=5,
        speed_ref=ref,
        engine="c",
    )
    info["substeps"] = tr.meta["substeps"]
    if tr.status != SimStatus.COMPLETED:
        return math.inf, {**info, "status": int(tr.status)}
    for name in QUANTITIES:
        value = loop_settling_time(tr, name)
        info[f"{name}_s"] = value
        info[f"{name}_cut"] = bool(
            math.isfinite(value) and t_final - value < HORIZON_HOLD * t_final
        )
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

    per_seed = []
    budgets = ((settings.popsize, settings.maxiter), *settings.budgets)
    for (popsize, maxiter), seed in itertools.product(budgets, (settings.seed, *settings.seeds)):
        before = runs
        found = differential_evolution(
            score,
            bounds=[settings.log10_kd, settings.log10_kw],
            popsize=popsize,
            maxiter=maxiter,
            seed=seed,
            polish=False,
            tol=0.0,
            init="sobol",
            x0=start,  # the designed gains (kv folded in) are one member: it can only improve
        )
        g = gains_of(found.x)
        per_seed.append(
            {
                "seed": seed,
                "popsize": popsize,
                "maxiter": maxiter,
                "score_s": float(found.fun),
                "kd": g.kd,
                "kw": g.kw,
                "runs": runs - before,
            }
        )
    best = min(per_seed, key=lambda r: r["score_s"])
    gains = LFBGains(k1=k1, kd=best["kd"], kv=1.0, kw=best["kw"])
    score_s, info = settling_score(params, gains, settings, quantity)
    # the optimum at the reporting step over a longer horizon: a jumpy objective scored at
    # the search's coarse step may not hold there
    _, report = settling_score(
        params,
        gains,
        settings,
        quantity,
        dt=settings.report_dt_s,
        horizon_factor=settings.report_horizon_factor,
    )
    n_seeds = 1 + len(settings.seeds)
    tried = ", ".join(f"{p}/{g}" for p, g in budgets)
    return {
        "score_s": score_s,
        "theta_tilde_deg": float(theta_tilde_deg),
        "quantity": quantity,
        "k1": k1,
        "kd": gains.kd,
        "kv": gains.kv,
        "kw": gains.kw,
        "certified": info["certified"],
        # as reported: at report_dt_s over report_horizon_factor times the horizon
        "pitch_settling_s": report.get("pitch_s", math.nan),
        "loop_settling_s": report.get("loop_s", math.nan),
        "pitch_settling_cut": report.get("pitch_cut", False),
        "loop_settling_cut": report.get("loop_cut", False),
        "report_dt_s": settings.report_dt_s,
        "report_t_final_s": report.get("t_final_s", math.nan),
        # as scored by the search, at its step and horizon
        "search_pitch_settling_s": info.get("pitch_s", math.nan),
        "search_loop_settling_s": info.get("loop_s", math.nan),
        "search_pitch_settling_cut": info.get("pitch_cut", False),
        "search_loop_settling_cut": info.get("loop_cut", False),
        "runs": runs,
        "per_seed": per_seed,
        "evidence": f"the best found with {runs} runs ({n_seeds} seed(s) x {len(budgets)} "
        f"budget(s) of differential evolution, popsize/generations {tried}, at "
        f"dt = {settings.dt_s:g} s; best of each: "
        + ", ".join(f"{r['score_s']:.1f} s" for r in per_seed)
        + f"), re-evaluated at dt = {settings.report_dt_s:g} s over "
        f"{report.get('t_final_s', math.nan):g} s",
    }


def settling_text(found: dict, quantity: str) -> str:
    """The reported settling time of ``quantity`` of a search result, in words: "N s", "more
    than the T s horizon" when it was cut by the horizon, or "not settled within T s"."""
    value = found[f"{quantity}_settling_s"]
    horizon = found.get("report_t_final_s", math.nan)
    if not math.isfinite(value):
        return f"not settled within {horizon:g} s"
    if found.get(f"{quantity}_settling_cut", False):
        return f"more than the {horizon:g} s horizon (in the band from {value:.1f} s)"
    return f"{value:.1f} s"
