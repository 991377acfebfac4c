"""Measurements of libtwr's C code itself: the batch kernels' instructions per state-step
(valgrind's callgrind, a figure that does not depend on the machine's load), the laws' ns
per call on the host, and a static cycle estimate of the float laws on a Cortex-M4F with the
size of the exported objects. Each compiles the sources of ``csrc/sources.mk``."""

from __future__ import annotations

import os
import platform
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from twr.firmware.m4 import M4_FLAGS, M4_LFB_TARGET, M4_LQR_TARGET, m4_cycle_estimate
from twr.sim.c import sources as csources
from twr.sim.c.sources import ToolMissing

__all__ = [
    "ToolMissing",
    "HOST_FLAGS",
    "callgrind_per_state_step",
    "callgrind_per_step",
    "law_ns_per_call",
    "m4_cycle_estimate",
    "M4_LFB_TARGET",
    "M4_LQR_TARGET",
    "peak",
    "c_report_lines",
    "machine_description",
    "deviation_from_numpy",
    "numpy_final",
    "rollout_states",
]


_csrc = csources.tool_csrc_dir


#: Compiler flags of the extension (tools/libtwr_cffi.py), so that the C benchmarks measure
#: the code Python runs.
HOST_FLAGS = ["-std=c99", "-O3", "-ffp-contract=off", "-fno-trapping-math", "-DTWR_TARGET_CLONES"]


def _host_compile(main: str, out: Path, threads: bool = False) -> None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise ToolMissing("no C compiler (cc) for the C benchmarks (apt-get install gcc)")
    src = _csrc()
    sources = [str(src / "src" / name) for name in csources.library_sources(threads=threads)]
    subprocess.run(
        [cc, *HOST_FLAGS, f"-I{src / 'include'}", str(src / "bench" / main), *sources, "-lm"]
        + (["-lpthread"] if threads else [])
        + ["-o", str(out)],
        check=True,
    )


def law_ns_per_call(calls: int = 20_000_000) -> dict:
    """ns per call of twr_lfb_control, twr_lqr_control and twr_dynamics (double, host),
    compiled with the extension's flags."""
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "bench_laws"
        _host_compile("bench_laws.c", exe)
        out = subprocess.run(
            [str(exe), str(calls)], capture_output=True, text=True, check=True
        ).stdout
    return {k: float(v) for k, v in (line.split() for line in out.splitlines())}


def callgrind_per_state_step(
    kernels=("exact", "fast"), n: int = 64, steps: tuple[int, int] = (500, 1500)
) -> dict:
    """Instructions per state-step of each batch kernel on the workload, counted by
    ``valgrind --tool=callgrind``: the difference of two runs of different length divided
    by the extra state-steps, so start-up and the first step of each member cancel. A name
    ending in ``-reaction`` (``fast-reaction``) is the kernel on the reaction plant with its
    own LFB law (``csrc/bench/bench_rollout.c``).

    Valgrind reports no AVX-512, so the count is of the AVX2 (+FMA) code on x86-64.
    """
    return callgrind_per_step(
        "bench_rollout.c", lambda kernel, s: [kernel, str(n), str(s)], kernels, n, steps
    )


def callgrind_per_step(main: str, argv, kernels, n: int, steps: tuple[int, int]) -> dict:
    """Instructions per member-step of the bench program ``csrc/bench/<main>`` (compiled with
    the extension's flags) for each kernel, by ``valgrind --tool=callgrind``: the difference
    of the runs of ``steps[0]`` and ``steps[1]`` steps of ``n`` members divided by the extra
    member-steps. ``argv(kernel, steps)`` gives the program's arguments."""
    valgrind = shutil.which("valgrind")
    if not valgrind:
        raise ToolMissing("valgrind not found (apt-get install valgrind)")
    counts = {}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / Path(main).stem
        _host_compile(main, exe)
        for kernel in kernels:
            total = []
            for s in steps:
                run = subprocess.run(
                    [valgrind, "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out", str(exe)]
                    + argv(kernel, s),
                    capture_output=True,
                    text=True,
                    check=True,
                )
                total.append(int(re.search(r"Collected\s*:\s*(\d+)", run.stderr).group(1)))
            counts[kernel] = (total[1] - total[0]) / (n * (steps[1] - steps[0]))
    return counts


def rollout_states(kernels, n: int, steps: int, emulated: bool = False) -> dict:
    """Kernel name -> ``(status, final_state)`` of the workload's first ``n`` members after
    ``steps`` steps through the compiled bench program (``csrc/bench/bench_rollout.c``, the
    extension's flags), natively and, with ``emulated``, also under valgrind (key
    ``(kernel, "valgrind")``), whose CPU has no AVX-512: the kernels' AVX2 code then runs even
    on a machine that picks AVX-512."""
    valgrind = shutil.which("valgrind")
    if emulated and not valgrind:
        raise ToolMissing("valgrind not found (apt-get install valgrind)")
    runs = {kernel: [] for kernel in kernels}
    if emulated:
        runs |= {(kernel, "valgrind"): [valgrind, "--tool=none", "-q"] for kernel in kernels}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "bench_rollout"
        _host_compile("bench_rollout.c", exe)
        for key, prefix in runs.items():
            kernel = key if isinstance(key, str) else key[0]
            text = subprocess.run(
                [*prefix, str(exe), kernel, str(n), str(steps), "states"],
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            rows = np.array([[float(v) for v in line.split()] for line in text.splitlines()[1:]])
            out[key] = rows[:, 0].astype(int), rows[:, 1:]
    return out


def peak() -> dict:
    """The core's nominal limits: clock (Hz, /proc/cpuinfo), double flops per cycle (2 FMA
    units x SIMD lanes: 32 with AVX-512, 16 with AVX2+FMA, 4 with SSE2) and 4 instructions
    issued per cycle (the x86-64 cores of this class)."""
    hz, flags = float("nan"), ""
    try:
        info = Path("/proc/cpuinfo").read_text()
        hz = float(re.search(r"cpu MHz\s*:\s*([\d.]+)", info).group(1)) * 1e6
        flags = re.search(r"flags\s*:(.*)", info).group(1).split()
    except (OSError, AttributeError):
        pass
    per_cycle = 32 if "avx512f" in flags else 16 if "fma" in flags else 4
    return {"hz": hz, "flops_per_cycle": per_cycle, "issue_per_cycle": 4}


def c_report_lines(cg: dict, m4: dict, rates: dict, flops_per_step: int) -> list[str]:
    """The report's physical-limit table (rates: state-steps/s by engine label; cg: callgrind
    instructions per state-step by kernel, keyed as ``rates``) and the Cortex-M4F paragraph."""
    pk = peak()
    flop_peak = pk["hz"] * pk["flops_per_cycle"]
    lines = [
        f"Physical limit: the workload needs about {flops_per_step} floating-point operations "
        f"per state-step; the core's peak is {flop_peak / 1e9:.0f} Gflop/s ({pk['hz'] / 1e9:.2f}"
        f" GHz nominal x {pk['flops_per_cycle']} double flops per cycle: two FMA units on "
        f"{pk['flops_per_cycle'] // 4} lanes) and {pk['issue_per_cycle']} instructions per "
        "cycle. Instructions per state-step are counted by valgrind --tool=callgrind (the same "
        "on a busy machine); valgrind has no AVX-512, so they are those of the AVX2+FMA code, "
        "and their issue bound (count / 4 cycles) is that code's limit; the AVX-512 code "
        "(8 lanes per instruction instead of 4) has fewer.",
        "",
        "| engine | state-steps/s | cycles per state-step | Gflop/s | % of flop peak | "
        "instructions per state-step (AVX2 code) | issue bound, cycles per state-step |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    names = {"fast": "libtwr fast kernel", "exact": "libtwr exact kernel"}
    names |= {"fast-reaction": "libtwr fast kernel, reaction plant and its LFB law"}
    names |= {"scalar": "plain scalar C loop", "numpy": "numpy batch"}
    for label, rate in rates.items():
        count = cg.get(label)
        counted = "" if count is None else f"{count:.1f} | {count / pk['issue_per_cycle']:.1f}"
        lines.append(
            f"| {names.get(label, label)} | {rate:.3g} | {pk['hz'] / rate:.3g} | "
            f"{rate * flops_per_step / 1e9:.2f} | {100 * rate * flops_per_step / flop_peak:.2g} | "
            f"{counted or ' | '} |"
        )
    lines.append("")
    if "error" in cg:
        lines.append(f"Callgrind counts: not available ({cg['error']}).")
    else:
        marks = ", ".join(
            f"CALLGRIND_{k.upper().replace('-', '_')} {v:.1f}"
            for k, v in cg.items()
            if k != "scalar"
        )
        lines.append(
            f"Recorded counts ({marks}): tests/test_callgrind.py fails when a kernel's count "
            "rises more than 10 % above them, or the fast kernel's reaction plant costs more than "
            "FAST_REACTION_MAX_RATIO times its paper plant."
        )
    lines.append("")
    if "error" in m4:
        lines.append(f"Cortex-M4F estimate: not available ({m4['error']}).")
    else:
        lines.append(
            f"Cortex-M4F float build ({m4['compiler']} {' '.join(M4_FLAGS)}; static "
            f"estimate: every instruction of the function "
            f"counted once with the Cortex-M4 TRM cycle counts, loads/stores at 2, taken "
            f"branches at 3, VDIV 14, literal-pool words not counted; the law's own sin/cos "
            f"(max abs error 1.2e-7) is inlined, constants are folded at init and the law "
            f"divides once): twr_lfb_control {m4['lfb_instructions']} instructions, about "
            f"{m4['lfb_cycles']} cycles ({m4['lfb_cycles'] / 168:.2g} us at 168 MHz; target "
            f"<= {M4_LFB_TARGET}); twr_lqr_control {m4['lqr_instructions']} instructions, about "
            f"{m4['lqr_cycles']} cycles (target < {M4_LQR_TARGET}); the reaction plant's law "
            f"twr_lfb_reaction_control {m4['lfb_reaction_instructions']} instructions, about "
            f"{m4['lfb_reaction_cycles']} cycles (folded the same way, one division). Text "
            f"size of the exported "
            f"controller objects (params.c, status.c, lfb.c, lqr.c at -O2): "
            f"{m4['controller_text_bytes']} bytes."
        )
    return lines


def machine_description() -> str:
    """CPU, OS, Python and numpy versions and the load average, for the report."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}; load average "
        f"{load:.2f} at start"
    )


def numpy_final(params, controller, x0, t_final: float, dt: float):
    """``(status, final_state)`` of every member from the numpy reference engine, recording
    only the start and the horizon: the final state is the state at the horizon for the
    members that completed (the only ones compared or counted as converged)."""
    from twr.sim.simulate import simulate

    n_steps = int(round(t_final / dt))
    ref = simulate(
        params=params,
        controller=controller,
        initial_state=x0,
        t_final=t_final,
        dt=dt,
        engine="numpy",
        record_every=n_steps,
    )
    idx = np.rint(ref.end_time / dt / n_steps).astype(int)
    return ref.status, ref.state[np.arange(len(x0)), idx]


def deviation_from_numpy(params, controller, x0, t_final: float, dt: float) -> dict:
    """Max relative deviation (to max(1, |x|)) of the C engines' final states from the numpy
    reference from the initial states x0, over the members numpy completes (inf when a
    status differs). Keys are the engine names of twr.bench."""
    from twr.sim.c import binding as cengine
    from twr.sim.simulate import SimStatus

    ref_status, ref_final = numpy_final(params, controller, x0, t_final, dt)
    done = ref_status == SimStatus.COMPLETED
    want = ref_final[done]
    dev = {"numpy": 0.0}
    for key, kw in (("c", {"kernel": "fast"}), ("c-exact", {}), ("scalar-c", {"scalar": True})):
        status, _, final = cengine.rollout_final(
            x0, params=params, controller=controller, t_final=t_final, dt=dt, **kw
        )
        rel = np.abs(final[done] - want) / np.maximum(1.0, np.abs(want))
        dev[key] = float(rel.max()) if np.array_equal(status, ref_status) else float("inf")
    return dev
