"""R: robustness of the nominal LFB design to the plant's mass, inertia and centre-of-mass
height over the paper's ranges (Sec. IV)."""

from __future__ import annotations

import itertools

import matplotlib.colors as mcolors
import numpy as np

from twr.analysis.margins import bisect_threshold
from twr.analysis.region import Outcome, classify
from twr.design.matching import numerical_closed_loop_polynomial
from twr.experiments import ExperimentResult, register
from twr.experiments.common import lfb_controller, rest_state, robot
from twr.figures.plotting import subplots
from twr.sim.batching import Group, simulate_groups

#: Relative precision of the stability thresholds (bisection).
THRESHOLD_RTOL = 1e-3

LABELS = {
    "M": ("body mass M", "kg"),
    "Ip": ("body inertia Ip", "kg m²"),
    "l": ("centre-of-mass height l", "m"),
}


def _slowest_rate(plant, ctrl) -> float:
    """-max Re of the closed-loop poles of ``ctrl`` on ``plant`` (negative: unstable), 1/s."""
    return float(-np.max(np.roots(numerical_closed_loop_polynomial(plant, ctrl)).real))


def _plot(result: ExperimentResult):
    m, a = result.metrics, result.arrays
    fig, axes = subplots(2, 3, figsize=(13, 6.5))
    pitches = m["pitches_deg"]
    for j, name in enumerate(LABELS):
        label, unit = LABELS[name]
        vals = a[f"sweep_{name}_values"]
        ax = axes[0, j]
        ax.plot(vals, a[f"sweep_{name}_rate"], "o-")
        ax.axhline(0, color="0.4", lw=0.8)
        ax.axvline(m["nominal"][name], color="0.5", ls=":", lw=0.8, label="nominal")
        ax.set_xlabel(f"{label} ({unit})")
        ax.set_ylabel("slowest closed-loop decay rate (1/s)")
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        ax = axes[1, j]
        out = a[f"sweep_{name}_outcome"]
        for k, p in enumerate(pitches):
            ax.plot(vals, out[:, k] + 0.06 * (k - 1), "o-", ms=4, label=f"from {p:g}°")
        ax.set_yticks([0, 1, 2], Outcome.NAMES)
        ax.set_xlabel(f"{label} ({unit})")
        ax.set_ylabel(f"outcome at {m['t_final_s']:g} s")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("R: the nominal LFB design on plants varied one parameter at a time")
    figs = [
        (
            "r_sweeps.png",
            fig,
            "Top: the slowest decay rate of the linearised loop (above 0 = locally stable, "
            "symlog). Bottom: the outcome of the nonlinear runs from rest at each pitch. The "
            "controller is always the nominal design; only the plant changes.",
        )
    ]
    fig, axes = subplots(1, 2, figsize=(12, 4.6))
    for ax, (xk, yk) in zip(axes, (("M", "l"), ("Ip", "l")), strict=True):
        rate = a[f"map_{xk}_{yk}_rate"]
        x, y = a[f"map_{xk}_{yk}_x"], a[f"map_{xk}_{yk}_y"]
        im = ax.pcolormesh(
            x,
            y,
            rate.T,
            shading="auto",
            cmap="RdYlGn",
            norm=mcolors.SymLogNorm(1e-3, vmin=-1, vmax=1),
        )
        ax.contour(x, y, rate.T, levels=[0.0], colors="k", linewidths=1.2)
        ax.plot(m["nominal"][xk], m["nominal"][yk], "k*", ms=10, label="nominal")
        ax.set_xlabel(f"{LABELS[xk][0]} ({LABELS[xk][1]})")
        ax.set_ylabel(f"{LABELS[yk][0]} ({LABELS[yk][1]})")
        ax.legend(fontsize="small")
        fig.colorbar(im, ax=ax, label="slowest decay rate (1/s)")
    fig.suptitle("R: where the nominal LFB design is locally stable (other parameters nominal)")
    figs.append(
        (
            "r_map.png",
            fig,
            "Map of the slowest closed-loop decay rate; the black contour is the stability "
            "boundary (rate 0), red = unstable.",
        )
    )
    fig, ax = subplots(figsize=(7.5, 4.4))
    masses = a["tilt_sweep_mass"]
    for row, rate in zip(m["tilt_sweep"], a["tilt_sweep_rate"], strict=True):
        ax.plot(masses, rate, label=f"θ̃ = {row['theta_tilde_deg']:g}°")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.axvspan(50, masses[-1], color="0.9", zorder=0, label="paper's range")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_xlabel("body mass M of the plant (kg)")
    ax.set_ylabel("slowest closed-loop decay rate (1/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", ncol=2)
    ax.set_title("R: mass robustness of the nominal design against its certified tilt")
    figs.append(
        (
            "r_tilt_sweep.png",
            fig,
            f"Each line is the design for one certified tilt θ̃ (designed on M = "
            f"{m['nominal']['M']:g} kg), run on heavier plants; below 0 the upright is unstable. "
            "A large certified tilt buys a large start at the price of robustness to the mass.",
        )
    )
    return figs


@register("R", "Robustness to M, Ip and l over the paper's ranges", "Sec. IV (text)", _plot)
def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    rn, rg = scenario["run"], scenario["ranges"]
    ctrl = lfb_controller(params, scenario["lfb"]["theta_tilde_deg"], scenario["lfb"]["gains"])
    pitches = rn["pitches_deg"]
    starts = np.array([rest_state(p) for p in pitches])
    sim = dict(
        t_final=rn["t_final_s"],
        dt=rn["dt_s"],
        record_every=rn["record_every"],
        speed_ref=rn["speed_ref_m_s"],
    )
    plants_sweep = {
        name: [params.replace(**{name: float(v)}) for v in np.linspace(*rg[name], rg["n_sweep"])]
        for name in LABELS
    }
    grid_vals = [np.linspace(*rg[name], rg["n_grid"]) for name in LABELS]
    plants_grid = [
        params.replace(M=float(M), Ip=float(Ip), l=float(l))
        for M, Ip, l in itertools.product(*grid_vals)
    ]
    all_plants = [p for ps in plants_sweep.values() for p in ps] + plants_grid
    runs = simulate_groups(params, [Group(ctrl, starts, robot=p) for p in all_plants], **sim)
    outcomes = [classify(tr) for tr in runs]
    metrics = {
        "pitches_deg": pitches,
        "t_final_s": rn["t_final_s"],
        "nominal": {k: getattr(params, k) for k in LABELS},
        "sweeps": {},
    }
    arrays = {}
    i = 0
    for name, plants in plants_sweep.items():
        out = np.array(outcomes[i : i + len(plants)])
        i += len(plants)
        rates = np.array([_slowest_rate(p, ctrl) for p in plants])
        vals = np.array([getattr(p, name) for p in plants])
        arrays.update(
            {
                f"sweep_{name}_values": vals,
                f"sweep_{name}_rate": rates,
                f"sweep_{name}_outcome": out,
            }
        )
        metrics["sweeps"][name] = {
            "label": LABELS[name][0],
            "range": f"{rg[name][0]:g}-{rg[name][1]:g} {LABELS[name][1]}",
            "values": vals.tolist(),
            "n_plants": len(plants),
            "locally_stable_fraction": float(np.mean(rates > 0)),
            "min_rate_per_s": float(rates.min()),
            "not_failed_fraction": float(np.mean(out != Outcome.FAILED)),
            "converged_fraction": float(np.mean(out == Outcome.CONVERGED)),
            "failed_runs": [
                [float(vals[a_]), pitches[b_]]
                for a_, b_ in zip(*np.nonzero(out == Outcome.FAILED), strict=True)
            ],
        }
    out = np.array(outcomes[i:])
    rates = np.array([_slowest_rate(p, ctrl) for p in plants_grid])
    metrics["grid"] = {
        "n_plants": len(plants_grid),
        "values_per_parameter": rg["n_grid"],
        "locally_stable_fraction": float(np.mean(rates > 0)),
        "not_failed_fraction": float(np.mean(out != Outcome.FAILED)),
        "converged_fraction": float(np.mean(out == Outcome.CONVERGED)),
        "failed_plants": [
            {k: getattr(p, k) for k in LABELS}
            for p, o in zip(plants_grid, out, strict=True)
            if np.any(o == Outcome.FAILED)
        ],
    }
    arrays["grid_outcome"] = out
    for xk, yk in (("M", "l"), ("Ip", "l")):
        x = np.linspace(*rg[xk], rg["n_map"])
        y = np.linspace(*rg[yk], rg["n_map"])
        arrays[f"map_{xk}_{yk}_x"], arrays[f"map_{xk}_{yk}_y"] = x, y
        arrays[f"map_{xk}_{yk}_rate"] = np.array(
            [
                [_slowest_rate(params.replace(**{xk: float(xv), yk: float(yv)}), ctrl) for yv in y]
                for xv in x
            ]
        )
        metrics[f"map_{xk}_{yk}_stable_fraction"] = float(
            np.mean(arrays[f"map_{xk}_{yk}_rate"] > 0)
        )
    metrics["tilt_sweep"], arrays["tilt_sweep_mass"], arrays["tilt_sweep_rate"] = _tilt_sweep(
        params, scenario["lfb"]["gains"], scenario["tilt_sweep"], rg["M"]
    )
    return ExperimentResult("R", metrics, arrays)


def _tilt_sweep(params, gains: str, sweep: dict, mass_range):
    """Mass robustness against the certified tilt of the design: for each theta_tilde, the
    slowest closed-loop rate of the nominal design on plants with M over [nominal, upper end
    of the paper's range], the largest M up to which it stays locally stable, and the
    fraction of the paper's range that is stable. The largest stable mass is bisected to
    :data:`THRESHOLD_RTOL` inside the grid cell where the rate changes sign (the grid alone
    would report a grid point, e.g. 43.5 kg where the threshold is 43.1 kg)."""
    masses = np.linspace(params.M, mass_range[1], sweep["n_mass"])
    in_range = masses >= mass_range[0]
    rows, rates = [], []
    for tt in sweep["theta_tilde_deg"]:
        ctrl = lfb_controller(params, tt, gains)
        rate = np.array([_slowest_rate(params.replace(M=float(M)), ctrl) for M in masses])
        unstable = np.nonzero(rate <= 0)[0]
        # the mass where the design loses stability, by bisection (to THRESHOLD_RTOL) between
        # the last stable and the first unstable grid mass; None: unstable on the nominal plant
        max_stable = float(masses[-1]) if not unstable.size else None
        if unstable.size and unstable[0]:
            max_stable = bisect_threshold(
                lambda M, c=ctrl: _slowest_rate(params.replace(M=M), c) > 0,
                float(masses[unstable[0] - 1]),
                float(masses[unstable[0]]),
                rtol=THRESHOLD_RTOL,
            )
        rows.append(
            {
                "theta_tilde_deg": float(tt),
                "max_stable_mass_kg": max_stable,
                "max_stable_mass_rtol": THRESHOLD_RTOL if unstable.size else None,
                "stable_fraction_of_range": float(np.mean(rate[in_range] > 0)),
            }
        )
        rates.append(rate)
    return rows, masses, np.array(rates)
