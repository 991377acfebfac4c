"""Batch many variations into one :func:`twr.sim.simulate.simulate` call.

The numpy engine costs about the same per step for one member as for a thousand, so sweeps
(plants, gains, torque limits, controllers) run fastest as a single batch whose members
differ. These small adapters make a batch out of such variations without a second copy of
the dynamics or of any control law:

- :class:`RobotBatch`: one robot per member (each parameter an array over the batch); it
  duck-types :class:`~twr.params.RobotParams` for :func:`twr.plants.model.dynamics`, which is
  written with broadcasting arithmetic only.
- :class:`MemberwiseController`: a different controller for each member.
- :class:`LinearGainBatch`: linear state feedback with one gain row per member.
- :class:`PerMemberLimit`: a different symmetric torque limit for each member.

Each adapter is a :class:`~twr.controllers.base.Controller` (or a plant) evaluated on the
whole batch, as :func:`simulate` calls it; a member's result equals the unbatched run of the
same plant and controller (tests/test_matching.py checks this). They need the vectorised
``engine="numpy"`` (:data:`BATCH_ENGINE`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.controllers.lqr import LQRController
from twr.params import RobotParams, finite_real, real_array, real_values
from twr.plants.model import THETA, THETADOT, XDOT
from twr.sim.engines import libtwr
from twr.sim.simulate import simulate
from twr.sim.trajectory import select

__all__ = [
    "BATCH_ENGINE",
    "RobotBatch",
    "MemberwiseController",
    "LinearGainBatch",
    "PerMemberLimit",
    "Group",
    "simulate_groups",
]

#: Engine that evaluates plants and controllers as broadcasting numpy expressions.
BATCH_ENGINE = "numpy"

_FIELDS = ("M", "m", "I", "Ip", "l", "r", "g")


@dataclass(frozen=True)
class RobotBatch:
    """One validated :class:`RobotParams` per member, viewed as arrays of shape (N,).

    Build it with :meth:`of`; ``members[i]`` is the robot of member ``i``.
    """

    members: tuple[RobotParams, ...]

    @classmethod
    def of(cls, robots: Sequence[RobotParams]) -> RobotBatch:
        robots = tuple(robots)
        if not robots or not all(isinstance(p, RobotParams) for p in robots):
            raise ValueError("RobotBatch needs a non-empty sequence of RobotParams")
        return cls(robots)

    def __len__(self) -> int:
        return len(self.members)

    def __getattr__(self, name: str):
        if name in _FIELDS:
            return np.array([getattr(p, name) for p in self.members])
        raise AttributeError(name)

    def to_dict(self) -> dict[str, list[float]]:
        """Each parameter as a list over the members (SI units)."""
        return {name: [getattr(p, name) for p in self.members] for name in _FIELDS}


class MemberwiseController:
    """Member ``i`` of the batch is controlled by ``controllers[assignment[i]]``.

    Each controller is evaluated on its own members only (in batch order), so a batched
    controller such as :class:`LinearGainBatch` holds one row per member it controls.
    """

    def __init__(self, controllers: Sequence, assignment) -> None:
        self.controllers = list(controllers)
        self.assignment = np.asarray(real_values(assignment, "assignment"))
        if self.assignment.dtype.kind not in "iu":
            raise ValueError(
                f"assignment must be controller indices (integers); got {assignment!r}"
            )
        if self.assignment.ndim != 1 or self.assignment.size == 0:
            raise ValueError("assignment must be a non-empty 1-D array of controller indices")
        if self.assignment.min() < 0 or self.assignment.max() >= len(self.controllers):
            raise ValueError(f"assignment indices must be in [0, {len(self.controllers)})")
        self.name = " | ".join(c.name for c in self.controllers)

    def _masks(self):
        return [(c, self.assignment == j) for j, c in enumerate(self.controllers)]

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        torque = np.zeros(state.shape[:-1])
        status = np.zeros(state.shape[:-1], dtype=np.int8)
        for c, sel in self._masks():
            if sel.any():
                out = c(state[sel], speed_ref)
                torque[sel] = out.torque
                status[sel] = out.status
        return ControlOutput(torque=torque, status=status)

    def lyapunov(self, state, speed_ref: float = 0.0):
        state = np.asarray(state, dtype=float)
        values = np.full(state.shape[:-1], np.nan)
        with np.errstate(invalid="ignore", over="ignore"):
            for c, sel in self._masks():
                if sel.any():
                    values[sel] = c.lyapunov(state[sel], speed_ref)
        return values


class LinearGainBatch:
    """T = -K_i z for member ``i``, with z = (xdot - xdot_ref, theta, thetadot) and one gain
    row K_i (N m per m/s, per rad, per rad/s) per member; the linear law of
    :class:`~twr.controllers.lqr.LQRController` without position feedback."""

    def __init__(self, gains, name: str = "linear (batch)") -> None:
        K = real_array(gains, "gains", finite=False)
        if K.ndim != 2 or K.shape[1] != 3 or not np.all(np.isfinite(K)):
            raise ValueError(f"gains must be a finite (N, 3) array; got shape {K.shape}")
        self.K = K
        self.name = name

    def _z(self, state, speed_ref):
        return np.stack(
            [state[..., XDOT] - speed_ref, state[..., THETA], state[..., THETADOT]], axis=-1
        )

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        z = self._z(state, speed_ref)
        K = self.K.reshape(self.K.shape[:1] + (1,) * (state.ndim - 2) + (3,))
        with np.errstate(invalid="ignore", over="ignore"):
            torque = -np.sum(z * K, axis=-1)
        status = np.full(torque.shape, ControlStatus.OK, dtype=np.int8)
        torque, status = nonfinite_guard(state, torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def lyapunov(self, state, speed_ref: float = 0.0):
        return np.full(np.asarray(state).shape[:-1], np.nan)


class PerMemberLimit:
    """Saturate the torque of ``controller`` at ``limits[i]`` N m for member ``i``
    (``inf`` for no limit); ``saturated_fraction`` is not tracked, the torque returned is the
    applied one."""

    def __init__(self, controller, limits) -> None:
        self.controller = controller
        self.limits = real_array(limits, "limits", finite=False)
        if self.limits.ndim != 1 or np.any(~(self.limits > 0)):
            raise ValueError("limits must be a 1-D array of positive torques (N m) or inf")
        self.name = f"{controller.name} (limited)"

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        out = self.controller(state, speed_ref)
        lim = self.limits.reshape(self.limits.shape + (1,) * (state.ndim - 2))
        return ControlOutput(torque=np.clip(out.torque, -lim, lim), status=out.status)

    def lyapunov(self, state, speed_ref: float = 0.0):
        return self.controller.lyapunov(state, speed_ref)


@dataclass
class Group:
    """Members that share a robot, a controller and a torque limit: ``states`` (n, 4) are
    their physical initial states; ``robot`` (their parameters) defaults to the robot of the
    call and ``torque_limit`` (N m) to none."""

    controller: object
    states: np.ndarray
    robot: RobotParams | None = None
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        self.states = real_array(self.states, "states", last=4)
        if self.torque_limit is not None:
            self.torque_limit = finite_real(self.torque_limit, "torque_limit", "N m", positive=True)


def _fast_engine(controller, kwargs) -> bool:
    """Whether ``engine="auto"`` runs this controller (and the loop of ``kwargs``) in C, one
    :func:`simulate` per group. A sensor model's noise and the instruments' draws stay one
    batch: member ``i`` draws from the seed (seed, i) of its index in the whole batch, not in
    its group (and such loops are sampled, so one numpy batch is fast)."""
    if kwargs.get("sensor") is not None or kwargs.get("estimator") is not None:
        return False
    return libtwr.usable(controller, kwargs.get("plant", "paper"))


def simulate_groups(
    params: RobotParams, groups: Sequence[Group], *, force_batch: bool = False, **kwargs
) -> list:
    """Simulate every group and return one batch :class:`~twr.simulate.Trajectory` per group.

    With the fast engine (``engine="auto"`` resolving to C for every controller) each group
    is its own :func:`simulate` call. Otherwise (or with ``force_batch``) all groups run as
    one numpy batch: robots through :class:`RobotBatch`, limits through
    :class:`PerMemberLimit`, controllers through :class:`MemberwiseController`, with every
    linear controller merged into one :class:`LinearGainBatch`. ``kwargs`` go to
    :func:`simulate` (``t_final``, ``dt``, ``record_every``, ``speed_ref``...).
    """
    groups = [
        Group(
            g.controller, np.atleast_2d(np.asarray(g.states, dtype=float)), g.robot, g.torque_limit
        )
        for g in groups
    ]
    if not force_batch and all(_fast_engine(g.controller, kwargs) for g in groups):
        return [
            simulate(
                params=g.robot or params,
                controller=g.controller,
                initial_state=g.states,
                torque_limit=g.torque_limit,
                **kwargs,
            )
            for g in groups
        ]
    sizes = [len(g.states) for g in groups]
    states = np.vstack([g.states for g in groups])
    linear = [
        isinstance(g.controller, LQRController) and not g.controller.include_position
        for g in groups
    ]
    controllers, assignment, lin_rows = [], [], []
    lin_index = None
    for g, n, is_lin in zip(groups, sizes, linear, strict=True):
        if is_lin:
            if lin_index is None:
                lin_index = len(controllers)
                controllers.append(None)
            lin_rows.append(np.tile(g.controller.K, (n, 1)))
            assignment += [lin_index] * n
        else:
            idx = next((i for i, c in enumerate(controllers) if c is g.controller), None)
            if idx is None:
                idx = len(controllers)
                controllers.append(g.controller)
            assignment += [idx] * n
    if lin_index is not None:
        controllers[lin_index] = LinearGainBatch(np.vstack(lin_rows), name="linear")
    ctrl = (
        controllers[0] if len(controllers) == 1 else MemberwiseController(controllers, assignment)
    )
    limits = [np.inf if g.torque_limit is None else g.torque_limit for g in groups]
    if any(np.isfinite(limits)):
        ctrl = PerMemberLimit(ctrl, np.repeat(limits, sizes))
    robots = [g.robot or params for g in groups]
    members = (
        params
        if all(p == params for p in robots)
        else RobotBatch.of([p for p, n in zip(robots, sizes, strict=True) for _ in range(n)])
    )
    traj = simulate(
        params=members, controller=ctrl, initial_state=states, engine=BATCH_ENGINE, **kwargs
    )
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    return [select(traj, slice(bounds[i], bounds[i + 1])) for i in range(len(groups))]
