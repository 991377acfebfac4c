"""Two (or more) controllers from the same start, side by side: one simulation each with the
same plant, start, horizon, limits and feedback path, their metrics
(:func:`twr.analysis.metrics.summary`) as one table and their traces in one figure
(:func:`twr.figures.plotting.plot_transient`)."""

from __future__ import annotations

from dataclasses import dataclass

from twr.analysis.metrics import summary
from twr.params import RobotParams
from twr.sim.simulate import Trajectory, simulate
from twr.util.serialise import value_text

__all__ = ["Compared", "compare", "metrics_table"]


@dataclass
class Compared:
    """One controller's run: its name, trajectory and metrics."""

    name: str
    trajectory: Trajectory
    metrics: dict


def compare(params: RobotParams, controllers, initial_state, **run) -> list[Compared]:
    """Simulate each controller from ``initial_state`` (m, m/s, rad, rad/s) on ``params``
    with the same keyword arguments of :func:`twr.simulate` (t_final, dt, speed_ref,
    torque_limit, control_period, sensor, ...)."""
    controllers = list(controllers)
    if len(controllers) < 2:
        raise ValueError(f"compare needs at least 2 controllers; got {len(controllers)}")
    out = []
    for ctrl in controllers:
        traj = simulate(params=params, controller=ctrl, initial_state=initial_state, **run)
        out.append(Compared(ctrl.name, traj, summary(traj)))
    return out


def metrics_table(results: list[Compared], labels: dict[str, str]) -> str:
    """A plain-text table: one row per metric (``labels``: key -> label with unit), one
    column per controller; a missing value reads "not settled" (a settling time) or "none"."""
    names = [r.name for r in results]
    width = max(len(v) for v in labels.values())
    cols = [max(12, len(n)) for n in names]
    lines = [f"{'':<{width}}  " + "  ".join(f"{n:>{c}}" for n, c in zip(names, cols, strict=True))]
    lines.append(f"{'status':<{width}}  " + "  ".join(
        f"{r.metrics['status']:>{c}}" for r, c in zip(results, cols, strict=True)
    ))  # fmt: skip
    for key, label in labels.items():
        cells = []
        for r, c in zip(results, cols, strict=True):
            text = value_text(r.metrics[key], key=key)  # a missing value: none, not settled
            cells.append(f"{text:>{c}}")
        lines.append(f"{label:<{width}}  " + "  ".join(cells))
    return "\n".join(lines)
