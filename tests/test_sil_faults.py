"""The user's firmware runs outside twr's process: a step or an init that segfaults, aborts,
ends the program, loops forever or sets a non-finite torque is reported in one line naming
the folder and what happened (exit code 2, or a status in --json), and Ctrl-C still stops a
hung run."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from tools import require_tool, run_cli
from twr.firmware.sil import FirmwareFault, TimeLimits, sil_simulate

TILT = [0.0, 0.0, math.radians(5.0), 0.0]

#: Bodies put at the start of twr_example_step() (or init): what a broken firmware does.
FAULTS = {
    "segfault": ("crashed", "SIGSEGV", "{ volatile int *p = 0; *p = 1; }"),
    "abort": ("crashed", "SIGABRT", "abort();"),
    "exit": ("exited", "exit status 0", "exit(0);"),
    "loop": ("hung", "did not return within", "for (;;) {}"),
    "nan": ("nonfinite", "non-finite torque", "board_set_torque((twr_real)NAN); return;"),
    "fault code": ("unknown_fault", "board_fault(300)", "board_fault(300); return;"),
}
#: Firmware that reads stdin and prints on stdout: the protocol is not theirs to touch.
NOISY = '{ extern int getchar(void); extern int puts(const char *); getchar(); puts("hi"); }'


@pytest.fixture(scope="module")
def healthy(tmp_path_factory):
    require_tool("cc", "apt-get install gcc")
    from twr.cli import main

    folder = tmp_path_factory.mktemp("healthy") / "export"
    argv = ["export-c", "--controller", "lqr", "--preset", "hobby", "--control-period", "0.005"]
    assert main([*argv, "--out", str(folder)]) == 0
    return folder


def broken(healthy, tmp_path, body: str, where: str = "step"):
    """A copy of the healthy folder whose example.c runs ``body`` first in ``where``."""
    folder = tmp_path / f"broken-{where}"
    shutil.copytree(healthy, folder)
    example = folder / "example.c"
    text = example.read_text()
    head = {
        "step": "void twr_example_step(twr_real speed_ref) {",
        "init": "int twr_example_init(void) {",
    }
    assert head[where] in text
    text = text.replace(head[where], head[where] + "\n    " + body, 1)
    example.write_text("#include <math.h>\n#include <stdlib.h>\n" + text)
    return folder


LIMITS = TimeLimits(init=2.0, step=0.5, run=20.0)


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_a_broken_step_is_reported_naming_the_folder_and_what_happened(healthy, tmp_path, fault):
    kind, words, body = FAULTS[fault]
    folder = broken(healthy, tmp_path, body)
    start = time.monotonic()
    with pytest.raises(FirmwareFault) as caught:
        sil_simulate(folder, initial_state=TILT, t_final=0.5, limits=LIMITS)
    assert time.monotonic() - start < 30  # the step limit, not the run, bounds the wait
    assert caught.value.kind == kind
    message = str(caught.value)
    assert str(folder) in message and words in message and "twr_example_step()" in message
    assert len(message.splitlines()) == 1


@pytest.mark.parametrize("fault", ["segfault", "loop", "exit"])
def test_a_broken_init_is_reported(healthy, tmp_path, fault):
    kind, words, body = FAULTS[fault]
    folder = broken(healthy, tmp_path, body, where="init")
    with pytest.raises(FirmwareFault, match="twr_example_init") as caught:
        sil_simulate(folder, initial_state=TILT, t_final=0.5, limits=LIMITS)
    assert caught.value.kind == kind and words in str(caught.value)


def test_the_run_limit_bounds_a_slow_firmware(healthy, tmp_path):
    """Each step returns within its limit, but the run's total time inside the firmware
    does not: the run limit stops it."""
    body = "{ volatile long i; for (i = 0; i < 20000000L; ++i) {} }"  # some ms per step
    folder = broken(healthy, tmp_path, body)
    limits = TimeLimits(init=2.0, step=5.0, run=0.3)
    with pytest.raises(FirmwareFault, match="run's time limit of 0.3 s") as caught:
        sil_simulate(folder, initial_state=TILT, t_final=5.0, limits=limits)
    assert caught.value.kind == "hung"


@pytest.mark.parametrize("fault", ["segfault", "exit", "nan"])
def test_the_command_exits_2_with_one_line_or_a_json_status(healthy, tmp_path, capsys, fault):
    kind, words, body = FAULTS[fault]
    folder = broken(healthy, tmp_path, body)
    code, out, err = run_cli(capsys, "sil", str(folder), "--pitch0", "5", "--t-final", "0.5")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and str(folder) in err and words in err
    code, out, err = run_cli(
        capsys, "sil", str(folder), "--pitch0", "5", "--t-final", "0.5", "--json"
    )
    assert code == 2
    report = json.loads(out)
    assert report["status"] == f"firmware_{kind}" and str(folder) in report["message"]


def test_the_limits_are_checked(healthy, capsys):
    for bad in ("0", "-1", "nan", "1e9"):
        code, _, err = run_cli(capsys, "sil", str(healthy), "--pitch0", "5", "--step-limit", bad)
        assert code == 2 and "--step-limit" in err
    with pytest.raises(ValueError, match="TimeLimits.step"):
        TimeLimits(step=0.0)
    with pytest.raises(ValueError, match="TimeLimits.run"):
        TimeLimits(run=True)


def test_ctrl_c_stops_a_firmware_hung_in_init(healthy, tmp_path):
    """The child runs in its own process group: SIGINT reaches twr, which stops it."""
    folder = broken(healthy, tmp_path, "for (;;) {}", where="init")
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # a long init limit: on a busy machine the default 10 s could end the hang before Ctrl-C
    args = ["sil", str(folder), "--pitch0", "5", "--init-limit", "600"]
    # Ctrl-C as a terminal delivers it: a test run started in the background (nohup ... &,
    # a CI runner's job) ignores SIGINT, and the child would inherit that
    start = (
        "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        f"sys.argv = ['twr', *{args!r}]; runpy.run_module('twr', run_name='__main__')"
    )
    argv = [sys.executable, "-c", start]
    child = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True, env=env)
    # wait until the firmware is running (its compiler is done: a cc child no more)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not _has_child_named(child.pid, "firmware"):
        time.sleep(0.1)
    assert _has_child_named(child.pid, "firmware")
    firmware_pids = _children(child.pid)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=20)
    assert child.returncode == 130 and "interrupted" in err, err
    for pid in firmware_pids:  # the hung firmware went with it
        assert not os.path.exists(f"/proc/{pid}") or _zombie(pid)


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(p) for p in f.read().split()]
    except OSError:
        return []


def _has_child_named(pid: int, name: str) -> bool:
    for child in _children(pid):
        try:
            with open(f"/proc/{child}/comm") as f:
                if f.read().strip() == name:
                    return True
        except OSError:
            pass
    return False


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] == "Z"
    except OSError:
        return True


def test_a_firmware_that_reads_stdin_and_prints_still_runs(healthy, tmp_path):
    folder = broken(healthy, tmp_path, NOISY)
    result = sil_simulate(folder, initial_state=TILT, t_final=0.2, limits=LIMITS)
    clean = sil_simulate(healthy, initial_state=TILT, t_final=0.2, limits=LIMITS)
    assert result.firmware.status == 0
    assert (result.firmware.state == clean.firmware.state).all()  # the same bits
