"""Every command that writes a folder writes its set whole, in its place only: simulate,
compare, experiment and export-c build their files in a staging folder under the folder's
lock and move them in together; a folder of another command's output, of other files, with a
symbolic link inside, the root or a source checkout is refused before anything is written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tools import run_cli
from twr.util.outputs import MARKER, UnsafeOutput, check_output_folder

ROOT = Path(__file__).resolve().parents[1]
SIM = ["simulate", "--controller", "lfb", "--pitch0", "5", "--t-final", "0.2"]
COMPARE = ["compare", "--pitch0", "5", "--t-final", "0.2"]
EXPORT = ["export-c", "--controller", "lfb"]


def _files(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != ".twr-lock"
    }


def _broken_figure(*args, **kwargs):
    raise RuntimeError("the figure failed half-way")


@pytest.mark.parametrize(
    "argv, figure_png",
    [(SIM, "twr.cli.simulate_turning.figure_png"), (COMPARE, "twr.figures.plotting.figure_png")],
)
def test_a_run_that_fails_while_writing_keeps_the_previous_set_whole(
    tmp_path, capsys, monkeypatch, argv, figure_png
):
    """The old code wrote trajectory.csv/.npz, then failed, and left them beside the previous
    run's metrics.json and figure.png."""
    out = tmp_path / "run"
    code, _, err = run_cli(capsys, *argv, "--out", str(out))
    assert code == 0, err
    before = _files(out)
    assert "metrics.json" in before and (out / MARKER).is_file()
    monkeypatch.setattr(figure_png, _broken_figure)
    with pytest.raises(RuntimeError, match="half-way"):
        run_cli(capsys, *argv[:-1], "0.4", "--out", str(out))
    assert _files(out) == before  # not one file of the failed run
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".twr-staging")) == []


@pytest.mark.parametrize("argv", [SIM, COMPARE, [*EXPORT]])
def test_a_folder_of_other_files_or_with_a_symlink_inside_is_refused(tmp_path, capsys, argv):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("my own")
    code, _, err = run_cli(capsys, *argv, "--out", str(mine))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "is not empty (thesis.tex) and holds no output of twr" in err
    assert _files(mine) == {"thesis.tex": b"my own"}
    # a previous output with a link planted inside: a write through it would leave the folder
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    elsewhere.mkdir()
    assert run_cli(capsys, *argv, "--out", str(out))[0] == 0
    name = "src" if argv[0] == "export-c" else "figure.png"
    target = out / name
    if target.is_dir():
        import shutil

        shutil.rmtree(target)
    else:
        target.unlink()
    target.symlink_to(elsewhere, target_is_directory=True)
    code, _, err = run_cli(capsys, *argv, "--out", str(out))
    assert code == 2 and f"holds a symbolic link {name}" in err
    assert list(elsewhere.iterdir()) == []


def test_the_output_of_another_command_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_cli(capsys, *SIM, "--out", str(out))[0] == 0
    code, _, err = run_cli(capsys, *COMPARE, "--out", str(out))
    assert code == 2 and "holds the output of twr simulate, not of twr compare" in err


def test_an_experiment_does_not_write_into_a_reproduce_folder(tmp_path, capsys):
    """twr experiment E1 --out R overwrote a reproduce folder's figures while its report
    described the other run."""
    out = tmp_path / "results"
    code = run_cli(capsys, "reproduce", "--quick", "--only", "T", "--no-progress", "--out",
                   str(out))[0]  # fmt: skip
    assert code == 0
    before = _files(out)
    code, _, err = run_cli(capsys, "experiment", "T", "--quick", "--out", str(out))
    assert code == 2 and "holds the output of twr reproduce, not of twr experiment" in err
    assert _files(out) == before
    # its own folder: the figures of each experiment run there stay together
    mine = tmp_path / "mine"
    assert run_cli(capsys, "experiment", "T", "--quick", "--out", str(mine))[0] == 0
    figures = sorted(p.name for p in (mine / "figures").iterdir())
    (mine / "figures" / "other_experiment.png").write_bytes(b"kept")
    assert run_cli(capsys, "experiment", "T", "--quick", "--out", str(mine))[0] == 0
    assert sorted(p.name for p in (mine / "figures").iterdir()) == sorted(
        [*figures, "other_experiment.png"]
    )


def test_an_experiment_waits_for_no_one_a_running_reproduce_holds_its_folder(tmp_path, capsys):
    out = tmp_path / "results"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, twr.util.outputs as o\nwith o.locked(sys.argv[1]):\n"
         "    print('held', flush=True); sys.stdin.read()", str(out)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        code, _, err = run_cli(capsys, "experiment", "T", "--quick", "--out", str(out))
        assert code == 2 and "is in use by another run" in err
        assert not (out / "cache").exists()
    finally:
        holder.stdin.close()
        holder.wait()
        holder.stdout.close()


@pytest.mark.parametrize("where", ["/", str(ROOT), str(ROOT / "src")])
def test_the_root_and_a_source_checkout_are_refused(capsys, where):
    for argv in (EXPORT, SIM):
        code, _, err = run_cli(capsys, *argv, "--out", where)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert "root of the file system" in err or "source checkout" in err or "holds no" in err
    with pytest.raises(UnsafeOutput):
        check_output_folder(where, "export-c")


def test_a_re_export_keeps_the_user_s_own_files(tmp_path, capsys):
    out = tmp_path / "fw"
    assert run_cli(capsys, *EXPORT, "--out", str(out))[0] == 0
    (out / "src" / "my_driver.c").write_text("/* mine */\n")
    (out / "board.c").write_text("/* my board */\n")
    assert run_cli(capsys, "export-c", "--controller", "lqr", "--out", str(out))[0] == 0
    assert (out / "src" / "my_driver.c").read_text() == "/* mine */\n"
    assert (out / "board.c").read_text() == "/* my board */\n"
    assert "twr_lqr" in (out / "twr_config.h").read_text()


def test_a_re_export_without_the_estimator_removes_its_old_header(tmp_path, capsys):
    """A folder exported with --estimator, then without, kept twr_complementary.h: twr sil
    then ran that stale filter as the folder's own."""
    from twr.firmware.sil_filters import folder_filter

    out = tmp_path / "fw"
    argv = [*EXPORT, "--preset", "hobby", "--control-period", "0.005"]
    estimator = ["--estimator", "complementary", "--accel-height", "0.1"]
    assert run_cli(capsys, *argv, *estimator, "--out", str(out))[0] == 0
    assert folder_filter(out) == "complementary"
    assert run_cli(capsys, *argv, "--out", str(out))[0] == 0
    assert folder_filter(out) is None and not (out / "twr_complementary.h").exists()
    # an edited one is the user's: kept
    assert run_cli(capsys, *argv, *estimator, "--out", str(out))[0] == 0
    (out / "twr_complementary.h").write_text("/* tuned by hand */\n")
    assert run_cli(capsys, *argv, "--out", str(out))[0] == 0
    assert (out / "twr_complementary.h").read_text() == "/* tuned by hand */\n"
