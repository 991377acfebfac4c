"""``twr reproduce``: run every experiment of the paper and write the report."""

from __future__ import annotations

import time


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce every experiment and write the report",
        description="Run every experiment of the paper (or reuse the results "
        "cached under OUT/cache for the same inputs) and write OUT/report.html "
        "(self-contained), OUT/report.md, OUT/metrics.json and OUT/figures/.",
    )
    p.add_argument(
        "--out", metavar="DIR", default="results", help="output directory (default results)"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="shrink grids and horizons (CI runs every experiment end to end)",
    )
    p.add_argument("--no-cache", action="store_true", help="recompute every experiment")
    p.add_argument(
        "--only",
        metavar="NAME",
        action="append",
        default=None,
        help="run only this experiment, by id or name (repeatable), e.g. --only E1 or --only "
        "model-mismatch",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=run)


def run(args) -> int:
    from twr.cli.common import CliError, output_folder
    from twr.experiments import ORDER, experiment_id
    from twr.report import reproduce

    out = output_folder(args.out)
    names = ORDER
    if args.only:
        try:
            chosen = {experiment_id(n) for n in args.only}
        except ValueError as exc:
            raise CliError(f"--only: {exc}") from None
        names = tuple(n for n in ORDER if n in chosen)  # in report order
    start = time.perf_counter()
    doc = reproduce(
        out,
        quick=args.quick,
        use_cache=not args.no_cache,
        names=names,
        progress=not args.no_progress,
    )
    total = time.perf_counter() - start
    counts = {}
    for c in doc["claims"]:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    summary = ", ".join(f"{v} {k}" for k, v in counts.items())
    print(
        f"wrote {args.out}/report.html, report.md, metrics.json in {total:.1f} s; "
        f"{len(doc['claims'])} claims: {summary}"
    )
    for name, err in doc["errors"].items():
        print(f"experiment {name} failed: {err}")
    return 1 if doc["errors"] else 0
