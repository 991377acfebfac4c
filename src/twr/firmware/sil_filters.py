"""The export folder's own C estimator in the loop of ``twr sil --estimator firmware``: the
complementary filter of ``twr_complementary.h`` or the Kalman filter of ``twr_kalman.h``
(``twr export-c --estimator ...``), one C struct per member, fed the simulated readings and
the command of the period that ends, as the board's loop feeds it; and the checks that the
folder's filter was exported for the loop it runs in (control period, accelerometer height;
for the Kalman filter its whole design: the loop's own design must give the same gain)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twr.hardware.estimators import ComplementaryFilter, Estimator, KalmanFilter, kalman_design

__all__ = [
    "FILTER_FILES",
    "BOARD_FILTERS",
    "FirmwareFilters",
    "FirmwareEstimator",
    "folder_filter",
    "python_twin",
]

#: The filter kinds an export may hold, by the header that holds each.
FILTER_FILES = {"complementary": "twr_complementary.h", "kalman": "twr_kalman.h"}

#: The C of board_sil.c that drives the folder's filter (compiled with -DTWR_SIL_<KIND>): its
#: size, reset and update (readings gyro, forward and up specific force, wheel angle; the
#: input of the period, used by the Kalman filter).
BOARD_FILTERS = r"""
#ifdef TWR_SIL_COMPLEMENTARY /* the folder's C complementary filter, one struct per member */
#include "twr_complementary.h"

int twr_sil_cf_size(void) { return (int)sizeof(twr_complementary); }

void twr_sil_cf_init(void *f) { twr_complementary_init((twr_complementary *)f); }

void twr_sil_cf_update(void *f, const double r[4], double input, double out[4]) {
    twr_real s[4];
    int i;
    (void)input; /* the complementary filter does not use the command */
    twr_complementary_update((twr_complementary *)f, (twr_real)r[0], (twr_real)r[1],
                             (twr_real)r[2], (twr_real)r[3], s);
    for (i = 0; i < 4; ++i) out[i] = (double)s[i];
}
#endif

#ifdef TWR_SIL_KALMAN /* the folder's C Kalman filter, one state per member */
#include "twr_kalman.h"

int twr_sil_cf_size(void) { return (int)sizeof(twr_estimator_state); }

void twr_sil_cf_init(void *f) { twr_estimator_reset((twr_estimator_state *)f); }

void twr_sil_cf_update(void *f, const double r[4], double input, double out[4]) {
    twr_readings rd;
    twr_real s[4];
    int i;
    rd.gyro = (twr_real)r[0];
    rd.accel_forward = (twr_real)r[1];
    rd.accel_up = (twr_real)r[2];
    rd.wheel_angle = (twr_real)r[3];
    twr_kalman_update(twr_kalman_design(), (twr_estimator_state *)f, &rd, (twr_real)input, s);
    for (i = 0; i < 4; ++i) out[i] = (double)s[i];
}
#endif
"""


def folder_filter(folder) -> str | None:
    """The kind of filter the export folder holds ("complementary", "kalman"), or None."""
    found = [kind for kind, name in FILTER_FILES.items() if (Path(folder) / name).is_file()]
    return found[0] if found else None


class FirmwareFilters:
    """The runtime of :class:`FirmwareEstimator`: one C filter per member, in the
    firmware's process (:class:`twr.firmware.sil_process.FirmwareProcess`)."""

    def __init__(self, process, n: int) -> None:
        self._process, self.n = process, n
        process.start_filters(n)

    def update(self, readings, command) -> np.ndarray:
        """The (n, 4) estimates of the C filters from the readings and the command of the
        period that ends (the torque N m, or with motors the voltage V)."""
        columns = (readings.gyro, readings.accel_forward, readings.accel_up, readings.wheel_angle)
        rows = np.column_stack([np.broadcast_to(c, (self.n,)) for c in columns])
        command = np.broadcast_to(np.asarray(command, dtype=float), (self.n,))
        return self._process.update_filters(rows, command)


@dataclass(frozen=True)
class FirmwareEstimator(Estimator):
    """The export folder's C filter (float) as the estimator of the loop."""

    folder: str

    def bind(self, firmware) -> FirmwareEstimator:
        object.__setattr__(self, "_firmware", firmware)
        return self

    def start(self, params, period, instruments, n, motor=None, plant="paper"):
        return self._firmware.start_filters(n)


def python_twin(folder: Path, kind: str, params, period: float, instruments, motor, plant):
    """The Python estimator the folder's ``kind`` of filter mirrors in this loop, after
    checking that the filter was exported for it.

    Raises
    ------
    ValueError
        When the folder's filter was exported for another control period, accelerometer
        height or (Kalman) design: robot, plant, instruments or motor.
    """
    text = (folder / FILTER_FILES[kind]).read_text()
    if kind == "complementary":
        found = {
            k: float(v)
            for k, v in re.findall(r"^#define TWR_CF_(\w+) \(\(twr_real\)(\S+)\)", text, re.M)
        }
        height = instruments.accelerometer.height
        if not (math.isclose(found["PERIOD"], period) and math.isclose(found["HEIGHT"], height)):
            raise ValueError(
                f"{folder}/twr_complementary.h is for a control period of {found['PERIOD']:g} s "
                f"and an accelerometer {found['HEIGHT']:g} m above the axle; the loop has "
                f"{period:g} s and {height:g} m: export it again"
            )
        return ComplementaryFilter()
    spec = KalmanFilter()
    want = kalman_design(params, period, instruments, spec.torque_std, motor, plant)["K"]
    line = re.search(r"^\s*(\{.*\}) /\* K \*/,?$", text, re.M)  # one line per constant
    numbers = line.group(1).replace("{", " ").replace("}", " ").split(",") if line else []
    got = np.array([float(v) for v in numbers])
    if got.shape != want.ravel().shape or not np.array_equal(got, want.ravel()):
        raise ValueError(
            f"{folder}/twr_kalman.h was designed for another loop than this one (robot, plant "
            f"{plant}, control period {period:g} s, sensors, motor): export it again with the "
            "loop's --plant, --control-period, --sensors and --motor"
        )
    return spec
