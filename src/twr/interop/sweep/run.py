"""Run a sweep on Dask: each unfinished chunk a task, each finished chunk stored as it
arrives (:class:`~twr.interop.sweep.store.SweepStore`), a progress bar of chunks and rows.

``scheduler`` is ``"processes"`` (a ``distributed.LocalCluster`` of worker processes, the
default), ``"threads"`` (a LocalCluster of threads in this process; the C engine releases the
GIL) or the address of a running scheduler (``tcp://host:port``). The client stores the
chunks, so workers need no shared file system.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

from distributed import Client, LocalCluster, as_completed

from twr.experiments import code_version
from twr.interop.sweep.compute import run_chunk
from twr.interop.sweep.spec import SweepSpec, load_spec
from twr.interop.sweep.store import SweepStore
from twr.report import Progress

__all__ = ["SCHEDULERS", "SweepRun", "run_sweep", "open_client", "check_scheduler"]

#: Named schedulers; anything else must be an address ``tcp://host:port``.
SCHEDULERS = ("processes", "threads")


@dataclass
class SweepRun:
    """What a run did: chunks computed now and found already done, rows, seconds, where."""

    out: Path
    n_chunks: int
    computed: int
    reused: int
    n_rows: int
    seconds: float


#: Where a local cluster's scheduler serves HTTP: a free port on loopback. With no address
#: (None) distributed still binds its HTTP server to port 8787 and warns when another cluster
#: has it; two sweeps (or two test runs) at once must not collide.
FREE_LOOPBACK_PORT = "127.0.0.1:0"


def check_scheduler(scheduler: str, workers: int) -> None:
    """Raise a one-line ``ValueError`` unless ``scheduler`` and ``workers`` are usable."""
    if isinstance(workers, bool) or not (isinstance(workers, int) and 1 <= workers <= 256):
        raise ValueError(f"workers must be an integer in [1, 256]; got {workers!r}")
    if scheduler not in SCHEDULERS and "://" not in str(scheduler):
        raise ValueError(
            f"--scheduler must be one of {list(SCHEDULERS)} or an address tcp://host:port; "
            f"got {scheduler!r}"
        )


def open_client(scheduler: str, workers: int) -> tuple[Client, LocalCluster | None]:
    """A Dask client for ``scheduler`` (see the module) with ``workers`` local workers."""
    check_scheduler(scheduler, workers)
    quiet = dict(dashboard_address=FREE_LOOPBACK_PORT, silence_logs=logging.ERROR)
    if scheduler == "processes":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, **quiet)
    elif scheduler == "threads":
        cluster = LocalCluster(n_workers=1, threads_per_worker=workers, processes=False, **quiet)
    else:
        try:
            return Client(scheduler, timeout=10), None
        except OSError as exc:
            raise ValueError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    return Client(cluster), cluster


def run_sweep(
    spec: SweepSpec | str | Path,
    out: str | Path,
    *,
    scheduler: str = "processes",
    workers: int = 2,
    progress: bool = True,
    client: Client | None = None,
) -> SweepRun:
    """Compute every chunk of ``spec`` not yet stored under ``out``; resumable at any point.

    ``client`` reuses a running Dask client instead of opening one for ``scheduler``.
    """
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    if client is None:
        check_scheduler(scheduler, workers)
    start = time.perf_counter()
    store = SweepStore(out, spec, code_version())
    pending = sorted(set(range(spec.n_chunks)) - store.done())
    reused = spec.n_chunks - len(pending)
    own = client is None and bool(pending)
    cluster = None
    if own:
        client, cluster = open_client(scheduler, workers)
    bar = Progress(spec.n_chunks, enabled=progress)
    bar.done = reused
    rows_done = spec.n_rows - sum(len(spec.chunk_rows(k)) for k in pending)
    bar.note(f"{rows_done}/{spec.n_rows} rows")
    if pending:
        try:
            digest = spec.digest()
            futures = [
                client.submit(run_chunk, spec, k, key=f"twr-sweep-{digest}-{k}") for k in pending
            ]
            chunk_of = {f.key: k for f, k in zip(futures, pending, strict=True)}
            for future in as_completed(futures):
                k = chunk_of[future.key]
                store.write(k, future.result())
                rows_done += len(spec.chunk_rows(k))
                bar.update(f"{rows_done}/{spec.n_rows} rows")
                future.release()
        finally:
            bar.close()
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
    else:
        bar.close()
    return SweepRun(
        out=Path(out),
        n_chunks=spec.n_chunks,
        computed=len(pending),
        reused=reused,
        n_rows=spec.n_rows,
        seconds=time.perf_counter() - start,
    )
