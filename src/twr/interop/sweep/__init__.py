"""Parameter sweeps that outgrow one machine: a TOML grid of scenarios cut into chunks, each
chunk C-engine batches run as a Dask task, one Parquet file per finished chunk, resumable and
exactly-once (:mod:`twr.interop.sweep.store`).

>>> from twr.interop.sweep import run_sweep
>>> run_sweep("robustness.toml", "runs/robust", scheduler="processes", workers=2)
"""

from twr.interop.sweep.compute import COLUMNS, run_chunk, run_rows
from twr.interop.sweep.plot import summary_figure
from twr.interop.sweep.run import SweepRun, run_sweep
from twr.interop.sweep.spec import SweepSpec, load_spec, parse_spec
from twr.interop.sweep.store import SweepStore

__all__ = [
    "COLUMNS",
    "SweepRun",
    "SweepSpec",
    "SweepStore",
    "load_spec",
    "parse_spec",
    "run_chunk",
    "run_rows",
    "run_sweep",
    "summary_figure",
]
