"""The summary figure of a sweep: for each swept axis, the fraction of rows that converge
(and, for the LFB law, that are certified) against the axis value, averaged over the rest."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from twr.analysis.region import Outcome
from twr.interop.sweep.spec import AXIS_UNITS, SweepSpec

__all__ = ["summary_figure", "marginals"]


def marginals(spec: SweepSpec, rows: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    """Per swept axis: its values and the converged and certified fractions at each."""
    out = {}
    converged = rows["outcome"] == Outcome.CONVERGED
    for name, values in spec.axes.items():
        column = rows[name]
        fractions = [
            (converged[column == v].mean(), rows["certified"][column == v].mean()) for v in values
        ]
        conv, cert = (np.array(f, dtype=float) for f in zip(*fractions, strict=True))
        out[name] = {"values": np.asarray(values), "converged": conv, "certified": cert}
    return out


def summary_figure(spec: SweepSpec, rows: dict[str, np.ndarray]) -> Figure:
    """One panel per swept axis (converged and certified fractions); returns the Figure."""
    data = marginals(spec, rows)
    n = max(len(data), 1)
    fig = Figure(figsize=(3.2 * n, 3.0), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, (name, d) in zip(axes, data.items(), strict=False):
        ax.plot(d["values"], d["converged"], "o-", label="converged")
        if spec.controller == "lfb":
            ax.plot(d["values"], d["certified"], "s--", label="certified (Ω1)")
        ax.set_xlabel(f"{name} ({AXIS_UNITS[name]})")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction of rows")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"sweep: {spec.n_rows} rows, {spec.controller.upper()}, {spec.t_final:g} s")
    return fig
