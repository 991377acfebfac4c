"""``twr web``: refuses an unbuilt page with a one-line hint, and serves a built one on
127.0.0.1 with the MIME types a module page with WebAssembly needs."""

import os
import socket
import threading
import time
import urllib.request

import pytest

from twr.cli import main
from twr.util import webserver as web_cmd


def test_unbuilt_page_is_a_one_line_error(tmp_path, capsys):
    assert main(["web", "--dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert str(tmp_path) in err and "index.html" in err and "--dir" in err


def _page(folder):
    for name in web_cmd.REQUIRED:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(b"page")
    return folder


def test_the_page_is_found_without_make(tmp_path, monkeypatch):
    """An installed package serves the page it ships; in a checkout a built web/dist wins (the
    developer's fresh build); $TWR_WEB_DIR wins over both."""
    monkeypatch.delenv("TWR_WEB_DIR", raising=False)
    package = tmp_path / "src" / "twr"
    shipped = _page(package / "_shipped" / "web")
    assert web_cmd.default_dist(package) == shipped
    built = _page(tmp_path / "web" / "dist")
    assert web_cmd.default_dist(package) == built
    monkeypatch.setenv("TWR_WEB_DIR", str(tmp_path / "elsewhere"))
    assert web_cmd.default_dist(package) == tmp_path / "elsewhere"


def test_report_folder_is_served_beside_the_page(tmp_path, monkeypatch, capsys):
    """`twr web --report DIR` serves DIR at /report/, so the report's root-relative links open
    the page on the same port, whatever it is."""
    page, report = _page(tmp_path / "page"), tmp_path / "report"
    report.mkdir()
    (report / "report.html").write_text('<a href="/?pitch0=30">link</a>')
    port = _serve(monkeypatch, ["--dir", str(page), "--report", str(report)])
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/report/report.html", timeout=5) as r:
            assert b'href="/?pitch0=30"' in r.read()
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/index.html", timeout=5) as r:
            assert r.read() == b"page"
    finally:
        _SERVERS[-1].shutdown()
    assert f"http://127.0.0.1:{port}/report/report.html" in capsys.readouterr().out


def test_report_folder_without_a_report_is_refused(tmp_path, capsys):
    assert main(["web", "--report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--report" in err and "report.html" in err and "\n" not in err


_SERVERS: list = []


def _serve(monkeypatch, args) -> int:
    """Start `twr web --port 0 ARGS` in a thread; the port it listens on."""
    real = web_cmd.http.server.ThreadingHTTPServer

    class Recording(real):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            _SERVERS.append(self)

    monkeypatch.setattr(web_cmd.http.server, "ThreadingHTTPServer", Recording)
    before = len(_SERVERS)
    threading.Thread(target=main, args=(["web", "--port", "0", *args],), daemon=True).start()
    for _ in range(500):
        if len(_SERVERS) > before:
            return _SERVERS[-1].server_address[1]
        time.sleep(0.01)
    raise AssertionError("twr web did not start")


def test_port_out_of_range_is_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["web", "--port", "70000"])
    assert exc.value.code == 2
    assert "--port" in capsys.readouterr().err


def test_serves_the_built_page_on_loopback(tmp_path, monkeypatch, capsys):
    for name in web_cmd.REQUIRED:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(b"\0asm" if name.endswith(".wasm") else b"ok")
    servers = []
    real = web_cmd.http.server.ThreadingHTTPServer

    class Recording(real):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            servers.append(self)

    monkeypatch.setattr(web_cmd.http.server, "ThreadingHTTPServer", Recording)
    thread = threading.Thread(target=main, args=(["web", "--port", "0", "--dir", str(tmp_path)],))
    thread.start()
    try:
        for _ in range(200):
            if servers:
                break
            time.sleep(0.01)
        host, port = servers[0].server_address
        assert host == "127.0.0.1"
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/twr.wasm", timeout=5) as resp:
            assert resp.headers["Content-Type"] == "application/wasm"
            assert resp.read() == b"\0asm"
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/js/app.js", timeout=5) as resp:
            assert resp.headers["Content-Type"] == "text/javascript"
    finally:
        servers[0].shutdown()
        thread.join(timeout=5)
    assert f"http://127.0.0.1:{port}/" in capsys.readouterr().out


# --- hardening: what the server refuses ---------------------------------------------------


@pytest.fixture
def served(tmp_path):
    """A built-looking page in tmp_path/dist served on a free port; yields (dist, port)."""
    dist = tmp_path / "dist"
    (dist / "js").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>t</title>")
    (dist / "twr.wasm").write_bytes(b"\0asm")
    (dist / "js" / "app.js").write_text("export {};")
    (dist / "empty").mkdir()
    (tmp_path / "secret.txt").write_text("outside")
    server = web_cmd.make_server(dist, 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield dist, server.server_address[1]
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def raw_request(port, target, host="127.0.0.1"):
    """Send one GET with the exact request target and Host (None: no Host header); return
    (status code, headers dict lower-cased, body)."""
    lines = [f"GET {target} HTTP/1.1"]
    if host is not None:
        lines.append(f"Host: {host}")
    lines += ["Connection: close", "", ""]
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall("\r\n".join(lines).encode("latin-1"))
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    status_line, *header_lines = head.decode("latin-1").split("\r\n")
    headers = {k.strip().lower(): v.strip() for k, v in (h.split(":", 1) for h in header_lines)}
    return int(status_line.split()[1]), headers, body


def test_headers_forbid_sniffing_and_foreign_content(served):
    _, port = served
    code, headers, body = raw_request(port, "/index.html")
    assert code == 200 and body.startswith(b"<!doctype html>")
    assert headers["x-content-type-options"] == "nosniff"
    csp = headers["content-security-policy"]
    # the page runs its own modules and compiles wasm from fetched bytes, and nothing else
    assert "default-src 'self'" in csp and "'wasm-unsafe-eval'" in csp
    assert "'unsafe-inline'" not in csp and "object-src 'none'" in csp


@pytest.mark.parametrize("target", ["/index.html%00.png", "/js/%00", "/%00/../index.html"])
def test_nul_in_the_path_is_a_400(served, target, capsys):
    _, port = served
    code, _, _ = raw_request(port, target)
    assert code == 400
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("target", ["/empty/", "/js/"])
def test_no_directory_listing(served, target):
    _, port = served
    code, _, body = raw_request(port, target)
    assert code == 404
    assert b"app.js" not in body and b"Directory listing" not in body


def test_symlinks_out_of_the_folder_are_not_followed(served):
    dist, port = served
    (dist / "leak.txt").symlink_to(dist.parent / "secret.txt")
    (dist / "up").symlink_to(dist.parent, target_is_directory=True)
    for target in ("/leak.txt", "/up/secret.txt", "/../secret.txt", "/%2e%2e/secret.txt"):
        code, _, body = raw_request(port, target)
        assert code == 404, target
        assert b"outside" not in body
    # a symlink that stays inside is served
    (dist / "alias.js").symlink_to(dist / "js" / "app.js")
    assert raw_request(port, "/alias.js")[0] == 200


@pytest.mark.parametrize(
    "host, allowed",
    [
        ("127.0.0.1", True),
        ("127.0.0.1:8000", True),
        ("localhost:8000", True),
        ("LOCALHOST", True),
        ("[::1]:8000", True),
        ("evil.example:8000", False),
        ("127.0.0.1.evil.example", False),
        ("localhost.evil.example:80", False),
        ("", False),
        (None, False),
    ],
)
def test_host_header_must_be_loopback(served, host, allowed):
    _, port = served
    code, _, body = raw_request(port, "/index.html", host=host)
    assert (code == 200) is allowed, (host, code)
    if not allowed:
        assert code == 403 and b"<title>t</title>" not in body


def test_a_silent_connection_is_dropped(served, monkeypatch):
    _, port = served
    monkeypatch.setattr(web_cmd, "REQUEST_TIMEOUT_S", 0.3)
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(b"GET /index.html HTTP/1.1\r\n")  # and never the rest
        start = time.monotonic()
        data = s.recv(65536)
        waited = time.monotonic() - start
    # the server closed the connection (recv returns b"" or an error reply) well before 5 s
    assert waited < 3.0
    assert not data.startswith(b"HTTP/1.0 200") and not data.startswith(b"HTTP/1.1 200")


def test_a_missing_page_outside_a_checkout_does_not_say_make(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TWR_WEB_DIR", str(tmp_path / "installed"))
    assert main(["web", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "make" not in err and "pip install --force-reinstall twr" in err
    (tmp_path / "Makefile").write_text("")  # now it looks like web/dist of a source tree
    monkeypatch.setenv("TWR_WEB_DIR", str(tmp_path / "dist"))
    assert main(["web", "--port", "0"]) == 2
    assert "make web" in capsys.readouterr().err


def test_a_fifo_or_a_socket_in_the_folder_is_not_opened(served):
    """Opening a FIFO blocks until a writer comes: each request for it held a server thread.
    Only regular files are served; the requests return at once and the server goes on."""
    dist, port = served
    os.mkfifo(dist / "pipe.js")
    (dist / "sub").mkdir()
    os.mkfifo(dist / "sub" / "index.html")
    start = time.monotonic()
    for target in ["/pipe.js", "/sub/", "/sub/index.html"] * 3:
        code, _, _ = raw_request(port, target)
        assert code == 404, target
    assert time.monotonic() - start < 5
    assert raw_request(port, "/index.html")[0] == 200
