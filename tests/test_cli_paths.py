"""Every command that writes checks its output path before any computation: an empty path,
a file, a path below a file or an unwritable folder is one line and exit code 2."""

from __future__ import annotations

import pytest

from twr.cli import main

# (command line before the path, option, what the option names): every command that writes.
WRITERS = [
    (["simulate", "--controller", "lfb", "--pitch0", "5", "--t-final", "0.1"], "--out", "dir"),
    (["compare", "--pitch0", "5", "--t-final", "0.1"], "--out", "dir"),
    (["export-c", "--controller", "lfb"], "--out", "dir"),
    (["reproduce", "--quick", "--only", "E1", "--no-progress"], "--out", "dir"),
    (["experiment", "E1", "--quick"], "--out", "dir"),
    (["sweep", "no-such-spec.toml"], "--out", "dir"),
    (["bench", "all", "--quick"], "--out", "file"),
    (["region"], "--plot", "file"),
    (["animate", "no-such-run"], "--out", "file"),
]
CASES = {
    "dir": ["empty", "blank", "below a file", "unwritable", "file"],
    "file": ["empty", "blank", "below a file", "unwritable", "folder"],
}
PARAMS = [
    pytest.param(argv, option, kind, case, id=f"{argv[0]}-{case}")
    for argv, option, kind in WRITERS
    for case in CASES[kind]
]


def _bad_paths(tmp_path, kind):
    a_file = tmp_path / "a-file.gif"
    a_file.write_text("x")
    cases = {
        "empty": ("", "empty path"),
        "blank": ("  ", "empty path"),
        "below a file": (str(a_file / "sub.png"), "which is a file"),
        "unwritable": ("/proc/twr-out/sub.png", "not writable"),
    }
    if kind == "dir":
        cases["file"] = (str(a_file), "is a file")
    else:
        cases["folder"] = (str(tmp_path), "is a folder")
    return cases


@pytest.fixture
def no_computation(monkeypatch):
    """Every computation a writing command starts fails the test."""
    import twr.cli.bench_cmd
    import twr.cli.export_cmd
    import twr.cli.region_cmd
    import twr.cli.simulate_cmd
    import twr.experiments
    import twr.figures.animation
    import twr.figures.compare

    def computed(*args, **kwargs):
        raise AssertionError("computation started before the path was checked")

    for module, name in [
        (twr.experiments, "run_experiment"),
        (twr.cli.bench_cmd, "bench_all"),
        (twr.cli.simulate_cmd, "simulate"),
        (twr.cli.export_cmd, "export_c"),
        (twr.cli.region_cmd, "levels"),
        (twr.figures.compare, "compare"),
        (twr.figures.animation, "load_run"),
    ]:
        monkeypatch.setattr(module, name, computed)


@pytest.mark.parametrize(("argv", "option", "kind", "case"), PARAMS)
def test_a_bad_output_path_is_one_line_before_any_computation(
    capsys, tmp_path, no_computation, argv, option, kind, case
):
    path, words = _bad_paths(tmp_path, kind)[case]
    code = main([*argv, option, path])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert option in err and words in err, err


def test_region_plot_refuses_a_suffix_matplotlib_cannot_write(capsys, tmp_path, no_computation):
    code = main(["region", "--plot", str(tmp_path / "region.xyz")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1
    assert "--plot must end in one of" in err and ".png" in err and "region.xyz" in err


def test_outputs_are_written_through_a_temporary_name(tmp_path):
    """The files appear whole: no temporary file is left beside them."""
    out = tmp_path / "run"
    assert main(["compare", "--pitch0", "5", "--t-final", "0.2", "--out", str(out)]) == 0
    # besides the set: the folder's lock and the mark of the command that wrote it
    names = sorted(p.name for p in out.iterdir())
    assert names == [".twr-lock", ".twr-output", "figure.png", "metrics.json"]
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
