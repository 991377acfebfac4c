"""The control step and the estimators on a Cortex-M4F, measured: libtwr's float build for the
M4F (arm-none-eabi-gcc, the export's flags) run under the Unicorn CPU emulator, every
executed instruction counted and weighted by the cycle table of :mod:`twr.bench.kernels`
(``M4_CYCLES``: the Cortex-M4 TRM counts, branches at 3 whether taken or not, so an upper
bound of the pipeline's cost; no wait states). Beside the static estimate of
:func:`twr.bench.kernels.m4_cycle_estimate` (each instruction of a function once) it follows loops
(the Kalman filter's matrix products) and the calls into newlib (the complementary filter's
atan2f), on the instructions the code really executes for a given input.

The emulator runs the Thumb-2 and VFPv4-D16 code of the M4F build on Unicorn's ARMv7 core
(the same instruction encodings; the M-profile system registers are not used by this code).
"""

from __future__ import annotations

import math
import struct
import subprocess
import tempfile
from pathlib import Path

from twr.controllers.lfb_reaction import design_lfb_reaction
from twr.design import PAPER_THETA_TILDE_DEG, paper_scaling_gains
from twr.firmware.m4 import _cycles, m4_disassembly, m4_image, m4_instructions, m4_tool
from twr.params import preset
from twr.sim.c.sources import ToolMissing

__all__ = ["m4_measure", "m4_trace_line", "MEASURED_FUNCTIONS"]

#: The functions measured, with what each is.
MEASURED_FUNCTIONS = {
    "twr_lfb_control": "the paper's LFB law",
    "twr_lfb_reaction_control": "the reaction plant's LFB law",
    "twr_lqr_control": "the LQR",
    "twr_kalman_update": "one Kalman filter update",
    "twr_complementary_update": "one complementary filter update, newlib's atan2f included",
}

#: Where the emulator keeps things: the image at its link address, the stack top, a
#: breakpoint the calls return to, and the argument blocks.
_BASE, _STACK, _STOP, _ARGS = 0x8000, 0xF0000, 0xFFF00, 0x80000


def _symbols(elf: Path) -> dict[str, int]:
    nm = subprocess.run([m4_tool("nm"), str(elf)], capture_output=True, text=True, check=True)
    parts = (line.split() for line in nm.stdout.splitlines())
    return {p[2]: int(p[0], 16) for p in parts if len(p) == 3}


class _Machine:
    """The image in Unicorn, with a call that counts what it executes."""

    def __init__(self, image: Path, symbols: dict, listing: dict) -> None:
        try:
            from unicorn import UC_ARCH_ARM, UC_HOOK_CODE, UC_MODE_THUMB, Uc
            from unicorn import arm_const as A
        except ImportError:
            raise ToolMissing("the unicorn package is missing (pip install unicorn)") from None
        self.A, self.symbols, self.listing = A, symbols, listing
        self.uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB)
        self.uc.mem_map(0, 0x100000)
        self.uc.mem_write(_BASE, image.read_bytes())
        # the FPU on: coprocessors 10 and 11 fully accessible, FPEXC.EN
        cpacr = self.uc.reg_read(A.UC_ARM_REG_C1_C0_2)
        self.uc.reg_write(A.UC_ARM_REG_C1_C0_2, cpacr | (0xF << 20))
        self.uc.reg_write(A.UC_ARM_REG_FPEXC, 0x40000000)
        self.uc.mem_write(_STOP, b"\x00\xbe\x00\xbe")  # bkpt: where every call returns
        self.count = [0, 0]
        self.uc.hook_add(UC_HOOK_CODE, self._hook)

    def _hook(self, _uc, address, _size, _user) -> None:
        mnemonic, operands = self.listing.get(address, ("?", ""))
        self.count[0] += 1
        self.count[1] += _cycles(mnemonic, operands)

    def call(self, name: str, ints=(), floats=()) -> tuple[int, int, int]:
        """(r0 on return, instructions executed, cycles) of ``name`` with the integer and
        pointer arguments ``ints`` (r0-r3) and the float ones ``floats`` (s0...)."""
        A, uc = self.A, self.uc
        registers = (A.UC_ARM_REG_R0, A.UC_ARM_REG_R1, A.UC_ARM_REG_R2, A.UC_ARM_REG_R3)
        for reg, value in zip(registers[: len(ints)], ints, strict=True):
            uc.reg_write(reg, value)
        for i, value in enumerate(floats):
            uc.reg_write(A.UC_ARM_REG_S0 + i, struct.unpack("<I", struct.pack("<f", value))[0])
        uc.reg_write(A.UC_ARM_REG_SP, _STACK)
        uc.reg_write(A.UC_ARM_REG_LR, _STOP | 1)
        self.count = [0, 0]
        uc.emu_start(self.symbols[name] | 1, _STOP)
        return uc.reg_read(A.UC_ARM_REG_R0), self.count[0], self.count[1]

    def floats(self, address: int, n: int) -> tuple[float, ...]:
        return struct.unpack(f"<{n}f", self.uc.mem_read(address, 4 * n))

    def write(self, address: int, fmt: str, *values) -> None:
        self.uc.mem_write(address, struct.pack(fmt, *values))


def m4_measure(pitch: float = 0.0873) -> dict:
    """Instructions executed and cycles (the cycle table) of :data:`MEASURED_FUNCTIONS` on
    the paper's robot at ``pitch`` rad from rest, with the torque each law returned (float
    build) for a check against Python: keys ``<function>_instructions``, ``_cycles``, and
    ``lfb_torque``, ``lfb_reaction_torque``, ``lqr_torque`` (N m).

    Raises
    ------
    ToolMissing
        Without the Arm compiler or the unicorn package.
    """
    with tempfile.TemporaryDirectory(prefix="twr-m4-") as tmp:
        elf, image = m4_image(Path(tmp)), Path(tmp) / "m4.bin"
        subprocess.run([m4_tool("objcopy"), "-O", "binary", str(elf), str(image)], check=True)
        listing = {a: (m, o) for _, a, m, o in m4_instructions(m4_disassembly(elf))}
        m = _Machine(image, _symbols(elf), listing)
    p = preset("paper")
    params, law, gains, state, torque = (_ARGS + 0x1000 * i for i in range(5))
    assert m.call("twr_params_init", (params,), (p.M, p.m, p.I, p.Ip, p.l, p.r, p.g))[0] == 0
    m.write(state, "<4f", 0.0, 0.0, pitch, 0.0)
    out = {}

    def law_step(name, key):
        status, n, cycles = m.call(name, (law, state, torque), (0.0,))
        out.update({f"{name}_instructions": n, f"{name}_cycles": cycles})
        out[f"{key}_torque"] = m.floats(torque, 1)[0] if status == 0 else math.nan

    g = paper_scaling_gains(p, math.radians(PAPER_THETA_TILDE_DEG))
    m.write(gains, "<4f", g.k1, g.kd, g.kv, g.kw)
    assert m.call("twr_lfb_init", (law, params, gains, 0), (1e-3,))[0] == 0
    law_step("twr_lfb_control", "lfb")
    g = design_lfb_reaction(p, math.radians(89.0))
    m.write(gains, "<4f", g.k1, g.kd, g.kv, g.kw)
    assert m.call("twr_lfb_reaction_init", (law, params, gains), (1e-3,))[0] == 0
    law_step("twr_lfb_reaction_control", "lfb_reaction")
    m.write(gains, "<3f", -10.0, -400.0, -60.0)
    assert m.call("twr_lqr_init", (law, gains, 0))[0] == 0
    law_step("twr_lqr_control", "lqr")
    # the filters after their first reading (the steady path), on a reading of a robot at rest
    config, memory, reading = _ARGS + 0x6000, _ARGS + 0x7000, _ARGS + 0x8000
    m.write(reading, "<4f", 0.01, 0.2, 9.8, 1.0)
    m.write(config, "<64f", *([0.0] * 64))
    m.write(memory, "<i15f", 1, *([0.0] * 15))
    _, n, cycles = m.call("twr_kalman_update", (config, memory, reading, state), (0.5,))
    out.update({"twr_kalman_update_instructions": n, "twr_kalman_update_cycles": cycles})
    m.write(config, "<6fi", 0.005, p.r, 0.1, 0.02, 0.1, 0.5, 1)
    m.write(memory, "<i15f", 1, *([0.0] * 15))
    _, n, cycles = m.call("twr_complementary_update", (config, memory, reading, state))
    out.update(
        {"twr_complementary_update_instructions": n, "twr_complementary_update_cycles": cycles}
    )
    return out


def m4_trace_line(measured: dict) -> str:
    """The paragraph of docs/benchmarks.md for :func:`m4_measure`'s figures."""
    if "error" in measured:
        return f"Cortex-M4F, measured by emulation: not available ({measured['error']})."
    parts = [
        f"{name} ({what}) {measured[f'{name}_instructions']} instructions executed, about "
        f"{measured[f'{name}_cycles']} cycles"
        for name, what in MEASURED_FUNCTIONS.items()
    ]
    step = measured["twr_lfb_control_cycles"] + measured["twr_kalman_update_cycles"]
    return (
        "Cortex-M4F, measured by emulation (the same float build run under the Unicorn CPU "
        "emulator at a 5 degree tilt, every executed instruction counted and weighted by the "
        "same cycle table, branches at 3 whether taken or not, the filters on their steady "
        "path): " + "; ".join(parts) + f". The LFB step with the Kalman filter: about {step} "
        f"cycles, {step / 168:.2g} us at 168 MHz ({100 * step / 168_000:.2g} % of a 1 kHz period)."
    )
