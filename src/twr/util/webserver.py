"""The local web server of ``twr web``: the interactive page (the one a wheel ships, or in a
source checkout the one ``make web`` builds) and a report folder, on 127.0.0.1 only, with the
standard library's HTTP server, hardened for a browser on the same machine."""

from __future__ import annotations

import functools
import http.server
import os
import urllib.parse
from http import HTTPStatus
from pathlib import Path

__all__ = [
    "REQUIRED",
    "default_dist",
    "host_allowed",
    "make_server",
    "LOOPBACK_HOSTS",
    "REQUEST_TIMEOUT_S",
    "CONTENT_SECURITY_POLICY",
]

#: Files that make a built page (web/Makefile's ``build`` target writes them).
REQUIRED = ("index.html", "twr.wasm", "js/app.js")


def _is_page(folder: Path) -> bool:
    """Whether ``folder`` holds every file of a built page."""
    return all((folder / name).is_file() for name in REQUIRED)


def default_dist(package: Path | None = None) -> Path:
    """Where the page is: ``$TWR_WEB_DIR``; else ``web/dist`` of the source tree this package
    is installed from (an editable install, after ``make web``); else the page a wheel ships
    under ``twr/_shipped/web``. ``package`` is the folder of the twr package (default: this
    one)."""
    env = os.environ.get("TWR_WEB_DIR")
    if env:
        return Path(env)
    package = package or Path(__file__).resolve().parents[1]  # the twr package
    candidates = (package.parents[1] / "web" / "dist", package / "_shipped" / "web")
    return next((c for c in candidates if _is_page(c)), candidates[0])


#: Host names a request may carry (with any port): loopback only, so that a page of another
#: site that rebinds its DNS name to 127.0.0.1 cannot read the served files.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")

#: Seconds a connection may stay silent before the server drops it (a stalled or idle client
#: must not hold a thread forever).
REQUEST_TIMEOUT_S = 10.0

#: What the page may load: its own files, WebAssembly compiled from fetched bytes, data: icons;
#: nothing from the network, no plugins, no framing.
CONTENT_SECURITY_POLICY = (
    "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; style-src 'self'; "
    "img-src 'self' data:; connect-src 'self'; object-src 'none'; base-uri 'none'; "
    "form-action 'self'; frame-ancestors 'none'"
)


def host_allowed(host: str | None) -> bool:
    """Whether a Host header names the loopback interface (any port, or none)."""
    if not host:
        return False
    name = host.strip().lower()
    if name.startswith("["):
        name = name[: name.find("]") + 1] if "]" in name else name
    else:
        name = name.split(":", 1)[0]
    return name in LOOPBACK_HOSTS


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Static files of one folder with the MIME types a module page and WebAssembly need;
    no directory listings, nothing outside the folder (symlinks included), loopback Host
    names only, and a timeout on silent connections."""

    timeout = REQUEST_TIMEOUT_S

    extensions_map = {
        **http.server.SimpleHTTPRequestHandler.extensions_map,
        ".wasm": "application/wasm",
        ".js": "text/javascript",
        ".css": "text/css",
        ".html": "text/html",
        ".png": "image/png",
    }

    def _folder(self, path: str) -> tuple[str, str]:
        """The served folder of a request path and the path inside it: ``/report/...`` is
        the report folder given with ``--report``, everything else the page's folder."""
        report = getattr(self.server, "report_dir", None)
        if report is not None and (path == "/report" or path.startswith("/report/")):
            return report, path[len("/report") :] or "/"
        return self.directory, path

    def translate_path(self, path: str) -> str:
        """The file of ``path`` inside the folder :meth:`_folder` picks."""
        folder, inner = self._folder(path)
        page, self.directory = self.directory, folder
        try:
            return super().translate_path(inner)
        finally:
            self.directory = page

    def setup(self) -> None:
        """Apply the current :data:`REQUEST_TIMEOUT_S` to the connection."""
        self.timeout = REQUEST_TIMEOUT_S
        super().setup()

    def send_head(self):
        """Refuse what must not be served (400 / 403 / 404), then serve as the base class."""
        path = urllib.parse.unquote(urllib.parse.urlsplit(self.path).path)
        if "\0" in path or "\0" in self.path:
            self.send_error(HTTPStatus.BAD_REQUEST, "NUL in the request path")
            return None
        if not host_allowed(self.headers.get("Host")):
            self.send_error(HTTPStatus.FORBIDDEN, "Host must be a loopback name")
            return None
        root = os.path.realpath(self._folder(urllib.parse.urlsplit(self.path).path)[0])
        target = os.path.realpath(self.translate_path(self.path))
        if os.path.commonpath([root, target]) != root:
            self.send_error(HTTPStatus.NOT_FOUND, "File not found")
            return None
        if not (os.path.isdir(target) or os.path.isfile(target)):
            # a FIFO, socket or device: opening a FIFO blocks this thread until a writer comes
            self.send_error(HTTPStatus.NOT_FOUND, "File not found")
            return None
        if os.path.isdir(target):  # its index.html, if any, must be a regular file too
            index = os.path.join(target, "index.html")
            if os.path.lexists(index) and not os.path.isfile(index):
                self.send_error(HTTPStatus.NOT_FOUND, "File not found")
                return None
        return super().send_head()

    def list_directory(self, path):
        """No directory listings: a folder without index.html is not found."""
        self.send_error(HTTPStatus.NOT_FOUND, "File not found")
        return None

    def end_headers(self) -> None:
        """Ask browsers to revalidate (a rebuilt page is picked up on reload), not to guess
        content types, and to load nothing the page does not need."""
        self.send_header("Cache-Control", "no-cache")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", CONTENT_SECURITY_POLICY)
        super().end_headers()

    def log_message(self, format: str, *args) -> None:  # noqa: A002 (http.server API)
        """Log requests only with --verbose."""
        if getattr(self.server, "verbose", False):
            super().log_message(format, *args)


def make_server(root: Path, port: int, *, verbose: bool = False) -> http.server.HTTPServer:
    """A threading HTTP server for the folder ``root`` on 127.0.0.1:``port`` (0: a free port).
    Raises OSError when the port cannot be bound."""
    handler = functools.partial(_Handler, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
    server.daemon_threads = True
    server.verbose = verbose
    server.report_dir = None
    return server
