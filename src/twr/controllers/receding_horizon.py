"""What the two MPC entrants share: the receding-horizon loop over a batch (one solve per
member and sample, warm-started from that member's previous plan), the timing of every solve,
the weights and terminal cost, and ``describe()``. A subclass gives :meth:`_plan`."""

from __future__ import annotations

import time

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.controllers.lqr import _weights as lqr_weights
from twr.controllers.sampled import DEFAULT_CONTROL_PERIOD, SampledMemory, control_period
from twr.params import RobotParams, finite_real
from twr.plants import Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT, X

__all__ = ["RecedingHorizon", "solve_timing", "check_horizon"]


def solve_timing(times, cpu_times=None) -> dict:
    """Median and 99th percentile (s) of the solves' wall times, their count, and whether the
    p99 fits a 200 Hz loop (below its 5 ms period); with ``cpu_times`` the same of the solving
    thread's CPU time (``cpu_median_s``, ``cpu_p99_s``, ``cpu_meets_200_hz``), which leaves out
    the time the thread waited for a core on a busy machine."""
    out = {}
    for prefix, values in (("", times), ("cpu_", cpu_times)):
        if values is None:
            continue
        values = np.asarray(values, dtype=float)
        p99 = float(np.percentile(values, 99)) if values.size else None
        out[f"{prefix}median_s"] = float(np.median(values)) if values.size else None
        out[f"{prefix}p99_s"] = p99
        out[f"{prefix}meets_200_hz"] = None if p99 is None else bool(p99 < DEFAULT_CONTROL_PERIOD)
    return {"count": int(np.size(times)), **out}


def check_horizon(value, name: str, high: int) -> int:
    """``value`` as an int in [1, high]; a ``ValueError`` naming ``name`` otherwise."""
    if not (isinstance(value, int | np.integer) and not isinstance(value, bool)):
        raise ValueError(f"{name} must be an integer in [1, {high}]; got {value!r}")
    if not 1 <= value <= high:
        raise ValueError(f"{name} must be an integer in [1, {high}]; got {value!r}")
    return int(value)


class RecedingHorizon:
    """The common part of the MPC controllers (see the module); ``plan_size`` numbers of
    memory per member."""

    law = ""
    rule = ""
    reference = ""

    def __init__(
        self,
        params: RobotParams,
        q,
        r: float,
        *,
        plant: str | Plant,
        horizon: int,
        period: float,
        torque_limit: float | None,
        include_position: bool = False,
    ) -> None:
        self.params, self.plant = params, get_plant(plant)
        self.horizon = check_horizon(horizon, "horizon", 200)
        self.control_period = control_period(period)
        self.include_position = bool(include_position)
        self.torque_limit = None
        if torque_limit is not None:
            self.torque_limit = finite_real(torque_limit, "torque_limit", "N m", positive=True)
        # the LQR's checks: n diagonal entries or n x n, finite, PSD; r finite > 0
        self.Q, self.R = lqr_weights(q, r, 4 if self.include_position else 3)
        self.P = np.zeros_like(self.Q)  # the subclass's terminal cost
        self.solve_times: list[float] = []
        self.solve_cpu_times: list[float] = []
        self.failures = 0

    def start_memory(self, plan_size: int, start=None) -> None:
        """Per-member plans of ``plan_size`` numbers (zeros unless ``start`` says)."""
        self.memory = SampledMemory(plan_size, start)

    def reset(self) -> None:
        """Forget the warm starts (a new run)."""
        self.memory.reset()

    def feedback_state(self, state, speed_ref: float = 0.0) -> np.ndarray:
        """z of the physical states (..., n): (x,) xdot - xdot_ref, theta, thetadot."""
        state = np.asarray(state, dtype=float)
        cols = [state[..., XDOT] - speed_ref, state[..., THETA], state[..., THETADOT]]
        if self.include_position:
            if speed_ref != 0.0:
                raise ValueError(f"{self.name} with position feedback needs speed_ref = 0 m/s")
            cols.insert(0, state[..., X])
        return np.stack(cols, axis=-1)

    def _plan(self, z0, speed_ref, previous):
        """(first move N m, new plan, solved) from z0 and the member's previous plan."""
        raise NotImplementedError

    def timed(self, solve, *args):
        """``solve(*args)``, its wall time added to :attr:`solve_times` and the thread's CPU
        time to :attr:`solve_cpu_times`."""
        start, cpu = time.perf_counter(), time.thread_time()
        out = solve(*args)
        self.solve_times.append(time.perf_counter() - start)
        self.solve_cpu_times.append(time.thread_time() - cpu)
        return out

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        shape = state.shape[:-1]
        z = self.feedback_state(state, speed_ref).reshape(-1, self.Q.shape[0])
        memory = self.memory.current((z.shape[0],))
        torque = np.full(z.shape[0], np.nan)  # a non-finite state is flagged NONFINITE below
        for i, z0 in enumerate(z):
            if np.all(np.isfinite(z0)):
                torque[i], plan, solved = self._plan(z0, speed_ref, memory[i])
                self.failures += not solved
                if np.all(np.isfinite(plan)):
                    memory[i] = plan
        torque = torque.reshape(shape)
        status = np.full(shape, ControlStatus.OK, dtype=np.int8)
        torque, status = nonfinite_guard(state, torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def lyapunov(self, state, speed_ref: float = 0.0):
        """z' P z, the terminal cost (the unconstrained cost-to-go)."""
        z = self.feedback_state(state, speed_ref)
        return np.einsum("...i,ij,...j->...", z, self.P, z)

    def solve_timing(self) -> dict:
        """:func:`solve_timing` of every solve so far (wall and CPU time)."""
        return solve_timing(self.solve_times, self.solve_cpu_times)

    def describe(self) -> dict:
        """The rule, its reference, the weights, horizon and limit, and the solve times."""
        return {
            "law": self.law,
            "rule": self.rule,
            "reference": self.reference,
            "plant": self.plant.name,
            "q": np.diag(self.Q).tolist(),
            "r": float(self.R[0, 0]),
            "horizon": self.horizon,
            "control_period_s": self.control_period,
            "torque_limit_Nm": self.torque_limit,
            "solve_timing": self.solve_timing(),
            "failures": self.failures,
        }
