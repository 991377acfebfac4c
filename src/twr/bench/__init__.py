"""Benchmarks of ``twr bench``: the region-of-attraction workload through every engine, the
batch kernels' instructions per state-step (callgrind), the laws' cost per call, and the
float build's cycle estimate for a Cortex-M4F.

Workload: N initial states on a grid over theta in [-85, 85] deg and theta' in [-2, 2]
rad/s (x = xdot = 0), 10 s each, RK4 at 1 ms, the paper's LFB law with no torque limit.
Rates are nominal state-steps per second: N x 10 000 steps / wall time, for every engine
alike (an engine that stops integrating fallen members gets the credit for it).
"""

from __future__ import annotations

import datetime
import json
import math
import statistics
import sys
import time

import numpy as np

from twr.bench.kernels import (
    ToolMissing,
    c_report_lines,
    callgrind_per_state_step,
    deviation_from_numpy,
    law_ns_per_call,
    m4_cycle_estimate,
    machine_description,
    numpy_final,
)
from twr.bench.sensed import sensed_callgrind_per_member_step, sensed_rates, sensed_report_lines
from twr.controllers import LFBController
from twr.design import PAPER_THETA_TILDE_DEG, paper_scaling_gains
from twr.firmware.m4_trace import m4_measure, m4_trace_line
from twr.params import preset
from twr.plants.model import THETA, dynamics
from twr.sim.simulate import SimStatus, simulate

__all__ = ["ENGINES", "ToolMissing", "roa_states", "run_roa", "bench_all"]

#: "c" is the fast batch kernel, "c-exact" today's exact kernel (the baseline it is
#: measured against), "scalar-c" the plain scalar loop.
ENGINES = ("c", "c-exact", "numpy", "scipy", "scipy-tight", "control", "scalar-c")


NOTE = (
    "Note: the machine's cores may be shared with other work, so rates vary between runs "
    "(the load average above tells how busy it was); the fast and exact kernels run in "
    "alternate order (A B, B A, ...) and their ratio is the median of the rounds' ratios, and "
    "so do 2 threads against 1; "
    "the callgrind counts do not depend on load at all. The scalar baseline calls the "
    "library's out-of-line law and plant per stage, with the same polynomial sin/cos; the "
    "exact batch kernel (today's, bit for bit the scalar loop) gains from 8 SIMD lanes and "
    "one sin/cos per stage; the fast kernel adds fused law-and-plant passes over 32 lanes, "
    "constants folded, one division per stage, FMA and counters checked only at events."
)
#: Floating-point operations per state-step of the workload (hand count of the fast
#: kernel: 4 stages x (sin/cos 40 + law 28 + plant 16 + RK4 update 16)).
FLOPS_PER_STATE_STEP = 400
T_FINAL, DT = 10.0, 1e-3
N_STEPS = int(round(T_FINAL / DT))
#: Tolerances at which RK45 matches RK4 at 1 ms on this workload (measured: max state error
#: at 2 s against DOP853 at rtol 1e-12 is 2.6e-9 for RK4, 1.4e-9 for RK45 here, 1.9e-8 at
#: rtol 1e-8); the benchmark measures and reports both errors again.
TIGHT = dict(rtol=1e-9, atol=1e-11)


def roa_states(n: int) -> np.ndarray:
    """About n initial states on the grid of the workload (rows x, xdot, theta, theta')."""
    n_rate = max(1, int(round(math.sqrt(n / 4.0))))
    n_theta = max(1, int(math.ceil(n / n_rate)))
    th, td = np.meshgrid(
        np.radians(np.linspace(-85.0, 85.0, n_theta)), np.linspace(-2.0, 2.0, n_rate)
    )
    states = np.column_stack([np.zeros(th.size), np.zeros(th.size), th.ravel(), td.ravel()])
    return states[:n]


def _controller():
    """The paper's robot and LFB law at the paper's certified tilt (not the command line's
    default): the workload stays the one of the issue and of csrc/bench/bench_rollout.c."""
    p = preset("paper")
    return p, LFBController(p, paper_scaling_gains(p, math.radians(PAPER_THETA_TILDE_DEG)))


def _converged(status, final) -> np.ndarray:
    """Completed and, at 10 s, inside Omega_1 (certified to converge from there on)."""
    _, ctrl = _controller()
    inside = np.zeros(len(final), dtype=bool)
    finite = np.all(np.isfinite(final), axis=1)
    inside[finite] = ctrl.in_region(final[finite])
    return (np.asarray(status) == SimStatus.COMPLETED) & inside


def _scipy_one(p, ctrl, x0, rtol=None, atol=None):
    from scipy.integrate import solve_ivp

    def rhs(_t, y):
        return dynamics(p, y, float(ctrl(y[None, :]).torque[0]))

    def fell(_t, y):
        return math.pi / 2 - abs(y[THETA])

    fell.terminal = True
    kw = {} if rtol is None else dict(rtol=rtol, atol=atol)
    sol = solve_ivp(rhs, (0.0, T_FINAL), x0, events=[fell], **kw)
    return (SimStatus.FELL if sol.status == 1 else SimStatus.COMPLETED), sol.y[:, -1]


def _control_one(p, ctrl, x0):
    import control

    def updfcn(_t, x, _u, _params):
        return dynamics(p, x, float(ctrl(np.asarray(x)[None, :]).torque[0]))

    sys = control.nlsys(updfcn, None, states=4, inputs=0, outputs=4, name="twr")
    t = np.linspace(0.0, T_FINAL, 101)
    resp = control.input_output_response(sys, t, 0, x0, solve_ivp_method="RK45")
    final = resp.states[:, -1]
    ok = np.all(np.isfinite(final)) and abs(final[THETA]) < math.pi / 2
    return (SimStatus.COMPLETED if ok else SimStatus.FELL), final


def run_roa(engine: str, n: int, threads: int = 1) -> dict:
    """Run the workload once on ``engine``; returns the figures of ``twr bench roa``."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}; got {engine!r}")
    from twr.sim.c import binding as cengine

    p, ctrl = _controller()
    x0 = roa_states(n)
    start = time.perf_counter()
    if engine in ("c", "c-exact", "scalar-c"):
        status, _, final = cengine.rollout_final(
            x0,
            params=p,
            controller=ctrl,
            t_final=T_FINAL,
            dt=DT,
            threads=threads,
            scalar=engine == "scalar-c",
            kernel="fast" if engine == "c" else "exact",
        )
    elif engine == "numpy":
        status, final = numpy_final(p, ctrl, x0, T_FINAL, DT)
    else:
        one = {
            "scipy": lambda x: _scipy_one(p, ctrl, x),
            "scipy-tight": lambda x: _scipy_one(p, ctrl, x, **TIGHT),
            "control": lambda x: _control_one(p, ctrl, x),
        }[engine]
        with np.errstate(all="ignore"):
            results = [one(x) for x in x0]
        status = np.array([r[0] for r in results])
        final = np.array([r[1] for r in results])
    elapsed = time.perf_counter() - start
    return {
        "engine": engine,
        "threads": threads,
        "n_trajectories": len(x0),
        "n_steps": N_STEPS,
        "seconds": elapsed,
        "state_steps_per_s": len(x0) * N_STEPS / elapsed,
        "converged_fraction": float(np.mean(_converged(status, final))),
    }


# ------------------------------------------------------------------ the whole report


def _median_runs(engine, n, threads=1, runs=3):
    results = [run_roa(engine, n, threads) for _ in range(runs)]
    rates = [r["state_steps_per_s"] for r in results]
    best = results[0] | {
        "state_steps_per_s": statistics.median(rates),
        "runs": runs,
        "rates": rates,
    }
    return best


def _dev_cell(dev: dict, engine: str) -> str:
    return "" if engine not in dev else f"{dev[engine]:.2g}"


def _alternate(engines, n, runs):
    """Median figures of two (engine, threads) setups run alternately (in the order A B, B A,
    A B, ... so that a load that rises or falls during the rounds hits both alike), and the
    median over the rounds of the rate of the first divided by that of the second: the
    side-by-side ratio, less sensitive to the machine's load than a ratio of medians."""
    results = {e: [] for e in engines}
    for i in range(runs):
        for e in engines if i % 2 == 0 else engines[::-1]:
            results[e].append(run_roa(e[0], n, threads=e[1]))
    out = []
    for e in engines:
        rates = [r["state_steps_per_s"] for r in results[e]]
        out.append(results[e][0] | {"state_steps_per_s": statistics.median(rates)})
        out[-1] |= {"runs": runs, "rates": rates}
    first, second = (results[e] for e in engines)
    ratios = [
        a["state_steps_per_s"] / b["state_steps_per_s"] for a, b in zip(first, second, strict=True)
    ]
    return out, statistics.median(ratios)


def _accuracy(p, ctrl):
    """Max state error at t = 2 s of RK4 at 1 ms and of the scipy settings against DOP853 at
    rtol 1e-12, from 8 converging states (theta0 in -60..80 deg, theta0' = +-1 rad/s)."""
    from scipy.integrate import solve_ivp

    x0 = np.array([[0.0, 0.0, math.radians(d), w] for d in (-60, -20, 30, 80) for w in (-1.0, 1.0)])
    t = 2.0

    def rhs(_t, y):
        return dynamics(p, y, float(ctrl(y[None, :]).torque[0]))

    def end(**kw):
        return np.array([solve_ivp(rhs, (0, t), x, **kw).y[:, -1] for x in x0])

    ref = end(method="DOP853", rtol=1e-12, atol=1e-12)
    rk4 = simulate(params=p, controller=ctrl, initial_state=x0, t_final=t, dt=DT).state[:, -1]
    return {
        k: float(np.max(np.abs(v - ref)))
        for k, v in (("rk4_1ms", rk4), ("scipy_default", end()), ("scipy_tight", end(**TIGHT)))
    }


def bench_all(quick: bool = False) -> str:
    """Run every benchmark once and return the Markdown report."""
    p, ctrl = _controller()
    plan = _plan(quick)
    rows, fast_vs_exact, two_vs_one = _run_plan(plan)
    print(
        f"bench {len(plan) + 1}/{len(plan) + 1}: one long trajectory, law costs, accuracy",
        file=sys.stderr,
        flush=True,
    )
    long_ns = _long_trajectory_ns(p, ctrl, quick)
    laws = law_ns_per_call(2_000_000 if quick else 20_000_000)
    m4 = _unless_missing(m4_cycle_estimate)
    acc = _accuracy(p, ctrl)
    n_numpy = plan["numpy"][1]
    dev = deviation_from_numpy(*_controller(), roa_states(max(8, n_numpy // 10)), T_FINAL, DT)
    cg = _unless_missing(
        lambda: callgrind_per_state_step(("exact", "fast", "fast-reaction", "scalar"))
    )
    sensed = _unless_missing(lambda: sensed_rates(rounds=3 if quick else 5))
    sensed_cg = _unless_missing(sensed_callgrind_per_member_step)
    r = {k: v["state_steps_per_s"] for k, v in rows.items()}
    lines = _engine_table(rows, r, dev)
    lines += _target_lines(r, fast_vs_exact, two_vs_one, long_ns, laws)
    lines += _accuracy_lines(acc, laws)
    c_rates = {"fast": r["c1"], "exact": r["exact"], "scalar": r["scalar"], "numpy": r["numpy"]}
    lines += c_report_lines(cg, m4, c_rates, FLOPS_PER_STATE_STEP)
    traced = _unless_missing(m4_measure)
    lines += ["", m4_trace_line(traced)]
    lines += ["", *sensed_report_lines(sensed, sensed_cg)]
    raw = {
        "rates": rows,
        "fast_vs_exact_median_round_ratio": fast_vs_exact,
        "two_vs_one_thread_median_round_ratio": two_vs_one,
        "long_trajectory_ns_per_step": long_ns,
        "laws_ns": laws,
        "m4": m4,
        "m4_traced": traced,
        "callgrind_instructions_per_state_step": cg,
        "sensed_rates": sensed,
        "sensed_callgrind_instructions_per_member_step": sensed_cg,
        "deviation_from_numpy": dev,
        "accuracy": acc,
    }
    lines += ["", "Raw figures (JSON):", "", "```json", json.dumps(raw, indent=1, default=str)]
    lines += ["```", ""]
    return "\n".join(lines)


#: The engines of the table, by key of :func:`_plan`.
ENGINE_LABELS = {
    "c1": "libtwr fast batch kernel, 1 thread",
    "exact": "libtwr exact batch kernel (today's baseline), 1 thread",
    "c2": "libtwr fast batch kernel, 2 threads",
    "scalar": "plain scalar C loop (same RK4, baseline)",
    "numpy": "numpy batch (reference)",
    "scipy": "solve_ivp per trajectory, default tolerance (RK45, rtol 1e-3)",
    "scipy_tight": f"solve_ivp per trajectory, rtol {TIGHT['rtol']:g} (RK4-1 ms accuracy)",
    "control": "python-control input_output_response per trajectory",
}


def _plan(quick: bool) -> dict:
    """key -> (engine, trajectories, threads, runs) of the workload table."""
    scale = 0.1 if quick else 1.0
    n_c, n_scalar, n_numpy = int(10000 * scale), int(1000 * scale), int(1000 * scale)
    n_scipy, n_control = max(2, int(12 * scale)), max(2, int(4 * scale))
    return {
        "c1": ("c", n_c, 1, 3),
        "exact": ("c-exact", n_c, 1, 5),
        "c2": ("c", n_c, 2, 5),
        "scalar": ("scalar-c", n_scalar, 1, 3),
        "numpy": ("numpy", n_numpy, 1, 3),
        "scipy": ("scipy", n_scipy, 1, 1),
        "scipy_tight": ("scipy-tight", n_scipy, 1, 1),
        "control": ("control", n_control, 1, 1),
    }


def _run_plan(plan: dict) -> tuple[dict, float, float]:
    """The rows of every engine, and the fast/exact and 2/1-thread ratios of the rounds that
    alternate them (the same load for both)."""
    rows = {}
    for i, (key, (engine, n, threads, runs)) in enumerate(plan.items(), start=1):
        print(
            f"bench {i}/{len(plan) + 1}: {engine}, {n} trajectories, {threads} thread(s), "
            f"{runs} run(s)",
            file=sys.stderr,
            flush=True,
        )
        if key == "exact":  # alternate with the fast kernel: the same load for both
            pair = (("c", 1), ("c-exact", 1))
            (rows["c1"], rows[key]), fast_vs_exact = _alternate(pair, n, runs)
        elif key == "c2":  # 2 threads alternate with 1 thread, likewise
            (rows[key], _), two_vs_one = _alternate((("c", 2), ("c", 1)), n, runs)
        elif key != "c1":
            rows[key] = _median_runs(engine, n, threads, runs=runs)
    return rows, fast_vs_exact, two_vs_one


def _long_trajectory_ns(p, ctrl, quick: bool) -> float:
    """ns per step of one long trajectory from Python (full output at every step)."""
    long_t = 20.0 if quick else 100.0
    times = []
    for _ in range(3):
        start = time.perf_counter()
        simulate(params=p, controller=ctrl, initial_state=[0, 0, 0.3, 0], t_final=long_t, dt=DT)
        times.append(time.perf_counter() - start)
    return statistics.median(times) / (long_t / DT) * 1e9


def _unless_missing(measure):
    """``measure()``, or ``{"error": ...}`` when a tool it needs is missing."""
    try:
        return measure()
    except ToolMissing as exc:
        return {"error": str(exc)}


def _engine_table(rows: dict, r: dict, dev: dict) -> list[str]:
    """The report's head and the table of engines."""
    date = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    lines = [
        "# Benchmarks",
        "",
        f"Generated by `make bench` (`twr bench all --out docs/benchmarks.md`) on {date}.",
        "",
        f"Machine: {machine_description()}.",
        "",
        "Workload (region of attraction): initial states on a grid over theta in [-85, 85] "
        "deg and theta' in [-2, 2] rad/s, 10 s each, RK4 at 1 ms (10 000 steps), the paper's "
        f"LFB law (theta_tilde = {PAPER_THETA_TILDE_DEG:g} deg), no torque limit. Rate = "
        "nominal state-steps per second (trajectories x 10 000 / wall time), the same "
        "definition for every engine; the median of the runs shown, all ratios from this one "
        "run. 'Converged' = the member completed and is inside Omega_1 at 10 s (certified to "
        "converge from there on).",
        "",
        "| engine | trajectories | runs | state-steps/s | converged | vs scalar C | "
        "max rel. dev. from numpy |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for key, label in ENGINE_LABELS.items():
        row = rows[key]
        lines.append(
            f"| {label} | {row['n_trajectories']} | {row['runs']} | "
            f"{row['state_steps_per_s']:.3g} | {row['converged_fraction']:.3f} | "
            f"{r[key] / r['scalar']:.3g} | {_dev_cell(dev, row['engine'])} |"
        )
    return lines


def _target_lines(r: dict, fast_vs_exact, two_vs_one, long_ns, laws) -> list[str]:
    """The table of the speed targets and whether each is met."""
    checks = [
        (
            "fast kernel / exact kernel (1 thread, same run; median of the rounds' ratios)",
            fast_vs_exact,
            2.5,
        ),
        ("libtwr batch / scalar C loop (1 core)", r["c1"] / r["scalar"], 5.0),
        ("libtwr batch / numpy batch", r["c1"] / r["numpy"], 15.0),
        ("libtwr batch / solve_ivp at equal accuracy", r["c1"] / r["scipy_tight"], 300.0),
        ("2 threads / 1 thread (same run; median of the rounds' ratios)", two_vs_one, 1.8),
    ]
    lines = ["", "| target | measured | target | met |", "| --- | ---: | ---: | :---: |"]
    for label, value, target in checks:
        lines.append(
            f"| {label} | {value:.3g}x | >= {target:g}x | {'yes' if value >= target else 'no'} |"
        )
    scalar_ns = 1e9 / r["scalar"]
    ratio_long = long_ns / scalar_ns
    lines.append(
        f"| one long trajectory from Python / scalar C loop, per step | "
        f"{ratio_long:.3g}x ({long_ns:.0f} vs {scalar_ns:.0f} ns) | <= 2x | "
        f"{'yes' if ratio_long <= 2 else 'no'} |"
    )
    ratio_law = laws["lfb"] / laws["lqr"]
    lines.append(
        f"| LFB law / LQR law, per call | {ratio_law:.3g}x ({laws['lfb']:.1f} vs "
        f"{laws['lqr']:.1f} ns) | <= 10x | {'yes' if ratio_law <= 10 else 'no'} |"
    )
    return lines


def _accuracy_lines(acc: dict, laws: dict) -> list[str]:
    """The accuracy of the engines and the laws' cost on the host, then the note."""
    return [
        "",
        f"Accuracy (max state error at t = 2 s against DOP853 at rtol 1e-12, 8 converging "
        f"states): RK4 at 1 ms {acc['rk4_1ms']:.2g}; solve_ivp default "
        f"{acc['scipy_default']:.2g}; solve_ivp rtol {TIGHT['rtol']:g} {acc['scipy_tight']:.2g}"
        f" (so rtol {TIGHT['rtol']:g} is the equal-accuracy setting). The per-trajectory "
        f"engines run a smaller grid of the same workload (their converged fraction differs "
        f"for that reason).",
        "",
        f"Control laws on the host (double, ns per call, out-of-line calls): LFB "
        f"{laws['lfb']:.1f}, LQR {laws['lqr']:.1f}, dynamics {laws['dynamics']:.1f}.",
        "",
        NOTE,
        "",
    ]
