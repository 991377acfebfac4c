"""``twr web``: serve the interactive balancing-robot page (built by ``make web``) on
127.0.0.1 with the standard library's HTTP server."""

from __future__ import annotations

import functools
import http.server
import os
import sys
from pathlib import Path

from .common import CliError, number

#: Files that make a built page (web/Makefile's ``build`` target writes them).
REQUIRED = ("index.html", "twr.wasm", "js/app.js")


def default_dist() -> Path:
    """Where the built page is: ``$TWR_WEB_DIR``, else ``web/dist`` of the source tree this
    package is installed from (an editable install)."""
    env = os.environ.get("TWR_WEB_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / "web" / "dist"


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Static files with the MIME types a module page and WebAssembly need."""

    extensions_map = {
        **http.server.SimpleHTTPRequestHandler.extensions_map,
        ".wasm": "application/wasm",
        ".js": "text/javascript",
        ".css": "text/css",
        ".html": "text/html",
        ".png": "image/png",
    }

    def end_headers(self) -> None:
        """Ask browsers to revalidate, so a rebuilt page is picked up on reload."""
        self.send_header("Cache-Control", "no-cache")
        super().end_headers()

    def log_message(self, format: str, *args) -> None:  # noqa: A002 (http.server API)
        """Log requests only with --verbose."""
        if getattr(self.server, "verbose", False):
            super().log_message(format, *args)


def register(sub) -> None:
    """Add the ``web`` command to the subparsers ``sub``."""
    p = sub.add_parser(
        "web",
        help="serve the interactive page on 127.0.0.1",
        description="Serve the interactive balancing-robot page (LFB and LQR "
        "side by side, live certified region) on 127.0.0.1. Build it first "
        "with `make web`.",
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
        help="directory of the built page (default: web/dist of this source tree)",
    )
    p.add_argument("--verbose", action="store_true", help="log every request on stderr")
    p.set_defaults(run=run)


def run(args) -> int:
    """Serve the built page until interrupted; returns the exit code."""
    root = Path(args.dir) if args.dir else default_dist()
    missing = [name for name in REQUIRED if not (root / name).is_file()]
    if missing:
        raise CliError(f"the page is not built ({root} lacks {', '.join(missing)}): run `make web`")
    handler = functools.partial(_Handler, directory=str(root))
    try:
        server = http.server.ThreadingHTTPServer(("127.0.0.1", args.port), handler)
    except OSError as exc:
        raise CliError(f"cannot listen on 127.0.0.1:{args.port}: {exc.strerror}") from None
    server.verbose = args.verbose
    port = server.server_address[1]
    print(f"twr web: serving {root} at http://127.0.0.1:{port}/ (Ctrl-C stops)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        print("twr web: stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0
