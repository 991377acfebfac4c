"""``twr sweep SPEC.toml --out DIR``: a grid of scenarios on Dask, one Parquet file per chunk,
resumable (the library is :mod:`twr.interop.sweep`)."""

from __future__ import annotations

from pathlib import Path

from twr.cli.common import CliError, add_dask_options, output_folder, print_json


def register(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a grid of scenarios on Dask (resumable, Parquet)",
        description="Run the grid of SPEC.toml (robot parameters x gains x starts x limits) "
        "as chunks of C-engine batches on Dask; each finished chunk is one Parquet file "
        "under DIR/chunks, with the spec and code version beside it. Running the same "
        "command again computes only the missing chunks. Writes DIR/summary.png.",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep specification")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    add_dask_options(
        p,
        "processes",
        "a local cluster of processes (default) or threads, or a scheduler address tcp://host:port",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    args.out = output_folder(args.out)
    try:
        from twr.interop.sweep import load_spec, run_sweep, summary_figure
        from twr.interop.sweep.plot import marginals
        from twr.interop.sweep.store import read_rows
    except ImportError as exc:
        raise CliError(
            f"twr sweep needs Dask and pyarrow ({exc}): pip install 'twr[sweep]'"
        ) from None

    from twr.figures.plotting import figure_png
    from twr.util.outputs import check_output_folder, locked
    from twr.util.serialise import write_atomic

    spec = load_spec(args.spec)
    # its own folder (a previous sweep's has its manifest), no symlink inside, one run at a time
    check_output_folder(args.out, "sweep", owned_if="manifest.json")
    with locked(args.out):
        result = run_sweep(
            spec,
            args.out,
            scheduler=args.scheduler,
            workers=int(args.workers),
            progress=not args.no_progress,
        )
        rows = read_rows(args.out)
        figure = Path(args.out) / "summary.png"
        write_atomic(figure, figure_png(summary_figure(spec, rows), dpi=110))
    out = {
        "out": str(args.out),
        "rows": int(len(rows["row"])),
        "chunks": result.n_chunks,
        "computed_chunks": result.computed,
        "reused_chunks": result.reused,
        "seconds": result.seconds,
        "summary_figure": str(figure),
        "marginals": marginals(spec, rows),
    }
    if args.json:
        print_json(out)
        return 0
    print(
        f"{out['rows']} rows in {result.n_chunks} chunks ({result.computed} computed now, "
        f"{result.reused} already done) in {result.seconds:.1f} s"
    )
    print(f"results: {Path(args.out) / 'chunks'} (Parquet), figure: {figure}")
    return 0
