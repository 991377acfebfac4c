"""C code generation for firmware: a self-contained folder with libtwr's controller sources,
a generated ``twr_config.h`` (:mod:`twr.firmware.config`: the robot parameters and gains at
full precision, and the command that made it), and a short example control loop
(``twr export-c``)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from twr.firmware.config import (
    DEFAULT_TORQUE_LIMIT,
    c_comment,
    c_literal,
    config_header,
    export_sources,
    hardware_record,
    real_literal,
)
from twr.params import finite_real
from twr.sim.c.sources import csrc_dir
from twr.util.outputs import carry_over, check_output_folder, command_output

__all__ = [
    "export_c",
    "config_header",
    "c_literal",
    "real_literal",
    "c_comment",
    "hardware_record",
    "DEFAULT_TORQUE_LIMIT",
    "csrc_dir",
    "EditedFiles",
    "MANIFEST",
]


EXAMPLE = r"""/* example.c: a fixed-rate control loop around the exported law.
 *
 * Implement the three board functions with the robot's drivers (board_host.c has host
 * versions to try the loop on a PC); call twr_example_step() from a timer interrupt at
 * the control period. The law returns a
 * status: anything but TWR_CTRL_OK means "do not apply this torque" (the torque is 0),
 * and the loop then cuts the motors. */
#include "twr/twr.h"
#include "twr_config.h"

/* Board interface: state in SI units (m, m/s, rad, rad/s), total wheel torque in N m. */
void board_read_state(twr_real state[4]);
void board_set_torque(twr_real torque);
void board_fault(int status);

#ifdef TWR_CFG_TORQUE_LIMIT
#define TORQUE_LIMIT TWR_CFG_TORQUE_LIMIT /* N m: the motors' limit */
#else
#define TORQUE_LIMIT ((twr_real)50.0)
#endif

static twr_config_controller controller;
static int ready;

/** Set up the law once at start-up. @return TWR_OK or a negative twr_error. */
int twr_example_init(void) {
    int err = twr_config_init(&controller);
    ready = err == TWR_OK;
    return err;
}

/** One control period: read, compute, saturate, apply. @param speed_ref m/s. */
void twr_example_step(twr_real speed_ref) {
    twr_real state[4], torque;
    twr_ctrl_status status;
    if (!ready) return;
    board_read_state(state);
    status = twr_config_control(&controller, state, speed_ref, &torque);
    if (status != TWR_CTRL_OK) {
        board_set_torque(0);
        board_fault((int)status);
        return;
    }
    if (torque > TORQUE_LIMIT) torque = TORQUE_LIMIT;
    if (torque < -TORQUE_LIMIT) torque = -TORQUE_LIMIT;
    board_set_torque(torque);
}
"""

BOARD_HOST = r"""/* board_host.c: the three board functions of example.c for a PC, so that the
 * exported folder links and runs as shipped. It holds the robot still at a 5 degree forward tilt
 * and prints the torque the law asks for in each control period. On the robot, replace
 * this file by the drivers (IMU and encoders in, motor torque out). */
#include <stdio.h>
#include "twr/twr.h"

int twr_example_init(void);
void twr_example_step(twr_real speed_ref);

#define PERIODS 5
#define TILT_RAD ((twr_real)0.087266462599716474) /* 5 degrees */

static twr_real applied;
static int fault;

void board_read_state(twr_real state[4]) {
    state[0] = 0;        /* wheel travel, m */
    state[1] = 0;        /* wheel speed, m/s */
    state[2] = TILT_RAD; /* pitch, rad */
    state[3] = 0;        /* pitch rate, rad/s */
}

void board_set_torque(twr_real torque) { applied = torque; }

void board_fault(int status) { fault = status; }

int main(void) {
    int k;
    if (twr_example_init() != TWR_OK) {
        fprintf(stderr, "twr_example_init failed: the gains in twr_config.h are invalid\n");
        return 1;
    }
    for (k = 0; k < PERIODS; ++k) {
        twr_example_step(0);
        printf("period %d: torque %.17g N m, fault %d\n", k, (double)applied, fault);
    }
    return fault != 0;
}
"""

README = """Exported by: {command}

Files: twr/twr.h (public header of libtwr), src/*.c (the controller sources), twr_config.h
(generated: parameters and gains), example.c (a control loop to adapt), board_host.c (the
board functions for a PC, to try the loop before the robot's drivers exist).

Try it on a PC (double precision): it prints the torque for a robot held at a 5 degree tilt:

    cc -std=c99 -O2 -I. src/*.c example.c board_host.c -lm -o example && ./example

Build for a Cortex-M4F (single precision, hard float):

    arm-none-eabi-gcc -std=c99 -O2 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 \\
        -mfloat-abi=hard -DTWR_USE_FLOAT -I. -c src/*.c example.c

On the target, compile example.c with your own board functions instead of board_host.c,
and link with -lm. Nothing allocates, prints or keeps global state but example.c's controller.
"""


#: Beside the exported files: the SHA-256 of each as written, so that a later export can
#: tell a file the user edited from one it wrote itself.
MANIFEST = ".twr-export.json"


class EditedFiles(FileExistsError):
    """The export would overwrite files that were edited since (or not written by) it."""

    def __init__(self, out: Path, names: list[str]) -> None:
        self.out, self.names = out, names
        super().__init__(
            f"{out} holds {', '.join(names)} changed since twr export-c wrote them (or not "
            "written by it); they are kept"
        )


def export_c(
    params,
    controller,
    out: Path,
    command: str,
    *,
    force: bool = False,
    control_period: float | None = None,
    torque_limit: float | None = None,
    motor=None,
    extra: dict[str, str] | None = None,
    plant: str = "paper",
) -> list[Path]:
    """Write the export folder ``out`` for ``controller`` on the robot ``params``; returns
    the files written. ``control_period`` (s), ``torque_limit`` (N m, the limit example.c
    applies; default :data:`DEFAULT_TORQUE_LIMIT`) and ``motor`` are recorded in
    ``twr_config.h``, with the ``plant`` the law was designed for; ``extra`` maps more file
    names to their text (the estimator's header). A file that is there with other contents
    than this export's and that the previous export did not leave as it is (an edited
    ``example.c``) is kept: the export raises :class:`EditedFiles` unless ``force``.

    The files are built in a staging folder and moved into ``out`` together under its lock
    (:func:`twr.util.outputs.command_output`); files of the user's own there are kept.

    Raises
    ------
    FileNotFoundError
        When neither a source checkout nor the installed package holds libtwr's sources.
    twr.util.outputs.UnsafeOutput
        When ``out`` is the root, a source checkout, a folder of other files that no export
        wrote, or holds a symbolic link.
    EditedFiles
        When files would be overwritten that were edited, without ``force``.
    """
    for name, value in (("control_period", control_period), ("torque_limit", torque_limit)):
        if value is not None:
            finite_real(value, name, positive=True)
    check_output_folder(out, "export-c", owned_if=MANIFEST)  # before anything is read there
    src = csrc_dir()
    files = {}
    # The library files the law needs (no rollout or threads): csrc/sources.mk.
    for name in export_sources(controller, src / "sources.mk"):
        files[name] = (src / ("" if name.startswith("src/") else "include") / name).read_bytes()
    texts = {
        "twr_config.h": config_header(
            params,
            controller,
            command,
            hardware=hardware_record(control_period, torque_limit, motor),
            plant=plant,
        ),
        "example.c": EXAMPLE,
        "board_host.c": BOARD_HOST,
        "README.txt": README.format(command=command),
        **(extra or {}),
    }
    files.update({name: text.encode() for name, text in texts.items()})
    try:
        known = json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError):
        known = {}
    known = known if isinstance(known, dict) else {}
    edited = []
    for name, data in files.items():
        path = out / name
        if path.is_file():
            now = hashlib.sha256(path.read_bytes()).hexdigest()
            if path.read_bytes() != data and known.get(name) != now:
                edited.append(name)
    if edited and not force:
        raise EditedFiles(out, edited)
    manifest = {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}
    with command_output(out, "export-c", owned_if=MANIFEST) as staging:  # one set, or none
        for name, data in files.items():
            (staging / name).parent.mkdir(parents=True, exist_ok=True)
            (staging / name).write_bytes(data)
        (staging / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        for folder in {name.split("/")[0] for name in files if "/" in name}:
            carry_over(out, staging, folder, skip=known)  # the user's own files there stay
    for name, digest in known.items():  # a previous export's file this one does not write
        path = out / name
        if name not in files and "/" not in name and path.is_file() and not path.is_symlink():
            if hashlib.sha256(path.read_bytes()).hexdigest() == digest:  # unless edited
                path.unlink()  # else twr sil would take a stale twr_complementary.h as ours
    return [out / name for name in files]
