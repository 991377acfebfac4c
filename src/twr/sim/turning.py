"""Simulation of the turning robot: :func:`simulate_turning` runs a
:class:`~twr.sim.turning_loop.TurningLoop` from one or many full states on an engine
(``method="rk4"``: :mod:`twr.sim.engines.turning_rk4`; ``"reference"``: DOP853,
:mod:`twr.sim.engines.turning_dop853`) and returns a :class:`TurningTrajectory`.

Before an RK4 run each member's linearised loop (the law at every stage, the references of its
start held) is checked against RK4's stability region at the step
(:func:`twr.sim.numerics.unstable_modes`): a member outside it is not run and ends NUMERICAL
at t = 0 with a message saying the step it needs, as the planar :func:`twr.sim.simulate`
does.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twr.plants import turning
from twr.plants.turning import FULL_STATE_SIZE, PSIDOT, STATE_SIZE, THETA, V
from twr.sim.engines import turning_dop853, turning_rk4
from twr.sim.numerics import IntegrationCheck, central_jacobian, unstable_modes
from twr.sim.simulate import as_batch
from twr.sim.turning_loop import TURNING_MESSAGES, TurningLoop, TurningResult, TurningStatus
from twr.sim.turning_metrics import FIELDS
from twr.util.serialise import atomic_path

__all__ = ["METHODS", "TurningTrajectory", "simulate_turning", "integration_check", "CSV_HEADER"]

METHODS = ("rk4", "reference")

#: The columns of :meth:`TurningTrajectory.to_csv`.
CSV_HEADER = (
    "t_s",
    "s_m",
    "v_m_s",
    "theta_rad",
    "thetadot_rad_s",
    "psi_rad",
    "psidot_rad_s",
    "X_m",
    "Y_m",
    "tau_left_Nm",
    "tau_right_Nm",
    "speed_ref_m_s",
    "yaw_rate_ref_rad_s",
)


@dataclass
class TurningTrajectory:
    """The result of :func:`simulate_turning`: for a batch of N starts the arrays have a leading
    member axis, for one start (a 1-D ``initial_state``) none.

    Attributes
    ----------
    t : array (K,)
        Sample times, s.
    state : array ([N,] K, 8)
        Full states (s, v, theta, thetadot, psi, psidot, X, Y); NaN after a member's end.
    torque : array ([N,] K, 2)
        tau_L, tau_R applied from each sample on (after the limit), N m.
    saturated : array ([N,] K, 2) of bool
        Whether each wheel's limit was active.
    reference : array ([N,] K, 2)
        The speed (m/s) and yaw-rate (rad/s) references in force.
    status : int or array (N,)
        :class:`~twr.sim.turning_loop.TurningStatus` code of each member.
    message : str or list of str
        Why each member ended, with the time.
    end_time : float or array (N,)
        Each member's end, s.
    metrics : dict
        The step metrics (:data:`twr.sim.turning_metrics.FIELDS`; a float or an (N,) array each).
    meta : dict
        What produced it: controller, method, step, reference, robot...
    """

    t: np.ndarray
    state: np.ndarray
    torque: np.ndarray
    saturated: np.ndarray
    reference: np.ndarray
    status: np.ndarray | int
    message: list[str] | str
    end_time: np.ndarray | float
    metrics: dict
    meta: dict = field(default_factory=dict)

    @property
    def batched(self) -> bool:
        """Whether this is a batch (a leading member axis)."""
        return self.state.ndim == 3

    def __len__(self) -> int:
        return self.state.shape[0] if self.batched else 1

    def __getitem__(self, i: int) -> TurningTrajectory:
        """Member ``i`` of a batch as a single trajectory."""
        if not self.batched:
            raise TypeError("a single trajectory has no members to index")
        return TurningTrajectory(
            t=self.t,
            state=self.state[i],
            torque=self.torque[i],
            saturated=self.saturated[i],
            reference=self.reference[i],
            status=int(self.status[i]),
            message=self.message[i],
            end_time=float(self.end_time[i]),
            metrics={k: float(v[i]) for k, v in self.metrics.items()},
            meta=self.meta,
        )

    def until_end(self) -> TurningTrajectory:
        """This single trajectory without the NaN samples after its end."""
        if self.batched:
            raise TypeError("until_end is for a single trajectory; index the batch first")
        valid = np.flatnonzero(~np.isnan(self.state).all(axis=-1))
        k = int(valid[-1]) + 1 if valid.size else 1
        return TurningTrajectory(
            self.t[:k],
            self.state[:k],
            self.torque[:k],
            self.saturated[:k],
            self.reference[:k],
            self.status,
            self.message,
            self.end_time,
            self.metrics,
            self.meta,
        )

    @property
    def theta(self):
        """Pitch, rad."""
        return self.state[..., THETA]

    @property
    def speed(self):
        """Forward speed, m/s."""
        return self.state[..., V]

    @property
    def yaw_rate(self):
        """Yaw rate, rad/s."""
        return self.state[..., PSIDOT]

    def to_csv(self, path: str | Path) -> None:
        """The samples of a single trajectory up to its end as CSV (:data:`CSV_HEADER`, SI
        units; an empty cell where a value does not exist, as the torque at a fall)."""
        run = self.until_end()
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(CSV_HEADER)
            for j in range(len(run.t)):
                values = (run.t[j], *run.state[j], *run.torque[j], *run.reference[j])
                writer.writerow(["" if np.isnan(v) else repr(float(v)) for v in values])

    def to_npz(self, path: str | Path) -> None:
        """Every array, the metrics and the metadata (as strings) in one ``.npz``, written to a
        temporary name and renamed."""
        with atomic_path(Path(path)) as tmp:
            np.savez_compressed(
                tmp,
                t=self.t,
                state=self.state,
                torque=self.torque,
                saturated=self.saturated,
                reference=self.reference,
                status=np.asarray(self.status),
                message=np.asarray(self.message),
                end_time=np.asarray(self.end_time),
                meta_keys=np.asarray(list(self.meta), dtype=str),
                meta_values=np.asarray([repr(v) for v in self.meta.values()], dtype=str),
                **{f"metric_{k}": np.asarray(v) for k, v in self.metrics.items()},
            )


def integration_check(spec: TurningLoop, x0: np.ndarray) -> IntegrationCheck:
    """Which members' linearised loops (about the upright moving at the references of their
    start, those held) RK4 cannot integrate at ``spec.dt``."""
    sample = spec.reference.start(x0.shape[0]).sample(0.0, x0)
    ops = np.zeros((x0.shape[0], STATE_SIZE))
    ops[:, V], ops[:, PSIDOT] = sample.speed, sample.yaw_rate

    def rates(x6):
        full = np.concatenate([x6, np.zeros((x6.shape[0], FULL_STATE_SIZE - STATE_SIZE))], axis=1)
        tau, _, _ = spec.torques(full, sample.speed, sample.yaw_rate)
        return turning.derivatives(spec.params, full, tau[:, 0], tau[:, 1])[:, :STATE_SIZE]

    with np.errstate(all="ignore"):
        return unstable_modes(central_jacobian(rates, ops), spec.dt)


def simulate_turning(spec: TurningLoop, initial_state, *, method: str = "rk4") -> TurningTrajectory:
    """Simulate ``spec`` from the full state(s) ``initial_state`` ((8,) or (N, 8): s, v, theta,
    thetadot, psi, psidot, X, Y in SI units) with ``method`` "rk4" (the numpy engine) or
    "reference" (DOP853 at the spec's tolerances)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    x0, single = as_batch(initial_state, FULL_STATE_SIZE)
    check = None
    if method == "rk4":
        check = integration_check(spec, x0)
        run = np.flatnonzero(~check.unstable)
        result = _refused(spec, x0)
        if run.size:
            result = _merge(result, turning_rk4.run(x0[run], spec), run)
    else:
        result = turning_dop853.run(x0, spec)
    traj = _trajectory(result, spec, method, check)
    return traj[0] if single else traj


def _refused(spec: TurningLoop, x0: np.ndarray) -> TurningResult:
    """Every member not integrated: status NUMERICAL at t = 0, its start its one sample."""
    n, k = x0.shape[0], spec.n_records
    states = np.full((n, k, FULL_STATE_SIZE), np.nan)
    states[:, 0] = x0
    return TurningResult(
        spec.record_times,
        states,
        np.full((n, k, 2), np.nan),
        np.zeros((n, k, 2), dtype=bool),
        np.full((n, k, 2), np.nan),
        np.full(n, TurningStatus.NUMERICAL, dtype=np.int8),
        np.zeros(n),
        {key: np.full(n, np.nan) for key in FIELDS},
    )


def _merge(base: TurningResult, part: TurningResult, rows: np.ndarray) -> TurningResult:
    """``base`` with the members ``rows`` replaced by those of ``part``."""
    arrays = []
    for whole, some in zip(base[1:7], part[1:7], strict=True):
        whole = whole.copy()
        whole[rows] = some
        arrays.append(whole)
    metrics = {k: v.copy() for k, v in base.metrics.items()}
    for key, value in part.metrics.items():
        metrics[key][rows] = value
    return TurningResult(base.t, *arrays, metrics)


def _trajectory(result: TurningResult, spec: TurningLoop, method: str, check) -> TurningTrajectory:
    messages = [
        f"{TURNING_MESSAGES[TurningStatus(s)]} (t = {e:.4g} s)"
        for s, e in zip(result.status, result.end_time, strict=True)
    ]
    if check is not None:
        for i in np.flatnonzero(check.unstable):
            messages[i] = check.message(i).replace("method='reference'", "the reference method")
    controller = spec.controller
    meta = dict(
        controller=controller.name,
        gains=controller.describe(),
        method=method,
        engine="numpy" if method == "rk4" else "scipy",
        plant="turning",
        dt=spec.dt,
        record_every=spec.record_every,
        t_final=spec.t_final,
        torque_limit=spec.torque_limit,
        mu=spec.mu,
        reference=spec.reference.describe(),
        fall_angle=spec.fall_angle,
        params=spec.params.to_dict(turning=True),
    )
    return TurningTrajectory(
        t=result.t,
        state=result.states,
        torque=result.torques,
        saturated=result.saturated,
        reference=result.references,
        status=result.status,
        message=messages,
        end_time=result.end_time,
        metrics=result.metrics,
        meta=meta,
    )
