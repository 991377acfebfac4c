"""The Cortex-M4F build of libtwr's float laws and estimators (the export's flags) and its
static cycle estimate: every instruction of a function counted once, weighted by the
Cortex-M4 cycle table. The image and its disassembly serve :mod:`twr.firmware.m4_trace` too, which
runs it under an emulator."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from twr.sim.c import sources as csources
from twr.sim.c.sources import ToolMissing

__all__ = [
    "M4_FLAGS",
    "M4_CYCLES",
    "M4_LFB_TARGET",
    "M4_LQR_TARGET",
    "M4_MAIN",
    "m4_tool",
    "m4_sources",
    "m4_image",
    "m4_disassembly",
    "m4_instructions",
    "m4_cycle_estimate",
]

_csrc = csources.tool_csrc_dir


#: The export's cross-compile for a Cortex-M4F (single precision, hard float).
M4_FLAGS = ["-std=c99", "-O2", "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16"]
M4_FLAGS += ["-mfloat-abi=hard", "-DTWR_USE_FLOAT"]

#: Cortex-M4 cycles per instruction class (ARM Cortex-M4 TRM, 3.3 and 7.2; no wait states,
#: a taken branch refills the 3-stage pipeline). Loads and stores pipeline in practice;
#: counting each at 2 makes the estimate an upper bound on straight-line code.
M4_CYCLES = [
    (r"^vdiv", 14),
    (r"^vsqrt", 14),
    (r"^v(mla|mls|nmla|nmls|fma|fms)", 3),
    (r"^(vldr|vstr|ldr|str)", 2),
    (r"^(vpush|vpop|push|pop|vldm|vstm|ldm|stm)", None),
    (r"^(bl|blx)$", 4),
    (r"^(b|bx|cb|cbz|cbnz|b\w\w)(\.\w)?$", 3),
    (r"^udiv|^sdiv", 7),
]


#: Targets of the exported float laws on a Cortex-M4F, cycles by :func:`m4_cycle_estimate`
#: (issue 15: the LFB step at most 200, from about 605 with newlib's sinf/cosf; the LQR
#: under 100).
M4_LFB_TARGET = 200
M4_LQR_TARGET = 100


def _cycles(mnemonic: str, operands: str) -> int:
    """Cycles of one instruction by M4_CYCLES (1 when no class matches)."""
    for pattern, cost in M4_CYCLES:
        if re.match(pattern, mnemonic):
            if cost is None:  # 1 + one per register moved
                regs = operands.count(",") + 1 if "{" in operands else 1
                if "-" in operands:
                    lo, hi = re.findall(r"[sdr](\d+)-[sdr](\d+)", operands)[0]
                    regs += int(hi) - int(lo)
                return 1 + regs
            return cost
    return 1


def _body(dump: str, function: str) -> str:
    """The disassembly of one function of an objdump listing."""
    start = dump.find(f"<{function}>:")
    return "" if start < 0 else dump[start:].split("\n\n", 1)[0]


#: A program that calls every function the Cortex-M4F figures cover (the static estimate
#: and :mod:`twr.firmware.m4_trace`), so that the linked image holds them.
M4_MAIN = r"""#include "twr/twr_reaction.h"
#include "twr/twr_sensed.h"
volatile float t; twr_lfb c; twr_lqr q; twr_real s[4]; twr_lfb_reaction cr;
twr_kalman_config k; twr_complementary_config cf; twr_estimator_state e; twr_readings rd;
int main(void) {
    twr_lfb_control(&c, s, 0, (twr_real *)&t);
    twr_lqr_control(&q, s, 0, (twr_real *)&t);
    twr_lfb_reaction_control(&cr, s, 0, (twr_real *)&t);
    twr_kalman_update(&k, &e, &rd, 0, s);
    twr_complementary_update(&cf, &e, &rd, s);
    return 0;
}
"""


def m4_tool(name: str) -> str:
    """The path of an Arm GNU tool (``gcc``, ``objdump``, ...), or ToolMissing."""
    path = shutil.which(f"arm-none-eabi-{name}")
    if path is None:
        raise ToolMissing(
            f"arm-none-eabi-{name} not found (apt-get install gcc-arm-none-eabi "
            "libnewlib-arm-none-eabi)"
        )
    return path


def m4_sources() -> list[Path]:
    """The .c files of the M4F image: the exported controllers (both plants' laws) and the
    estimators (csrc/sources.mk's lists)."""
    lists = csources.source_lists()
    names = lists["TWR_CONTROLLER_SRCS"] + lists["TWR_REACTION_CONTROLLER_SRCS"] + ["sensed.c"]
    return [_csrc() / "src" / n for n in dict.fromkeys(names) if n.endswith(".c")]


def m4_image(folder: Path) -> Path:
    """:data:`M4_MAIN` and :func:`m4_sources` built for the Cortex-M4F (the export's float
    flags, newlib nano) into ``folder``: the path of the ELF file."""
    main, elf = folder / "main.c", folder / "m4.elf"
    main.write_text(M4_MAIN)
    subprocess.run(
        [m4_tool("gcc"), *M4_FLAGS, f"-I{_csrc() / 'include'}", *map(str, m4_sources())]
        + [str(main), "-specs=nano.specs", "-specs=nosys.specs", "-lm", "-o", str(elf)],
        check=True,
    )
    return elf


def m4_disassembly(elf: Path) -> str:
    """``arm-none-eabi-objdump -d`` of ``elf``."""
    return subprocess.run(
        [m4_tool("objdump"), "-d", "--no-show-raw-insn", str(elf)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout


def m4_instructions(dump: str):
    """(function, address, mnemonic, operands) of every instruction of a disassembly
    (literal-pool ``.word`` data left out; the mnemonic without its ``.n``/``.w`` suffix)."""
    name = None
    for line in dump.splitlines():
        head = re.match(r"^[0-9a-f]+ <(\w+)>:$", line)
        if head:
            name = head.group(1)
            continue
        ins = re.match(r"^\s+([0-9a-f]+):\s+(\S+)\s*(.*)$", line)
        if ins and name and not ins.group(2).startswith("."):
            yield name, int(ins.group(1), 16), ins.group(2).split(".")[0], ins.group(3)


def m4_cycle_estimate() -> dict:
    """Static cycle estimate of the float laws on a Cortex-M4F: every instruction of the
    function counted once, weighted by M4_CYCLES (the law's own sin/cos is inlined into
    it; any libm sinf/cosf called would be counted along its |x| < pi/4 path), and the
    text size (bytes) of the exported controller objects (``arm-none-eabi-size``)."""
    gcc, size = m4_tool("gcc"), m4_tool("size")
    src = _csrc()
    with tempfile.TemporaryDirectory() as tmp:
        dump = m4_disassembly(m4_image(Path(tmp)))
        files = [str(src / "src" / f) for f in csources.controller_sources() if f.endswith(".c")]
        objects = []
        for f in files:
            objects.append(str(Path(tmp) / (Path(f).stem + ".o")))
            subprocess.run(
                [gcc, *M4_FLAGS, f"-I{src / 'include'}", "-c", f, "-o", objects[-1]], check=True
            )
        sizes = subprocess.run([size, *objects], capture_output=True, text=True, check=True)
        text_bytes = sum(int(line.split()[0]) for line in sizes.stdout.splitlines()[1:])
    functions = {}
    for name, _, mnemonic, operands in m4_instructions(dump):
        count = functions.setdefault(name, [0, 0])
        count[0] += 1
        count[1] += _cycles(mnemonic, operands)

    def cost(*names):
        return [sum(functions.get(n, [0, 0])[i] for n in names) for i in (0, 1)]

    calls = set(re.findall(r"\bbl\s+[0-9a-f]+ <(\w+)>", _body(dump, "twr_lfb_control")))
    trig = cost("sinf", "cosf", "__kernel_sinf", "__kernel_cosf") if calls else [0, 0]
    lfb = cost("twr_lfb_control")
    lqr = cost("twr_lqr_control")
    reaction_law = cost("twr_lfb_reaction_control")
    return {
        "lfb_reaction_instructions": reaction_law[0],
        "lfb_reaction_cycles": reaction_law[1],
        # functions the reaction law calls (none: its sin/cos is the library's own, inlined)
        "lfb_reaction_calls": sorted(
            set(re.findall(r"\bbl\s+[0-9a-f]+ <(\w+)>", _body(dump, "twr_lfb_reaction_control")))
        ),
        "lfb_instructions": lfb[0],
        "lfb_cycles": lfb[1] + trig[1],
        "libm_trig_cycles": trig[1],
        "lqr_instructions": lqr[0],
        "lqr_cycles": lqr[1],
        "controller_text_bytes": text_bytes,
        "compiler": "arm-none-eabi-gcc "
        + subprocess.run([gcc, "-dumpversion"], capture_output=True, text=True).stdout.strip(),
    }
