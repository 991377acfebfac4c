"""``twr web``: serve the interactive balancing-robot page on 127.0.0.1 (the server is
:mod:`twr.util.webserver`)."""

from __future__ import annotations

import sys
from pathlib import Path

from twr.cli.common import CliError, number
from twr.util.webserver import REQUIRED, default_dist, make_server


def register(sub) -> None:
    """Add the ``web`` command to the subparsers ``sub``."""
    p = sub.add_parser(
        "web",
        help="serve the interactive page on 127.0.0.1",
        description="Serve the interactive balancing-robot page (LFB and LQR "
        "side by side, live certified region) on 127.0.0.1.",
    )
    p.add_argument(
        "--port",
        type=number(0, 65535, unit="", low_open=False, high_open=False, integer=True),
        default=8000,
        metavar="N",
        help="TCP port (default 8000; 0 picks a free one)",
    )
    p.add_argument(
        "--dir",
        default=None,
        metavar="DIR",
        help="directory of the built page (default: the installed page, or web/dist of "
        "a source checkout)",
    )
    p.add_argument(
        "--report",
        default=None,
        metavar="FOLDER",
        help="also serve a report folder written by `twr reproduce` at /report/, so that its "
        "links open this page on this port",
    )
    p.add_argument("--verbose", action="store_true", help="log every request on stderr")
    p.set_defaults(run=run)


def run(args) -> int:
    """Serve the built page until interrupted; returns the exit code."""
    report = None
    if args.report is not None:
        report = Path(args.report)
        if not (report / "report.html").is_file():
            raise CliError(
                f"--report {args.report}: no report.html there (write one with "
                "`twr reproduce --out FOLDER`)"
            )
    root = Path(args.dir) if args.dir else default_dist()
    missing = [name for name in REQUIRED if not (root / name).is_file()]
    if missing:
        if args.dir is not None:
            hint = "point --dir at a built page"
        elif (root.parent / "Makefile").is_file():  # web/dist of a source checkout
            hint = "build it with `make web` in the source tree"
        else:
            hint = "this installation lacks its page: pip install --force-reinstall twr"
        raise CliError(f"no page in {root} (it lacks {', '.join(missing)}): {hint}")
    try:
        server = make_server(root, args.port, verbose=args.verbose)
    except OSError as exc:
        raise CliError(f"cannot listen on 127.0.0.1:{args.port}: {exc.strerror}") from None
    server.report_dir = None if report is None else str(report.resolve())
    port = server.server_address[1]
    print(f"twr web: serving {root} at http://127.0.0.1:{port}/ (Ctrl-C stops)", flush=True)
    if report is not None:
        print(f"twr web: report at http://127.0.0.1:{port}/report/report.html", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        print("twr web: stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0
