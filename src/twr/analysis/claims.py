"""The paper's claims and the rules that judge them from the measured metrics.

Each :class:`ClaimRule` quotes the paper, names the experiments it needs and holds a small
function ``judge(metrics) -> (measured, verdict)`` over the metrics of those experiments
(``metrics[name]`` is an experiment's ``metrics`` dict); the functions and their thresholds
live in :mod:`twr.analysis.judges`. Each rule states its thresholds in ``rule`` and what else the
verdict depends on in :data:`DEPENDS_ON`, so the report shows exactly how a verdict follows from
the numbers; nothing in the claims table is written by hand.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from twr.analysis.judges import (
    CLAIM_SETTLING_S,
    FINAL_PITCH_TOL_DEG,
    FINAL_SPEED_TOL,
    ISE_MARGIN,
    NOT_TESTED,
    OSCILLATING_COUNT,
    SMOOTH_SPEED_FACTOR,
    SMOOTHER_RATIO,
    VERDICTS,
    _c1_demand,
    _c1_ise,
    _c2_linear_fails,
    _c3_oscillates,
    _c3_smoother,
    _e1_settles,
    _e1_stabilises,
    _e1_tracks,
    _region,
    _region_lqr_computable,
    _robust,
)

__all__ = ["VERDICTS", "ClaimRule", "CLAIMS", "DEPENDS_ON", "judge_all"]


@dataclass(frozen=True)
class ClaimRule:
    id: str
    claim: str
    source: str
    needs: tuple[str, ...]
    rule: str
    judge: Callable[[dict], tuple[str, str]]


CLAIMS: tuple[ClaimRule, ...] = (
    ClaimRule(
        "e1_stabilises_from_85deg",
        "all the states converge to the origin with a smooth speed tracking",
        "Sec. IV, Fig. 3",
        ("E1",),
        f"holds: both certified gain sets end within {FINAL_PITCH_TOL_DEG:g}° and "
        f"{FINAL_SPEED_TOL:g} m/s of the target after 10 time constants of their slowest linear "
        "mode; partly: neither falls but not both converge; does not hold: one falls",
        _e1_stabilises,
    ),
    ClaimRule(
        "e1_settles_within_10s",
        "All the states converge to steady state condition with an acceptable overshoot, "
        "settling within 10 seconds and no steady state error",
        "Sec. IV, Fig. 3; Sec. V (1)",
        ("E1", "SS"),
        f"holds: the search finds certified gains whose loop (pitch and speed) 2 % settling "
        f"time is ≤ {CLAIM_SETTLING_S:g} s; partly: it finds only a pitch that settles by then; "
        "does not hold otherwise (all from a search, not a proof)",
        _e1_settles,
    ),
    ClaimRule(
        "e1_tracks_speed",
        "a smooth speed tracking ... no steady state error",
        "Sec. IV, Fig. 3; Sec. V (1)",
        ("E1",),
        f"does not hold: final speed error > {FINAL_SPEED_TOL:g} m/s; holds: speed never leaves "
        f"the reference by more than {SMOOTH_SPEED_FACTOR:g}× the reference; partly otherwise",
        _e1_tracks,
    ),
    ClaimRule(
        "c1_lfb_less_control_demand",
        "[with the same settling time the LFB controller] demands less control input",
        "Sec. IV, first comparison",
        ("C1",),
        "per LQR family (twr.design.pareto.FAMILIES) matched to the same settling time: LFB peak "
        "torque and ∫T² both below the LQR's; holds against every family: holds; some: partly; "
        "none: does not hold",
        _c1_demand,
    ),
    ClaimRule(
        "c1_lfb_higher_ise",
        "This produces higher integrated squared error of pitch",
        "Sec. IV, first comparison",
        ("C1",),
        f"per LQR family: ISE ratio LFB/LQR > {ISE_MARGIN:g}; holds against every family: "
        "holds; some: partly; none: does not hold",
        _c1_ise,
    ),
    ClaimRule(
        "c2_linear_fails_from_28deg",
        "the BL controller could not stabilize the system and caused large oscillations",
        "Sec. IV, second comparison (28°)",
        ("C2",),
        "holds: for both LFB gain sets the linear loop with the same polynomial fails (falls) "
        "from 28° while the LFB does not; partly: for one; does not hold: for none",
        _c2_linear_fails,
    ),
    ClaimRule(
        "c3_lfb_smoother_torque",
        "although the LFB controller settles slowly it drops down the control demand over "
        "transition very smoothly and gradually",
        "Sec. IV, third comparison (86°)",
        ("C3",),
        f"per LQR family matched to the same T(0): LFB torque total variation < "
        f"{SMOOTHER_RATIO:g}× the LQR's and no more torque sign changes; every family: holds; "
        "some: partly; none: does not hold",
        _c3_smoother,
    ),
    ClaimRule(
        "c3_linear_oscillates",
        "as compared to the oscillated behaviour of the linear controller",
        "Sec. IV, third comparison (86°)",
        ("C3",),
        f"per LQR family: LQR pitch + torque sign changes ≥ {OSCILLATING_COUNT} and more than "
        "the LFB's; every family: holds; some: partly; none: does not hold",
        _c3_oscillates,
    ),
    ClaimRule(
        "robust_mass_50_100kg",
        "The proposed control strategy proved robust for large mass range (50-100 kg)",
        "Sec. IV",
        ("R",),
        "holds: every plant of the sweep locally stable and no run falls; partly: at least "
        "half the runs do not fall; does not hold otherwise",
        _robust("M"),
    ),
    ClaimRule(
        "robust_inertia_0_05_1_35",
        "[robust for] inertia range (0.05-1.35 kg-m²)",
        "Sec. IV",
        ("R",),
        "as for the mass",
        _robust("Ip"),
    ),
    ClaimRule(
        "robust_com_height_0_1_1m",
        "[robust] for high centre of mass positions (0.1-1 m)",
        "Sec. IV",
        ("R",),
        "as for the mass",
        _robust("l"),
    ),
    ClaimRule(
        "region_computable",
        "the control strategy presents computable stability region",
        "Abstract; Sec. III-A, eqs. 17-18",
        ("S",),
        "holds: no certified grid state fails, V1 never rises on them, and the printed "
        "constants certify no failing state; partly: only the printed constants fail; does "
        "not hold: a state certified by the corrected constants fails",
        _region,
    ),
    ClaimRule(
        "region_lqr_not_computable",
        "[the LFB's case:] the control strategy presents computable stability region [, which "
        "the linear baseline does not]",
        "Abstract; Sec. III-A, eqs. 17-18 (the comparison the paper implies)",
        ("S",),
        "does not hold: the baseline LQR's region is certified by sums of squares on every plant "
        "of S (the Gram matrices exactly positive definite, no sampled or simulated check "
        "failing, no certified grid state failing); partly: on some plants; holds: on none",
        _region_lqr_computable,
    ),
)


#: What each verdict depends on besides its rule's thresholds: the choices (starts, horizons,
#: baselines, searches) that another reasonable reading could make differently.
DEPENDS_ON: dict[str, str] = {
    "e1_stabilises_from_85deg": "the E1 start (rest at 85°, 0.5 m/s reference), θ̃ = 86° for "
    "both gain sets, and the horizon: 10 time constants of each design's slowest linear mode "
    "(at least 100 s), C engine, RK4 at 2 ms",
    "e1_settles_within_10s": "the settling search of SS (differential evolution over kd, kw "
    "with kv = 1, its box, population, generations and seed, θ̃ in 85.1–89°, horizons 20 s "
    "pitch / 60 s loop): a search, not a proof; the 2 % band; the E1 start and reference",
    "e1_tracks_speed": "the 0.5 m/s reference (the paper gives none) and the E1 horizon",
    "c1_lfb_less_control_demand": "the LQR families of twr.design.pareto.FAMILIES (weights and the "
    "tuned weight of each), the loop settling definition (later of pitch and speed, 2 % band), "
    "the C1 start and horizon; ∫T² and the ISE are accumulated at every integration step",
    "c1_lfb_higher_ise": "the LQR families of twr.design.pareto.FAMILIES and the matched "
    "settling time",
    "c2_linear_fails_from_28deg": "θ̃ = 86° for both LFB gain sets, the C2 horizon and the "
    "convergence ball; the linear twin is unique (single input), so no baseline choice enters",
    "c3_lfb_smoother_torque": "the LQR families of twr.design.pareto.FAMILIES (each tuned to the "
    "same T(0)), the LFB designed for θ̃ = 87°, the total-variation and sign-change measures",
    "c3_linear_oscillates": "the LQR families of twr.design.pareto.FAMILIES and the hysteresis "
    "of the sign-change count (0.5° pitch, 2 % of the peak torque)",
    "robust_mass_50_100kg": "the nominal design (θ̃ = 86°, designed gains), the R starts and "
    "horizon; the tilt sweep's thresholds by bisection to 0.1 %",
    "robust_inertia_0_05_1_35": "as for the mass",
    "robust_com_height_0_1_1m": "as for the mass",
    "region_computable": "the S grid of states, its horizon and the corrected Ω1 level",
    "region_lqr_not_computable": "the S baseline LQR (twr.design.LQR_BASE_WEIGHTS) designed "
    "for each plant, a quadratic V (its Riccati P) and the SOS program of "
    "twr.analysis.sos_region (its constraints tying sin and cos to θ, multiplier degrees, the "
    "bisection's 1 % bracket, the solver), the sampled check (runs from the set's boundary) "
    "and the S grid and horizon",
}


def judge_all(metrics: dict[str, dict], errors: dict[str, str] | None = None) -> list[dict]:
    """The claims table: one ``{id, claim, source, rule, measured, verdict, depends_on}`` per
    claim whose experiments are all in ``metrics``; a claim whose experiment failed
    (``errors``: name -> message) or whose metrics cannot be judged is "not tested" with the
    reason; claims of experiments that were not run are left out."""
    errors = errors or {}
    out = []
    for rule in CLAIMS:
        failed = [n for n in rule.needs if n in errors]
        if failed:
            measured = "; ".join(f"experiment {n} failed: {errors[n]}" for n in failed)
            verdict = NOT_TESTED
        elif not all(n in metrics for n in rule.needs):
            continue
        else:
            try:
                measured, verdict = rule.judge(metrics)
            except (KeyError, TypeError, ValueError, ZeroDivisionError) as exc:
                measured = f"could not be judged from the metrics ({type(exc).__name__}: {exc})"
                verdict = NOT_TESTED
        if verdict not in VERDICTS:
            raise ValueError(f"claim {rule.id}: verdict {verdict!r} is not one of {VERDICTS}")
        out.append(
            {
                "id": rule.id,
                "claim": rule.claim,
                "source": rule.source,
                "rule": rule.rule,
                "measured": measured,
                "verdict": verdict,
                "depends_on": DEPENDS_ON[rule.id],
            }
        )
    return out
