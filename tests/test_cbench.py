"""The C benchmarks' own logic: the Cortex-M4 cycle weights of the static estimate, and the
estimate of the exported float laws against their targets (needs the Arm cross compiler:
skipped without it, failed under CI)."""

from __future__ import annotations

import pytest

from tools import require_tool
from twr.bench.kernels import peak
from twr.firmware.m4 import M4_LFB_TARGET, M4_LQR_TARGET, _cycles, m4_cycle_estimate


@pytest.mark.parametrize(
    ("mnemonic", "operands", "cycles"),
    [
        ("vdiv", "s0, s1, s2", 14),  # VDIV.F32: 14 cycles (Cortex-M4 TRM 7.2)
        ("vsqrt", "s0, s1", 14),
        ("vfma", "s0, s1, s2", 3),
        ("vmla", "s0, s1, s2", 3),
        ("vmul", "s0, s1, s2", 1),
        ("vldr", "s0, [r0, #4]", 2),
        ("ldr", "r0, [r1]", 2),
        ("push", "{r4, r5, r6, r7, lr}", 6),  # 1 + one per register
        ("vpush", "{d8-d11}", 5),  # a range counts every register in it
        ("bl", "8000 <sinf>", 4),
        ("bne", "1f0 <x+0x10>", 3),  # a branch counts as taken (upper bound)
        ("udiv", "r0, r1, r2", 7),
        ("add", "r0, r1, r2", 1),
    ],
)
def test_cycle_weights(mnemonic, operands, cycles):
    assert _cycles(mnemonic, operands) == cycles


def test_peak_counts_flops_by_the_cpu_flags():
    pk = peak()
    assert pk["flops_per_cycle"] in (4, 16, 32) and pk["issue_per_cycle"] == 4


def test_exported_float_laws_meet_their_cycle_targets():
    for tool in ("arm-none-eabi-gcc", "arm-none-eabi-objdump", "arm-none-eabi-size"):
        require_tool(tool, "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi")
    m4 = m4_cycle_estimate()
    assert m4["libm_trig_cycles"] == 0, "the LFB law calls libm's sinf/cosf"
    assert m4["lfb_cycles"] <= M4_LFB_TARGET, m4
    assert m4["lqr_cycles"] < M4_LQR_TARGET, m4
    # the reaction plant's law: its own inlined sin/cos too, and well inside a 1 kHz period
    assert m4["lfb_reaction_calls"] == [] and 0 < m4["lfb_reaction_cycles"] < 1000, m4
    assert m4["controller_text_bytes"] > 0


def test_the_emulated_control_step_and_filters_fit_the_target():
    """The M4F build run under an emulator: each law returns the Python law's torque to the
    float build's tolerance, the LFB and LQR meet their cycle targets on the executed path
    too, and the law plus either filter fits well inside a 1 kHz period at 168 MHz (5 % of
    its 168 000 cycles)."""
    for tool in ("arm-none-eabi-gcc", "arm-none-eabi-objdump", "arm-none-eabi-objcopy"):
        require_tool(tool, "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi")
    import math

    from tolerances import FLOAT_BUILD
    from twr import LFBController, LQRController, preset
    from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
    from twr.design import PAPER_THETA_TILDE_DEG, paper_scaling_gains
    from twr.firmware.m4_trace import MEASURED_FUNCTIONS, m4_measure

    m = m4_measure(pitch=0.0873)
    p, x = preset("paper"), [0.0, 0.0, 0.0873, 0.0]
    laws = {
        "lfb": LFBController(p, paper_scaling_gains(p, math.radians(PAPER_THETA_TILDE_DEG))),
        "lfb_reaction": LFBReactionController(p, design_lfb_reaction(p, math.radians(89.0))),
        "lqr": LQRController(p, [-10.0, -400.0, -60.0]),
    }
    for key, law in laws.items():
        want = float(law(x).torque)
        assert abs(m[f"{key}_torque"] - want) <= FLOAT_BUILD * max(1.0, abs(want)), key
    assert m["twr_lfb_control_cycles"] <= M4_LFB_TARGET, m
    assert m["twr_lqr_control_cycles"] < M4_LQR_TARGET, m
    assert all(m[f"{f}_instructions"] > 0 for f in MEASURED_FUNCTIONS)
    for law in ("twr_lfb_control", "twr_lfb_reaction_control"):
        for estimator in ("twr_kalman_update", "twr_complementary_update"):
            assert m[f"{law}_cycles"] + m[f"{estimator}_cycles"] < 0.05 * 168_000, m
