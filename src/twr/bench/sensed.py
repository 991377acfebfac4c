"""The sampled loop with the hardware through its two C kernels, side by side in one run: the
lanes of ``twr_rollout_sensed`` against the plain loop ``twr_rollout_sensed_scalar`` (the same
bits), for the hobby robot on the reaction plant with the Kalman filter and its motors at a
5 ms control period (``csrc/bench/bench_sensed.c``; the robot, law, filter design and motor of
the first such block of ``tests/vectors/sensed_rollout.txt``). Rates are member-steps per
second (members x RK4 steps / wall time), instructions per member-step are counted by callgrind
(the difference of two horizons, so start-up cancels)."""

from __future__ import annotations

import statistics
import subprocess
import tempfile
from pathlib import Path

from twr.bench.kernels import _host_compile, callgrind_per_step
from twr.sim.c import sources as csources
from twr.sim.c.sources import ToolMissing

__all__ = ["sensed_callgrind_per_member_step", "sensed_rates", "sensed_report_lines"]

#: The kernels of bench_sensed.c: the lanes and today's plain loop.
KERNELS = ("lanes", "scalar")


def _vectors() -> Path:
    path = csources.tool_csrc_dir().parent / "tests" / "vectors" / "sensed_rollout.txt"
    if not path.is_file():
        raise ToolMissing(
            f"{path.name} not found (the benchmark reads a source checkout's vectors)"
        )
    return path


#: bench_sensed.c's plant argument: the reaction plant (the robot as built).
PLANT = "1"


def _run(exe: Path, kernel: str, n: int, steps: int) -> subprocess.CompletedProcess:
    args = [str(exe), str(_vectors()), kernel, str(n), str(steps), PLANT]
    return subprocess.run(args, capture_output=True, text=True, check=True)


def sensed_callgrind_per_member_step(n: int = 64, steps: tuple[int, int] = (500, 1500)) -> dict:
    """Instructions per member-step of each kernel, counted by ``valgrind --tool=callgrind``
    (AVX2 code on x86-64: valgrind has no AVX-512)."""
    vectors = str(_vectors())
    return callgrind_per_step(
        "bench_sensed.c",
        lambda kernel, s: [vectors, kernel, str(n), str(s), PLANT],
        KERNELS,
        n,
        steps,
    )


def sensed_rates(n: int = 256, steps: int = 10_000, rounds: int = 3) -> dict:
    """Member-steps per second of each kernel, the kernels in alternate order round by round
    (A B, B A, ...); the ratio is the median of the rounds' ratios."""
    rates = {k: [] for k in KERNELS}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "bench_sensed"
        _host_compile("bench_sensed.c", exe)
        for i in range(rounds):
            for kernel in KERNELS if i % 2 == 0 else KERNELS[::-1]:
                out = _run(exe, kernel, n, steps).stdout.split()
                rates[kernel].append(float(out[1]))
    ratios = [a / b for a, b in zip(rates["lanes"], rates["scalar"], strict=True)]
    return {
        "n_members": n,
        "n_steps": steps,
        "rates": rates,
        "member_steps_per_s": {k: statistics.median(v) for k, v in rates.items()},
        "lanes_vs_scalar_median_round_ratio": statistics.median(ratios),
    }


def sensed_report_lines(rates: dict, cg: dict) -> list[str]:
    """The report's paragraph and table of the sampled loop's kernels."""
    lines = [
        "## The sampled loop with the hardware",
        "",
        "The hobby robot on the reaction plant through its motors (12 V), read by its MPU-6050 "
        "and encoders through the Kalman filter, 5 ms control period, RK4 at 1 ms, step metrics "
        "accumulated (as the Python engine asks for them); "
        f"{rates.get('n_members', '?')} members from -20 to 20 deg, "
        f"{rates.get('n_steps', '?')} steps each (csrc/bench/bench_sensed.c). Both kernels give "
        "the same bits; they run in alternate order and their ratio is the median of the rounds' "
        "ratios.",
        "",
        "| kernel | member-steps/s | instructions per member-step (callgrind, AVX2 code) |",
        "| --- | ---: | ---: |",
    ]
    names = {
        "lanes": "twr_rollout_sensed (lanes)",
        "scalar": "twr_rollout_sensed_scalar (today's loop)",
    }
    for kernel in KERNELS:
        rate = rates.get("member_steps_per_s", {}).get(kernel)
        count = cg.get(kernel)
        lines.append(
            f"| {names[kernel]} | {'' if rate is None else f'{rate:.3g}'} | "
            f"{'' if count is None else f'{count:.0f}'} |"
        )
    lines.append("")
    if "lanes_vs_scalar_median_round_ratio" in rates:
        ratio = rates["lanes_vs_scalar_median_round_ratio"]
        counted = ""
        if "lanes" in cg and "scalar" in cg:
            counted = f"; {cg['scalar'] / cg['lanes']:.2f}x fewer instructions"
        lines.append(f"Lanes / plain loop: {ratio:.2f}x member-steps/s (same run){counted}.")
    for what, value in (("rates", rates), ("callgrind counts", cg)):
        if "error" in value:
            lines.append(f"Sampled loop {what}: not available ({value['error']}).")
    return lines
