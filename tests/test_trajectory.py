"""Trajectory: member selection equals indexing, and its files keep every array."""

import math

import numpy as np

from twr import LQRController, preset, simulate
from twr.sim.trajectory import load_npz, select

PARAMS = preset("paper")
STARTS = [[0.0, 0.0, math.radians(d), 0.0] for d in (5.0, -10.0, 20.0)]
BATCH = simulate(
    params=PARAMS, controller=LQRController.lqr(PARAMS), initial_state=STARTS, t_final=0.2
)


def test_select_equals_the_members_one_by_one():
    part = select(BATCH, slice(1, 3))
    assert len(part) == 2 and part.message == BATCH.message[1:3]
    for k, i in enumerate((1, 2)):
        np.testing.assert_array_equal(part[k].state, BATCH[i].state)
        np.testing.assert_array_equal(part[k].lyapunov, BATCH[i].lyapunov)
    np.testing.assert_array_equal(BATCH[::2].status, BATCH.status[::2])


def test_npz_and_csv_keep_the_lyapunov_value(tmp_path):
    BATCH.to_npz(tmp_path / "b.npz")
    np.testing.assert_array_equal(load_npz(tmp_path / "b.npz").lyapunov, BATCH.lyapunov)
    BATCH.to_csv(tmp_path / "b.csv")
    rows = np.genfromtxt(tmp_path / "b.csv", delimiter=",", names=True)
    first = rows[rows["member"] == 0]
    np.testing.assert_array_equal(first["lyapunov"], BATCH[0].lyapunov)
