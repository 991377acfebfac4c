"""The result of a simulation: :class:`Trajectory`, its CSV/NPZ files and member selection."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twr.params import real_values
from twr.plants.model import THETA, THETADOT, XDOT, X
from twr.util.serialise import atomic_path

__all__ = ["Trajectory", "load_npz", "select"]


@dataclass
class Trajectory:
    """Result of :func:`simulate`.

    For a batch of N initial states the arrays have a leading member axis; for a single
    initial state (a 1-D input) that axis is absent.

    Attributes
    ----------
    t : array (K,)
        Sample times, s.
    state : array ([N,] K, 4)
        Physical state at the samples (layout of :mod:`twr.plants.model`); NaN after a member's end.
    torque : array ([N,] K)
        Torque applied from each sample on (after saturation), N m.
    lyapunov : array ([N,] K)
        The controller's Lyapunov value at the samples: V1 of eq. 12 for the LFB
        (dimensionless, normalised units), the cost-to-go z'Pz for the LQR (s: the cost
        integrand z'Qz + R T^2 is dimensionless); NaN where the controller has none.
    saturated : array ([N,] K) of bool
        Whether the torque limit was active at the sample.
    status : int or array (N,)
        :class:`SimStatus` code of each member.
    message : str or list of str
        Human-readable reason of each member's end, with the time.
    end_time : float or array (N,)
        Time of each member's last valid sample, s.
    meta : dict
        What produced it: controller, method, dt, speed reference, torque limit...
    step_metrics : dict or None
        Metrics accumulated by the engine at every integration step
        (:data:`twr.sim.stepmetrics.FIELDS`, each a float or an (N,) array); None for a
        trajectory that was not simulated here (:mod:`twr.analysis.metrics` then uses the samples).
    """

    t: np.ndarray
    state: np.ndarray
    torque: np.ndarray
    lyapunov: np.ndarray
    saturated: np.ndarray
    status: np.ndarray | int
    message: list[str] | str
    end_time: np.ndarray | float
    meta: dict = field(default_factory=dict)
    step_metrics: dict | None = None

    @property
    def batched(self) -> bool:
        """Whether this is a batch (a leading member axis)."""
        return self.state.ndim == 3

    def __len__(self) -> int:
        return self.state.shape[0] if self.batched else 1

    def __getitem__(self, i: int | slice) -> Trajectory:
        """One member of a batch as a single trajectory (a slice: a smaller batch)."""
        if not self.batched:
            raise TypeError("a single trajectory has no members to index")
        if isinstance(i, slice):
            return select(self, i)
        return Trajectory(
            t=self.t,
            state=self.state[i],
            torque=self.torque[i],
            lyapunov=self.lyapunov[i],
            saturated=self.saturated[i],
            status=int(self.status[i]),
            message=self.message[i],
            end_time=float(self.end_time[i]),
            meta=self.meta,
            step_metrics=_members(self.step_metrics, i),
        )

    def until_end(self) -> Trajectory:
        """This single trajectory without the NaN samples after its end (a fall, a singular
        control): the arrays stop at the last valid sample, ``end_time``."""
        if self.batched:
            raise TypeError("until_end is for a single trajectory; index the batch first")
        valid = np.flatnonzero(~np.isnan(self.state).all(axis=-1))
        k = int(valid[-1]) + 1 if valid.size else 1
        return Trajectory(
            t=self.t[:k],
            state=self.state[:k],
            torque=self.torque[:k],
            lyapunov=self.lyapunov[:k],
            saturated=self.saturated[:k],
            status=self.status,
            message=self.message,
            end_time=self.end_time,
            meta=self.meta,
            step_metrics=self.step_metrics,
        )

    # Named views of the state columns.
    @property
    def x(self):
        """Wheel travel, m."""
        return self.state[..., X]

    @property
    def xdot(self):
        """Wheel speed, m/s."""
        return self.state[..., XDOT]

    @property
    def theta(self):
        """Body pitch, rad."""
        return self.state[..., THETA]

    @property
    def thetadot(self):
        """Pitch rate, rad/s."""
        return self.state[..., THETADOT]

    def to_npz(self, path: str | Path) -> None:
        """Save every array and the metadata (as strings) in one ``.npz`` (numpy's rule: the
        suffix is added when missing), written to a temporary name and renamed."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        with atomic_path(path) as tmp:
            self._savez(tmp)

    def _savez(self, path: Path) -> None:
        np.savez_compressed(
            path,
            t=self.t,
            state=self.state,
            torque=self.torque,
            lyapunov=self.lyapunov,
            saturated=self.saturated,
            status=np.asarray(self.status),
            message=np.asarray(self.message),
            end_time=np.asarray(self.end_time),
            meta_keys=np.asarray(list(self.meta), dtype=str),
            meta_values=np.asarray([repr(v) for v in self.meta.values()], dtype=str),
            **{f"step_{k}": np.asarray(v) for k, v in (self.step_metrics or {}).items()},
        )

    def to_csv(self, path: str | Path) -> None:
        """Save the samples as CSV with units in the header (a ``member`` column for batches);
        a member's rows stop at its end (no NaN rows after a fall), and a value that does not
        exist (the torque at the sample where a run ends, the Lyapunov value of a law without
        one) is an empty cell."""
        header = [
            "t_s",
            "x_m",
            "xdot_m_s",
            "theta_rad",
            "thetadot_rad_s",
            "torque_Nm",
            "lyapunov",
            "saturated",
        ]
        members = [self] if not self.batched else [self[i] for i in range(len(self))]
        # row by row (no copy of the whole table), to a temporary name renamed at the end
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow((["member"] if self.batched else []) + header)
            for k, m in enumerate(members):
                for j in range(len(m.until_end().t)):
                    row = [
                        _cell(self.t[j]),
                        *(_cell(v) for v in m.state[j]),
                        _cell(m.torque[j]),
                        _cell(m.lyapunov[j]),
                        int(m.saturated[j]),
                    ]
                    writer.writerow(([k] if self.batched else []) + row)


def _cell(value) -> str:
    """A CSV cell: the float's shortest round-trip text, empty for NaN."""
    value = float(value)
    return "" if np.isnan(value) else repr(value)


def load_npz(path: str | Path) -> Trajectory:
    """Read a trajectory written by :meth:`Trajectory.to_npz` (metadata come back as strings)."""
    with open(path, "rb") as f, np.load(f) as data:  # the file is closed if it is no archive
        status = data["status"]
        message = data["message"]
        end_time = data["end_time"]
        single = status.ndim == 0
        return Trajectory(
            t=data["t"],
            state=data["state"],
            torque=data["torque"],
            lyapunov=data["lyapunov"],
            saturated=data["saturated"],
            status=int(status) if single else status,
            message=str(message) if single else [str(m) for m in message],
            end_time=float(end_time) if single else end_time,
            meta=dict(zip(data["meta_keys"].tolist(), data["meta_values"].tolist(), strict=True)),
            step_metrics={
                k[5:]: (float(data[k]) if single else data[k])
                for k in data.files
                if k.startswith("step_")
            }
            or None,
        )


def select(traj: Trajectory, members) -> Trajectory:
    """The members ``members`` (a slice, or an index array) of a batch, as a batch."""
    if not isinstance(members, slice):
        kind = np.asarray(real_values(members, "members")).dtype.kind
        if kind not in "iu":
            raise ValueError(f"members must be a slice or member indices; got {members!r}")
    idx = np.arange(len(traj))[members]
    return Trajectory(
        t=traj.t,
        state=traj.state[idx],
        torque=traj.torque[idx],
        lyapunov=traj.lyapunov[idx],
        saturated=traj.saturated[idx],
        status=np.asarray(traj.status)[idx],
        message=[traj.message[i] for i in idx],
        end_time=np.asarray(traj.end_time)[idx],
        meta=traj.meta,
        step_metrics=_members(traj.step_metrics, idx),
    )


def _members(step_metrics: dict | None, i):
    """The accumulated metrics of member(s) ``i`` (a float each for one member)."""
    if step_metrics is None:
        return None
    return {k: (float(v[i]) if np.ndim(i) == 0 else v[i]) for k, v in step_metrics.items()}
