"""``twr bench``: parse, run a benchmark of :mod:`twr.bench`, print (JSON or a report)."""

from __future__ import annotations

from twr.bench import ENGINES, ToolMissing, bench_all, roa_states, run_roa
from twr.bench.ecosystem import ecosystem_section
from twr.cli.common import CliError, number, output_file, print_json
from twr.util.serialise import write_atomic

__all__ = ["register", "roa_states", "run_roa", "ENGINES"]


def register(sub) -> None:
    """Add the ``bench`` command (``roa``, ``all``) to the subparsers ``sub``."""
    p = sub.add_parser(
        "bench",
        help="benchmarks of the engines and laws",
        description="Time the region-of-attraction workload (10 s at 1 ms "
        "per state) through an engine, or run every benchmark.",
    )
    which = p.add_subparsers(dest="bench", metavar="WHAT")
    which.required = True
    roa = which.add_parser("roa", help="the region-of-attraction workload through one engine")
    roa.add_argument("--engine", choices=ENGINES, default="c")
    roa.add_argument(
        "--threads", type=number(1, 64, low_open=False, high_open=False, integer=True), default=1
    )
    roa.add_argument(
        "--n",
        type=number(1, 1e7, low_open=False, integer=True),
        default=1000,
        help="number of initial states (default 1000)",
    )
    roa.add_argument("--json", action="store_true", help="print JSON")
    roa.set_defaults(run=run)
    every = which.add_parser("all", help="every benchmark, as a Markdown report")
    every.add_argument("--out", metavar="FILE.md", default=None)
    every.add_argument("--quick", action="store_true", help="a tenth of the sizes")
    every.set_defaults(run=run)


def run(args) -> int:
    """Run one engine on the workload (``roa``) or every benchmark (``all``) and print."""
    out = getattr(args, "out", None)
    if out is not None:  # a bad path is refused before the benchmarks run
        out = output_file(out)
    if args.bench == "roa":
        result = run_roa(args.engine, args.n, args.threads)
        if args.json:
            print_json(result)
        else:
            print(
                f"{result['engine']} ({result['threads']} thread(s)): "
                f"{result['state_steps_per_s']:.4g} state-steps/s over "
                f"{result['n_trajectories']} trajectories, converged "
                f"{result['converged_fraction']:.3f}"
            )
        return 0
    try:
        report = bench_all(quick=args.quick)
    except ToolMissing as exc:
        raise CliError(str(exc)) from None
    report = report.rstrip("\n") + "\n\n" + ecosystem_section(quick=args.quick)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, report)
        print(f"wrote {out}")
    print(report)
    return 0
