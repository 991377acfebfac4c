"""twr sweep: the spec's grid, chunks equal to the plain C batch, Parquet output with the spec
and code version beside it, exactly-once resume after kill -9 of the client of a real
LocalCluster of 2 worker processes, no row lost when a worker is killed mid-run, and a run
against a separately started dask scheduler and worker."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from twr.analysis.region import Outcome
from twr.interop.sweep import COLUMNS, load_spec, parse_spec, run_rows, run_sweep
from twr.interop.sweep.run import FREE_LOOPBACK_PORT
from twr.interop.sweep.store import read_rows

BIN = Path(sys.executable).parent

#: 16 chunks of 256 rows, each 10 s of closed loop at dt = 1 ms (about 0.1 s of C per chunk):
#: long enough to kill a run in the middle, short enough for a test.
SPEC = """
[sweep]
controller = "lfb"
gains = "designed"
t_final_s = 10.0
dt_s = 0.001
chunk_size = 256

[robot]
preset = "paper"

[grid]
pitch0_deg = [-60, -45, -30, -15, 0, 15, 30, 45, 60, 75, 80, 85, 88, 89, 89.5, 1]
theta_tilde_deg = [60.0, 86.0]
M = [43.0, 70.0]
pitch_rate0_deg_s = [-90.0, -60.0, -30.0, 0.0, 30.0, 60.0, 90.0, 120.0]
speed0_m_s = [0.0, 0.5, 1.0, -0.5, 2.0, -2.0, 1.5, -1.5]
"""


def _write_spec(tmp_path, text=SPEC):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


def test_rows_follow_the_grid_with_start_axes_innermost():
    spec = parse_spec(SPEC)
    assert list(spec.axes) == [
        "M", "theta_tilde_deg", "pitch0_deg", "pitch_rate0_deg_s", "speed0_m_s"
    ]  # fmt: skip
    assert spec.n_rows == 2 * 2 * 16 * 8 * 8 and spec.n_chunks == 16
    v = spec.values(np.array([0, 1, 8, spec.n_rows - 1]))
    np.testing.assert_array_equal(v["speed0_m_s"], [0.0, 0.5, 0.0, -1.5])
    np.testing.assert_array_equal(v["pitch_rate0_deg_s"], [-90.0, -90.0, -60.0, 120.0])
    np.testing.assert_array_equal(v["M"], [43.0, 43.0, 43.0, 70.0])
    np.testing.assert_array_equal(v["l"], [0.19] * 4)  # unswept: the base robot


def test_a_chunk_equals_the_plain_c_batch_of_its_design():
    from twr import LFBController, preset
    from twr.design import design_lfb
    from twr.sim.c import binding as cengine

    spec = parse_spec(SPEC.replace("chunk_size = 256", "chunk_size = 64"))
    cols = run_rows(spec, spec.chunk_rows(3))
    # chunk 3 = rows 192..255: M = 43, theta_tilde = 60, pitch0 = 45 and 60 degrees
    p = preset("paper")
    ctrl = LFBController(p, design_lfb(p, np.radians(60.0)))
    x0 = np.zeros((64, 4))
    x0[:, 1] = cols["speed0_m_s"]
    x0[:, 2] = np.radians(cols["pitch0_deg"])
    x0[:, 3] = np.radians(cols["pitch_rate0_deg_s"])
    status, end, final = cengine.rollout_final(x0, params=p, controller=ctrl, t_final=10.0, dt=1e-3)
    np.testing.assert_array_equal(cols["status"], status)
    np.testing.assert_array_equal(cols["end_time_s"], end)
    final_cols = np.stack([cols[f"{n}_f"] for n in ("x", "xdot", "theta", "thetadot")], 1)
    np.testing.assert_array_equal(final_cols, final)
    np.testing.assert_array_equal(cols["certified"], ctrl.in_region(x0))
    # a certified start of the nominal plant never fails (the corrected Omega_1 is sound)
    assert not np.any(cols["certified"] & (cols["outcome"] == Outcome.FAILED))


@pytest.mark.parametrize(
    "text, message",
    [
        ("[grid]\nM = [-1.0]", r"\[grid\] M \(kg\) must be a finite number"),
        ("[grid]\nspeed = [1.0]", "unknown axes"),
        ('[sweep]\ncontroller = "pid"', "controller must be one of"),
        ("[sweep]\nchunk_size = 0", "chunk_size must be an integer"),
        ("[grid]\ntheta_tilde_deg = [90.0]", r"theta_tilde_deg must be in \(0, 90\)"),
    ],
)
def test_bad_specs_are_one_line_errors(text, message):
    with pytest.raises(ValueError, match=message):
        parse_spec(text)


def _twr(*args):
    return [str(BIN / "twr"), *args]


def _wait_for_chunks(out: Path, proc, at_least: int, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(list((out / "chunks").glob("chunk-*.parquet"))) >= at_least:
            return
        assert proc.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.002)
    pytest.fail("no chunk finished in time")


@pytest.mark.slow
def test_kill_9_and_rerun_computes_each_chunk_exactly_once(tmp_path):
    spec_path = _write_spec(tmp_path)
    spec = load_spec(spec_path)
    killed = tmp_path / "killed"
    args = _twr("sweep", str(spec_path), "--out", str(killed), "--workers", "2", "--no-progress")
    proc = subprocess.Popen(args, start_new_session=True, stdout=subprocess.DEVNULL)
    try:
        _wait_for_chunks(killed, proc, 1)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the client and its LocalCluster's workers
        proc.wait()
    before = {p.name: p.stat().st_mtime_ns for p in (killed / "chunks").glob("chunk-*.parquet")}
    assert 1 <= len(before) < spec.n_chunks, "the kill did not interrupt the sweep"

    rerun = subprocess.run(
        [*args, "--json"], check=True, capture_output=True, text=True, timeout=300
    )
    report = json.loads(rerun.stdout)
    assert report["reused_chunks"] == len(before)
    assert report["computed_chunks"] == spec.n_chunks - len(before)
    after = {p.name: p.stat().st_mtime_ns for p in (killed / "chunks").glob("chunk-*.parquet")}
    assert all(after[name] == mtime for name, mtime in before.items())  # not recomputed
    assert len(after) == spec.n_chunks

    whole = tmp_path / "whole"
    run_sweep(spec, whole, scheduler="threads", workers=2, progress=False)
    resumed, uninterrupted = read_rows(killed), read_rows(whole)
    assert len(resumed["row"]) == spec.n_rows == len(np.unique(resumed["row"]))
    for name in COLUMNS:
        np.testing.assert_array_equal(resumed[name], uninterrupted[name], err_msg=name)
    # the spec and the code version sit beside the chunks, also inside each file
    manifest = json.loads((killed / "manifest.json").read_text())
    assert manifest["spec_digest"] == spec.digest() and manifest["n_rows"] == spec.n_rows
    assert (killed / "spec.toml").read_text() == spec_path.read_text()
    meta = pq.read_schema(killed / "chunks" / "chunk-000000.parquet").metadata
    assert meta[b"twr.code_version"].decode() == manifest["code_version"]
    assert (killed / "summary.png").stat().st_size > 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_sweep_against_a_separately_started_scheduler(tmp_path):
    from distributed import Client

    text = SPEC.replace("chunk_size = 256", "chunk_size = 1024").replace(
        "dt_s = 0.001", "dt_s = 0.004"
    )
    spec = parse_spec(text)
    address = f"tcp://127.0.0.1:{_free_port()}"
    host, port = address.removeprefix("tcp://").split(":")
    common = ["--no-dashboard"]
    scheduler = subprocess.Popen(
        [str(BIN / "dask"), "scheduler", "--host", host, "--port", port, *common],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    worker = subprocess.Popen(
        [str(BIN / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1",
         "--host", host, *common],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout=5) as client:
                    client.wait_for_workers(1, timeout=60)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        result = run_sweep(spec, tmp_path / "remote", scheduler=address, progress=False)
        assert result.computed == spec.n_chunks
        rows = read_rows(tmp_path / "remote")
        plain = run_rows(spec, np.arange(spec.n_rows))
        for name in COLUMNS:
            np.testing.assert_array_equal(rows[name], plain[name], err_msg=name)
    finally:
        for proc in (worker, scheduler):
            proc.terminate()
        for proc in (worker, scheduler):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_loses_no_row(tmp_path):
    import logging
    import threading

    from distributed import Client, LocalCluster

    spec = parse_spec(SPEC)
    out = tmp_path / "worker-killed"
    state = {}

    def kill_one_worker(pid):
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            done = len(list((out / "chunks").glob("chunk-*.parquet")))
            if done >= 1:
                state["done_at_kill"] = done
                os.kill(pid, signal.SIGKILL)
                return
            time.sleep(0.002)

    quiet = dict(dashboard_address=FREE_LOOPBACK_PORT, silence_logs=logging.CRITICAL)
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, **quiet) as cluster,
        Client(cluster) as client,
    ):
        client.wait_for_workers(2)
        victim = next(iter(client.run(os.getpid).values()))
        killer = threading.Thread(target=kill_one_worker, args=(victim,))
        killer.start()
        result = run_sweep(spec, out, client=client, progress=False)
        killer.join()
    assert 1 <= state["done_at_kill"] < spec.n_chunks, "the kill did not interrupt the sweep"
    assert result.computed == spec.n_chunks
    rows, plain = read_rows(out), run_rows(spec, np.arange(spec.n_rows))
    assert len(np.unique(rows["row"])) == len(rows["row"]) == spec.n_rows
    for name in COLUMNS:
        np.testing.assert_array_equal(rows[name], plain[name], err_msg=name)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--scheduler", "cluster"], "--scheduler must be one of ['processes', 'threads']"),
        (["--workers", "0"], "--workers: must be in [1, 256]"),
    ],
)
def test_sweep_command_bad_options_are_one_line(tmp_path, capsys, extra, message):
    from twr.cli import main

    spec = _write_spec(tmp_path, "[grid]\npitch0_deg = [1.0]\n")
    try:
        code = main(["sweep", str(spec), "--out", str(tmp_path / "o"), *extra])
    except SystemExit as exc:  # option errors of argparse
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_a_directory_of_another_spec_is_refused(tmp_path):
    from twr.interop.sweep import SweepStore

    SweepStore(tmp_path, parse_spec("[grid]\npitch0_deg = [1.0]\n"), "v1")
    with pytest.raises(ValueError, match="another spec digest"):
        SweepStore(tmp_path, parse_spec("[grid]\npitch0_deg = [2.0]\n"), "v1")
    with pytest.raises(ValueError, match="another code version"):
        SweepStore(tmp_path, parse_spec("[grid]\npitch0_deg = [1.0]\n"), "v2")


def test_a_local_cluster_does_not_need_port_8787(tmp_path):
    """Another cluster (or test run) on the machine holds 8787: ours takes a free port
    instead of warning (the warning is an error under the test settings)."""
    from twr.interop.sweep.run import open_client

    holder = socket.socket()
    try:
        holder.bind(("0.0.0.0", 8787))
        holder.listen()
    except OSError:
        pass  # already held by someone else: the condition under test
    try:
        client, cluster = open_client("threads", 1)
        try:
            port = cluster.scheduler.http_server.port
            assert port != 8787 and client.submit(sum, [1, 2]).result() == 3
        finally:
            client.close()
            cluster.close()
    finally:
        holder.close()
