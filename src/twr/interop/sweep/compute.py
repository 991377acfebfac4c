"""One chunk of a sweep: its rows grouped by design, each group one C-engine batch
(``twr.sim.c.binding.rollout_final``), and the result as named columns.

Columns of a chunk (one entry per row):

=================  =====  ==========================================================
row                -      global row index in the sweep (its identity: exactly once)
<axis>             unit   every axis of :mod:`twr.interop.sweep.spec` (swept or its default)
status             -      :class:`twr.SimStatus` code at the end
end_time_s         s      time of the end (t_final when completed)
x_f ... thetadot_f SI     final state (m, m/s, rad, rad/s)
outcome            -      :class:`twr.analysis.region.Outcome` code (converged, in transit, failed)
certified          -      start in the controller's Omega_1 (LFB; False for the LQR)
=================  =====  ==========================================================
"""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.region import classify
from twr.controllers import LFBController, LQRController
from twr.controllers.lfb_reaction import LFBReactionController
from twr.design import lfb_gains, lfb_law
from twr.interop.sweep.spec import _ROBOT_FIELDS, DESIGN_AXES, START_AXES, SweepSpec
from twr.params import RobotParams, real_values
from twr.plants.model import STATE_NAMES, THETA, THETADOT, XDOT
from twr.sim.c import binding as cengine
from twr.sim.simulate import Trajectory

__all__ = ["COLUMNS", "run_chunk", "run_rows"]

#: Column names of a chunk, in order.
COLUMNS = (
    "row",
    *DESIGN_AXES,
    *START_AXES,
    "status",
    "end_time_s",
    *(f"{n}_f" for n in STATE_NAMES),
    "outcome",
    "certified",
)


#: Controllers built so far in this process, by (spec digest, design): the paper's gains
#: take a scalar optimisation, and a worker runs many chunks of the same designs.
_CONTROLLERS: dict[tuple, tuple] = {}


def _controller(spec: SweepSpec, design: tuple[float, ...]):
    key = (spec.digest(), design)
    if key not in _CONTROLLERS:
        if len(_CONTROLLERS) > 256:
            _CONTROLLERS.clear()
        _CONTROLLERS[key] = _build_controller(spec, design)
    return _CONTROLLERS[key]


def _build_controller(spec: SweepSpec, design: tuple[float, ...]):
    values = dict(zip(DESIGN_AXES, design, strict=True))
    plant = RobotParams(**{k: values[k] for k in _ROBOT_FIELDS})
    model = spec.base if spec.design == "nominal" else plant
    if spec.controller == "lqr":
        return plant, LQRController.lqr(model, q=spec.lqr_q, r=spec.lqr_r, plant=spec.plant)
    tt = math.radians(values["theta_tilde_deg"])
    law = lfb_law(spec.plant)  # the law derived for the plant (the spec checked its preset)
    return plant, law.controller(model, lfb_gains(model, spec.gains, tt, spec.plant))


def run_rows(spec: SweepSpec, rows: np.ndarray, threads: int = 1) -> dict[str, np.ndarray]:
    """Simulate the given rows of the sweep; returns :data:`COLUMNS` as arrays."""
    rows = np.asarray(real_values(rows, "rows"))
    if rows.dtype.kind not in "iu" or rows.ndim != 1 or np.any((rows < 0) | (rows >= spec.n_rows)):
        raise ValueError(f"rows must be 1-D row indices in [0, {spec.n_rows}); got {rows!r}")
    rows = rows.astype(np.int64)
    values = spec.values(rows)
    n = len(rows)
    x0 = np.zeros((n, 4))
    x0[:, XDOT] = values["speed0_m_s"]
    x0[:, THETA] = np.radians(values["pitch0_deg"])
    x0[:, THETADOT] = np.radians(values["pitch_rate0_deg_s"])
    status = np.zeros(n, dtype=np.int8)
    end_time = np.zeros(n)
    final = np.zeros((n, 4))
    outcome = np.zeros(n, dtype=np.int8)
    certified = np.zeros(n, dtype=bool)
    designs = np.stack([values[a] for a in DESIGN_AXES], axis=1)
    unique, group = np.unique(designs, axis=0, return_inverse=True)
    for g, design in enumerate(unique):
        members = np.flatnonzero(group.ravel() == g)
        plant, ctrl = _controller(spec, tuple(float(v) for v in design))
        ref = float(design[DESIGN_AXES.index("speed_ref_m_s")])
        limit = float(design[DESIGN_AXES.index("torque_limit_Nm")]) or None
        s, e, f = cengine.rollout_final(
            x0[members],
            params=plant,
            controller=ctrl,
            t_final=spec.t_final,
            dt=spec.dt,
            speed_ref=ref,
            torque_limit=limit,
            threads=threads,
            plant=spec.plant,
        )
        status[members], end_time[members], final[members] = s, e, f
        # the final state as a one-sample trajectory: region.classify's convergence ball
        last = Trajectory(
            t=np.array([spec.t_final]),
            state=f[:, None, :],
            torque=np.zeros((len(members), 1)),
            lyapunov=np.zeros((len(members), 1)),
            saturated=np.zeros((len(members), 1), dtype=bool),
            status=s,
            message=[""] * len(members),
            end_time=e,
            meta={"speed_ref": ref},
        )
        outcome[members] = classify(last)
        if isinstance(ctrl, LFBController | LFBReactionController):
            certified[members] = ctrl.in_region(x0[members], ref)
    out = {"row": rows, **values, "status": status, "end_time_s": end_time}
    for i, name in enumerate(STATE_NAMES):
        out[f"{name}_f"] = final[:, i]
    out["outcome"] = outcome
    out["certified"] = certified
    return {k: out[k] for k in COLUMNS}


def run_chunk(spec: SweepSpec, k: int) -> dict[str, np.ndarray]:
    """Simulate chunk ``k`` of the sweep (the task a Dask worker runs)."""
    return run_rows(spec, spec.chunk_rows(k))
