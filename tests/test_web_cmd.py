"""``twr web``: refuses an unbuilt page with a one-line hint, and serves a built one on
127.0.0.1 with the MIME types a module page with WebAssembly needs."""

import threading
import time
import urllib.request

import pytest

from twr.cli import main, web_cmd


def test_unbuilt_page_is_a_one_line_error(tmp_path, capsys):
    assert main(["web", "--dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert "make web" in err and "index.html" in err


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
