"""docs/build-a-robot.md stays true: its robot file loads and every command runs, in order."""

import pathlib
import re
import shlex

from tools import require_tool, run_cli
from twr.hardware.motor import load_motor
from twr.params import load_params

DOC = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "build-a-robot.md").read_text()


def test_the_guide_runs_from_the_robot_file_to_the_firmware_in_the_loop(
    tmp_path, monkeypatch, capsys
):
    require_tool("cc", "apt-get install gcc")
    (block,) = re.findall(r"```toml\n(.*?)```", DOC, re.S)
    (tmp_path / "robot.toml").write_text(block)
    load_params(tmp_path / "robot.toml")
    assert load_motor(tmp_path / "robot.toml") is not None
    monkeypatch.chdir(tmp_path)
    commands = re.findall(r"^    twr .*?(?:\\\n.*?)*$", DOC, re.M)
    names = [shlex.split(c)[1] for c in commands]
    assert names == ["params", "region", "simulate", "export-c", "sil", "sil"]
    for line in commands:
        argv = shlex.split(line.replace("\\\n", " "))[1:]
        code, out, err = run_cli(capsys, *argv)
        assert code == 0, f"{line}: {err}"
        if argv[0] in ("simulate", "sil"):
            assert "completed" in out
    assert (tmp_path / "firmware" / "twr_config.h").is_file()
