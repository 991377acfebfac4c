"""docs/hardware.md stays true: its robot files load and its command runs."""

import pathlib
import re
import shlex

from tools import run_cli
from twr.hardware.instruments import load_instruments
from twr.hardware.motor import load_motor
from twr.params import load_params

DOC = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "hardware.md").read_text()


def test_the_robot_files_of_the_page_load(tmp_path):
    blocks = re.findall(r"```toml\n(.*?)```", DOC, re.S)
    assert len(blocks) >= 2
    for i, block in enumerate(blocks):
        path = tmp_path / f"robot{i}.toml"
        path.write_text(block)
        load_params(path)
        assert load_motor(path) is not None or load_instruments(path) is not None


def test_the_command_of_the_page_runs(capsys):
    lines = re.findall(r"^    twr simulate .*?(?:\\\n.*?)*$", DOC, re.M)
    assert lines
    for line in lines:
        argv = shlex.split(line.replace("\\\n", " "))[1:]
        code, out, err = run_cli(capsys, *argv, "--t-final", "2")
        assert code == 0, err
        assert "completed" in out
