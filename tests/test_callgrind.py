"""Instructions per state-step of the batch kernels, counted by callgrind (independent of the
machine's load), may not rise by more than CALLGRIND_RISE over the figures recorded in
docs/benchmarks.md: a change that slows a kernel down fails here, and recording a new figure
is an explicit regeneration of that file (``make bench``). Under valgrind the kernels also run
their AVX2 code, which is checked here against the code this CPU picks."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tolerances import CALLGRIND_RISE, FAST_KERNEL, FAST_REACTION_MAX_RATIO
from tools import require_tool
from twr.bench.kernels import callgrind_per_state_step, rollout_states

BENCHMARKS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"


KERNELS = {"EXACT": "exact", "FAST": "fast", "FAST_REACTION": "fast-reaction"}


def recorded() -> dict:
    """The counts of the last `make bench` (CALLGRIND_EXACT, CALLGRIND_FAST and
    CALLGRIND_FAST_REACTION), by kernel name."""
    text = BENCHMARKS.read_text()
    found = dict(re.findall(r"CALLGRIND_(EXACT|FAST_REACTION|FAST) ([\d.]+)", text))
    if set(found) != set(KERNELS):
        pytest.fail(f"{BENCHMARKS.name} records no callgrind counts; run `make bench`")
    return {KERNELS[k]: float(v) for k, v in found.items()}


def test_instructions_per_state_step_do_not_rise():
    require_tool("valgrind", "apt-get install valgrind")
    require_tool("cc", "apt-get install gcc")
    want = recorded()
    got = callgrind_per_state_step(tuple(want))
    for kernel, count in got.items():
        assert count <= want[kernel] * (1 + CALLGRIND_RISE), (
            f"{kernel} kernel: {count:.1f} instructions per state-step, recorded "
            f"{want[kernel]:.1f} (+{100 * (count / want[kernel] - 1):.0f} %)"
        )
    # the fast kernel is the cheaper one, or it has no reason to exist
    assert got["fast"] < got["exact"]
    # the reaction plant with its own law costs the fast kernel little more than the paper's
    ratio = got["fast-reaction"] / got["fast"]
    assert ratio <= FAST_REACTION_MAX_RATIO, f"reaction / paper plant: {ratio:.2f}x"


def test_the_kernels_avx2_code_agrees_with_the_code_this_cpu_runs():
    """Under valgrind (no AVX-512) the kernels run their AVX2 clones: the exact kernel gives
    the same bits, the fast one agrees to FAST_KERNEL (the clones may contract differently;
    with GCC 12 they give the same bits too), with the same statuses."""
    require_tool("valgrind", "apt-get install valgrind")
    require_tool("cc", "apt-get install gcc")
    runs = rollout_states(("exact", "fast"), 64, 600, emulated=True)
    for kernel in ("exact", "fast"):
        status, final = runs[kernel]
        status_v, final_v = runs[kernel, "valgrind"]
        assert np.array_equal(status, status_v), kernel
        scale = np.maximum(1.0, np.abs(final))
        limit = 0.0 if kernel == "exact" else FAST_KERNEL
        assert np.all(np.abs(final_v - final) <= limit * scale), kernel
