"""Output folders: one run at a time (a lock), the report's files replaced as one set (built
in a staging folder, moved into place; a run killed at any point leaves one whole set), and
figures embedded in report.html from memory."""

from __future__ import annotations

import base64
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from twr.cli import main
from twr.util.outputs import STAGING_PREFIX, FolderBusy, locked, output_set, recover


def _old_set(out: Path) -> None:
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "a.png").write_text("old")
    (out / "report.md").write_text("old")
    (out / "metrics.json").write_text("old")


def _contents(out: Path) -> dict:
    return {
        str(p.relative_to(out)): p.read_text()
        for p in sorted(out.rglob("*"))
        if p.is_file() and not p.name.startswith(".twr-lock")
    }


def _write_new(staging: Path) -> None:
    (staging / "figures").mkdir()
    (staging / "figures" / "b.png").write_text("new")
    (staging / "report.md").write_text("new")
    (staging / "metrics.json").write_text("new")


NEW = {"figures/b.png": "new", "metrics.json": "new", "report.md": "new"}
OLD = {"figures/a.png": "old", "metrics.json": "old", "report.md": "old"}


def test_a_set_replaces_the_previous_one_together(tmp_path):
    _old_set(tmp_path)
    with output_set(tmp_path) as staging:
        _write_new(staging)
        assert _contents(tmp_path) == {f"{staging.name}/{k}": v for k, v in NEW.items()} | OLD
    assert _contents(tmp_path) == NEW
    assert not list(tmp_path.glob(STAGING_PREFIX + "*"))


def test_a_failure_while_building_keeps_the_previous_set(tmp_path):
    _old_set(tmp_path)
    with pytest.raises(RuntimeError), output_set(tmp_path) as staging:
        (staging / "report.md").write_text("new")
        raise RuntimeError("figure failed")
    assert _contents(tmp_path) == OLD


SCRIPT = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    import twr.util.outputs as outputs
    out, when = Path(sys.argv[1]), sys.argv[2]
    moves = []
    real = os.replace
    def replace(a, b):
        moves.append(b)
        if when == "moving" and len(moves) == 2:
            os.kill(os.getpid(), signal.SIGKILL)
        real(a, b)
    outputs.os.replace = replace
    with outputs.locked(out), outputs.output_set(out) as staging:
        (staging / "figures").mkdir()
        (staging / "figures" / "b.png").write_text("new")
        (staging / "metrics.json").write_text("new")
        if when == "building":
            os.kill(os.getpid(), signal.SIGKILL)
        (staging / "report.md").write_text("new")
    """
)


@pytest.mark.parametrize(("when", "after"), [("building", OLD), ("moving", NEW)])
def test_a_run_killed_at_any_point_leaves_one_whole_set(tmp_path, when, after):
    """kill -9 while the set is built: the old set stays; while it is moved into place: the
    next run (or :func:`recover`) finishes the moves. Never a mix."""
    _old_set(tmp_path)
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path), when])
    assert done.returncode == -signal.SIGKILL
    if when == "moving":
        mixed = _contents(tmp_path)
        assert mixed != OLD and mixed != NEW  # the kill did land half-way
    with locked(tmp_path):
        recover(tmp_path)
    assert _contents(tmp_path) == after
    assert not list(tmp_path.glob(STAGING_PREFIX + "*"))


def test_a_second_run_on_a_busy_folder_is_one_line(tmp_path, capsys):
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, twr.util.outputs as o\nwith o.locked(sys.argv[1]):\n"
            "    print('held', flush=True); sys.stdin.read()",
            str(tmp_path),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(FolderBusy, match="in use by another run"), locked(tmp_path):
            pass
        code = main(
            ["reproduce", "--quick", "--only", "T", "--no-progress", "--out", str(tmp_path)]
        )
        err = capsys.readouterr().err
        assert code == 2 and len(err.splitlines()) == 1 and "is in use by another run" in err
        assert not (tmp_path / "report.md").exists()
    finally:
        holder.stdin.close()
        holder.wait()
        holder.stdout.close()
    with locked(tmp_path):  # released with the process
        pass


def test_the_report_embeds_the_figures_it_drew_without_reading_them_back(tmp_path, monkeypatch):
    from twr.report import reproduce

    real = Path.read_bytes

    def read_bytes(self):
        if self.suffix == ".png":
            raise AssertionError(f"a figure was read back from {self}")
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", read_bytes)
    reproduce(tmp_path, quick=True, names=("T",), progress=False)
    monkeypatch.undo()
    html = (tmp_path / "report.html").read_text()
    figures = sorted((tmp_path / "figures").glob("*.png"))
    assert figures
    for fig in figures:
        assert base64.b64encode(fig.read_bytes()).decode() in html
    assert json.loads((tmp_path / "metrics.json").read_text())["experiments"].keys() == {"T"}
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == [
        "cache", "figures", "metrics.json", "report.html", "report.md",
    ]  # fmt: skip
    assert os.listdir(tmp_path / "cache")


def test_a_trajectory_file_appears_whole_or_not_at_all(tmp_path, monkeypatch):
    """CSV rows stream to a temporary name that is renamed at the end: a write that fails
    half-way leaves neither a partial file nor the temporary one."""
    import math

    import twr
    import twr.sim.trajectory as trajectory
    from twr.design import design_lfb

    p = twr.preset("paper")
    lfb = twr.LFBController(p, design_lfb(p, math.radians(70)))
    traj = twr.simulate(params=p, controller=lfb, initial_state=[0, 0, 0.2, 0], t_final=1.0)
    traj.to_csv(tmp_path / "whole.csv")
    assert len((tmp_path / "whole.csv").read_text().splitlines()) == 1002
    rows = []
    real = trajectory._cell

    def cell(value):
        rows.append(value)
        if len(rows) > 3000:
            raise OSError("disk full")
        return real(value)

    monkeypatch.setattr(trajectory, "_cell", cell)
    with pytest.raises(OSError, match="disk full"):
        traj.to_csv(tmp_path / "half.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["whole.csv"]
    monkeypatch.undo()
    traj.to_npz(tmp_path / "run")
    assert trajectory.load_npz(tmp_path / "run.npz").t.tolist() == traj.t.tolist()
