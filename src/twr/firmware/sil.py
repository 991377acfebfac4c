"""Firmware in the loop (software in the loop, SIL): the folder that ``twr export-c`` wrote,
compiled in float (``-DTWR_USE_FLOAT``) for this host as a shared library, runs as the
controller of the simulated sampled loop.

At each control instant the simulation puts the readings the feedback path gives (the exact
state, a noisy and delayed one, or the estimator's output from the simulated instruments)
where the board's ``board_read_state()`` reads them, calls ``example.c``'s
``twr_example_step()`` exactly as the board's timer interrupt does, and holds the torque that
``board_set_torque()`` received (0 after ``board_fault()``) over the period. The same loop
runs again with the Python law rebuilt from the folder's ``twr_config.h`` (the doubles of the
design), so the difference is the firmware's alone: its float arithmetic and its code.

The plant is a parameter (a key of :data:`twr.plants.PLANTS`): a new plant needs nothing here.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twr.controllers import LFBController, LQRController
from twr.controllers.base import ControlOutput, ControlStatus
from twr.controllers.lfb import LFBGains
from twr.controllers.lfb_reaction import LFBReactionController
from twr.firmware.config import DEFAULT_TORQUE_LIMIT
from twr.firmware.sil_filters import (
    BOARD_FILTERS,
    FILTER_FILES,
    FirmwareEstimator,
    FirmwareFilters,
    folder_filter,
    python_twin,
)
from twr.firmware.sil_process import HOST_MAIN, FirmwareFault, FirmwareProcess, TimeLimits
from twr.hardware.motor import MotorModel
from twr.params import RobotParams
from twr.plants import PLANT_CODES
from twr.plants.model import THETA
from twr.sim.simulate import simulate
from twr.sim.trajectory import Trajectory

__all__ = [
    "FirmwareConfig",
    "Firmware",
    "FirmwareController",
    "SilResult",
    "read_config",
    "sil_simulate",
    "BOARD_SIL",
    "CompilerMissing",
    "FirmwareFault",
    "TimeLimits",
]

#: The longest a folder may take to compile for the host, s.
COMPILE_LIMIT = 300.0

#: The board functions of example.c for the simulation, and the entry points it calls.
BOARD_SIL = (
    r"""/* board_sil.c: example.c's board functions fed by the simulation (twr sil). */
#include "twr/twr.h"

int twr_example_init(void);
void twr_example_step(twr_real speed_ref);

static twr_real reading[4];
static twr_real applied;
static int fault;

void board_read_state(twr_real state[4]) {
    int i;
    for (i = 0; i < 4; ++i) state[i] = reading[i];
}

void board_set_torque(twr_real torque) { applied = torque; }

void board_fault(int status) { fault = status; }

int twr_sil_init(void) { return twr_example_init(); }

int twr_sil_step(const double state[4], double speed_ref, double *torque) {
    int i;
    for (i = 0; i < 4; ++i) reading[i] = (twr_real)state[i];
    applied = 0;
    fault = 0;
    twr_example_step((twr_real)speed_ref);
    *torque = (double)applied;
    return fault;
}

int twr_sil_real_size(void) { return (int)sizeof(twr_real); }
"""
    + BOARD_FILTERS
)

_DEFINE = re.compile(r"^#define TWR_CFG_(\w+) (?:\(\(twr_real\)(\S+)\)|(-?\d+))", re.M)


class CompilerMissing(RuntimeError):
    """No C compiler to build the firmware for the host."""


@dataclass(frozen=True)
class FirmwareConfig:
    """What an export folder's ``twr_config.h`` records: the robot, the law (rebuilt as the
    Python controller of the same doubles), the control period (s, or None), the torque
    limit of example.c (N m), the motors (or None) and the plant the law was designed for."""

    params: RobotParams
    plant: str
    controller: object
    control_period: float | None
    torque_limit: float
    motor: MotorModel | None


def read_config(folder) -> FirmwareConfig:
    """The :class:`FirmwareConfig` of the export folder ``folder``.

    Raises
    ------
    ValueError
        When the folder holds no ``twr_config.h`` written by ``twr export-c``.
    """
    path = Path(folder) / "twr_config.h"
    try:
        text = path.read_text()
    except OSError:
        raise ValueError(f"{folder} holds no twr_config.h: give a folder of twr export-c") from None
    cfg = {name: float(real if real else whole) for name, real, whole in _DEFINE.findall(text)}
    try:
        params = RobotParams(**{key: cfg[name] for key, name in _PARAM_NAMES.items()})
        if "CONTROLLER_LFB_REACTION" in cfg:
            gains = LFBGains(k1=cfg["K1"], kd=cfg["KD"], kv=cfg["KV"], kw=cfg["KW"])
            controller = LFBReactionController(params, gains, singular_guard=cfg["SINGULAR_GUARD"])
        elif "CONTROLLER_LFB" in cfg:
            gains = LFBGains(k1=cfg["K1"], kd=cfg["KD"], kv=cfg["KV"], kw=cfg["KW"])
            variant = "corrected" if cfg["VARIANT"] == 0 else "printed"
            controller = LFBController(
                params, gains, variant=variant, singular_guard=cfg["SINGULAR_GUARD"]
            )
        else:
            position = bool(cfg["INCLUDE_POSITION"])
            K = [cfg[f"K{i}"] for i in range(4 if position else 3)]
            controller = LQRController(params, K, include_position=position)
    except KeyError as exc:
        raise ValueError(f"{path} lacks TWR_CFG_{exc.args[0]}: export it again") from None
    motor_fields = {n[6:].lower(): v for n, v in cfg.items() if n.startswith("MOTOR_")}
    # folders of exports before the plant was recorded were all of the paper's plant
    plants = {code: name for name, code in PLANT_CODES.items()}
    return FirmwareConfig(
        plant=plants.get(int(cfg.get("PLANT", 0)), "paper"),
        params=params,
        controller=controller,
        control_period=cfg.get("CONTROL_PERIOD"),
        torque_limit=cfg.get("TORQUE_LIMIT", DEFAULT_TORQUE_LIMIT),
        motor=MotorModel(**motor_fields) if motor_fields else None,
    )


#: RobotParams field -> its TWR_CFG_ name in twr_config.h.
_PARAM_NAMES = {"M": "M", "m": "M_WHEELS", "I": "I", "Ip": "IP", "l": "L", "r": "R", "g": "G"}


class Firmware:
    """The export folder ``folder`` built in float as a host program (its ``src/*.c``,
    ``example.c``, :data:`BOARD_SIL` and :data:`twr.firmware.sil_process.HOST_MAIN`) and started as
    a child process (:class:`twr.firmware.sil_process.FirmwareProcess`, waited for at most
    ``limits``).
    ``cc`` is the compiler (default: the ``CC`` environment variable, else ``cc``). Call
    :meth:`close` (or use it in a ``with`` block) to stop the child.

    Raises
    ------
    CompilerMissing
        When the compiler is not found.
    RuntimeError
        When the folder does not compile, or its ``twr_example_init()`` fails.
    FirmwareFault
        When ``twr_example_init()`` crashes, ends the program or does not return.
    """

    def __init__(self, folder, cc: str | None = None, limits: TimeLimits | None = None) -> None:
        folder = Path(folder)
        self.folder = folder
        cc = cc or os.environ.get("CC") or "cc"
        if shutil.which(cc) is None:
            raise CompilerMissing(
                f"twr sil needs a C compiler ({cc!r} not found): install one, e.g. "
                "apt-get install gcc, or set CC"
            )
        sources = sorted(str(p) for p in (folder / "src").glob("*.c"))
        with tempfile.TemporaryDirectory(prefix="twr-sil-") as tmp:
            board, host = Path(tmp) / "board_sil.c", Path(tmp) / "sil_host.c"
            board.write_text(BOARD_SIL)
            host.write_text(HOST_MAIN)
            program = Path(tmp) / "firmware"
            command = [cc, "-std=c99", "-O2", "-DTWR_USE_FLOAT"]
            self.filter = folder_filter(folder)  # the folder's own estimator, if any
            command += [f"-DTWR_SIL_{self.filter.upper()}"] if self.filter else []
            command += ["-I", str(folder), *sources, str(folder / "example.c"), str(board)]
            command += [str(host), "-o", str(program), "-lm"]
            try:
                done = subprocess.run(
                    command, capture_output=True, text=True, timeout=COMPILE_LIMIT
                )
            except subprocess.TimeoutExpired:
                raise RuntimeError(f"{folder} did not compile within {COMPILE_LIMIT:g} s") from None
            if done.returncode != 0:
                first = (done.stderr.strip().splitlines() or ["no message"])[0]
                raise RuntimeError(f"{folder} does not compile for the host: {first}")
            self.process = FirmwareProcess(program, folder, limits)  # started: the file may go
        try:
            err, self.real_size = self.process.init()
        except BaseException:
            self.close()
            raise
        if err != 0:
            self.close()
            raise RuntimeError(f"twr_example_init() of {folder} failed with error {err}")

    def close(self) -> None:
        """Stop the firmware's process."""
        self.process.close()

    def __enter__(self) -> Firmware:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start_filters(self, n: int) -> FirmwareFilters:
        """``n`` members' C filters of the folder (its ``twr_complementary.h`` or
        ``twr_kalman.h``)."""
        return FirmwareFilters(self.process, n)

    def step_all(self, states, speed_ref: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """One call of ``twr_example_step()`` per row of ``states`` (n, 4) (m, m/s, rad,
        rad/s): (the torques set, N m; the fault statuses, 0 for none).

        Raises
        ------
        FirmwareFault
            When the step crashes, ends the program, does not return in time, sets a
            non-finite torque without a fault, or reports a fault code twr does not know.
        """
        states = np.asarray(states, dtype=float).reshape(-1, 4)
        torque, fault = self.process.step(states, speed_ref)
        known = np.isin(fault, [int(s) for s in ControlStatus])
        if not np.all(known):  # the loop maps only these; another code has no meaning here
            code = int(fault[np.argmin(known)])
            self.close()
            raise FirmwareFault(
                f"{self.folder}: twr_example_step() called board_fault({code}), which is not a "
                f"twr_ctrl_status ({', '.join(f'{int(s)} {s.name}' for s in ControlStatus)})",
                "unknown_fault",
            )
        bad = (fault == 0) & ~np.isfinite(torque)
        if np.any(bad):
            i = int(np.argmax(bad))
            self.close()
            raise FirmwareFault(
                f"{self.folder}: twr_example_step() set a non-finite torque ({torque[i]}) "
                f"without a fault for the reading {states[i].tolist()}",
                "nonfinite",
            )
        return torque, fault

    def step(self, state, speed_ref: float = 0.0) -> tuple[float, int]:
        """One call of ``twr_example_step()`` with the board reading ``state`` (m, m/s, rad,
        rad/s): (the torque set, N m; the fault status, 0 for none)."""
        torque, fault = self.step_all(state, speed_ref)
        return float(torque[0]), int(fault[0])


class FirmwareController:
    """The firmware as a controller of :func:`twr.sim.simulate.simulate` (one step per member
    and control instant); ``reference`` gives the name and the Lyapunov function."""

    def __init__(self, firmware: Firmware, reference) -> None:
        self.firmware, self.reference = firmware, reference
        self.name = f"{reference.name} firmware (float)"

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        torque, fault = self.firmware.step_all(state, speed_ref)
        shape = state.shape[:-1]
        status = fault.astype(np.int8)  # the codes of ControlStatus
        return ControlOutput(torque=torque.reshape(shape), status=status.reshape(shape))

    def lyapunov(self, state, speed_ref: float = 0.0):
        return self.reference.lyapunov(state, speed_ref)


@dataclass(frozen=True)
class SilResult:
    """The firmware's run, the Python sampled loop's run, and the largest pitch difference
    between them, rad (over the samples where both still run)."""

    firmware: Trajectory
    python: Trajectory
    max_pitch_difference: float


def sil_simulate(
    folder,
    *,
    initial_state,
    t_final: float = 5.0,
    dt: float = 1e-3,
    control_period: float | None = None,
    plant: str | None = None,
    speed_ref: float = 0.0,
    cc: str | None = None,
    firmware_estimator: bool = False,
    limits: TimeLimits | None = None,
    **feedback,
) -> SilResult:
    """Run the export folder ``folder`` in the loop from ``initial_state`` (4,), and the
    Python law of its ``twr_config.h`` in the same loop (numpy engine, same torque limit,
    plant, sensors and seeds). ``control_period`` and ``plant`` default to the ones the folder
    records;
    ``feedback`` are the hardware keywords of :func:`twr.sim.simulate.simulate` (``sensor``,
    ``instruments``, ``estimator``, ``motor``; ``motor`` defaults to the recorded one).
    With ``firmware_estimator`` the firmware's readings go through the folder's C filter
    (``twr export-c --estimator complementary|kalman``), the Python loop's through the
    Python filter it mirrors (:func:`twr.firmware.sil_filters.python_twin`, which checks that the
    folder's filter was exported for this loop). The firmware runs in a child process waited
    for at most ``limits`` (:class:`twr.firmware.sil_process.TimeLimits`).

    Raises
    ------
    FirmwareFault
        When the firmware crashes, ends the program, hangs or sets a non-finite torque: one
        line naming the folder and what happened.
    """
    config = read_config(folder)
    period = control_period if control_period is not None else config.control_period
    if period is None:
        raise ValueError(
            f"{folder} records no control period: give control_period (s), or export with "
            "--control-period"
        )
    feedback.setdefault("motor", config.motor)
    common = dict(
        params=config.params,
        initial_state=np.asarray(initial_state, dtype=float),
        t_final=t_final,
        dt=dt,
        plant=config.plant if plant is None else plant,
        speed_ref=speed_ref,
        torque_limit=config.torque_limit,
        control_period=period,
        engine="numpy",
        **feedback,
    )
    with Firmware(folder, cc, limits) as built:
        firmware = FirmwareController(built, config.controller)
        on_board = {}
        if firmware_estimator:
            if not built.filter or feedback.get("instruments") is None:
                raise ValueError(
                    "firmware_estimator (twr sil --estimator firmware) needs instruments "
                    f"(--sensors) and a folder exported with --estimator {'|'.join(FILTER_FILES)}"
                )
            if feedback.get("estimator") is not None:
                raise ValueError("give estimator or firmware_estimator, not both")
            common["estimator"] = python_twin(
                Path(folder),
                built.filter,
                config.params,
                period,
                feedback["instruments"],
                feedback["motor"],
                common["plant"],
            )
            on_board["estimator"] = FirmwareEstimator(str(folder)).bind(built)
        fw = simulate(controller=firmware, **{**common, **on_board})
    py = simulate(controller=config.controller, **common)
    with np.errstate(invalid="ignore"):
        diff = np.abs(fw.state[:, THETA] - py.state[:, THETA])
    both = np.isfinite(diff)
    biggest = float(np.max(diff[both])) if np.any(both) else math.nan
    return SilResult(firmware=fw, python=py, max_pitch_difference=biggest)
