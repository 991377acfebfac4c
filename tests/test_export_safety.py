"""twr export-c keeps what the user edited (refuses without --force), and no text of the
command line can end a generated C comment, and values a float cannot hold are refused."""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest

from tools import require_tool, run_cli
from twr.firmware.config import FLOAT_MAX, FLOAT_MIN
from twr.firmware.export import c_comment, real_literal

LFB = ["export-c", "--controller", "lfb"]


def test_an_edited_file_is_kept_unless_forced(tmp_path, capsys):
    out = tmp_path / "fw"
    assert run_cli(capsys, *LFB, "--out", str(out))[0] == 0
    (out / "example.c").write_text("/* my board's loop */\n")
    code, _, err = run_cli(capsys, *LFB, "--kd", "2", "--out", str(out))
    assert code == 2 and len(err.splitlines()) == 1
    assert "example.c" in err and "--force" in err and "twr_config.h" not in err
    assert (out / "example.c").read_text() == "/* my board's loop */\n"
    assert "--kd" not in (out / "twr_config.h").read_text()  # nothing was written
    assert run_cli(capsys, *LFB, "--kd", "2", "--out", str(out), "--force")[0] == 0
    assert (out / "example.c").read_text() != "/* my board's loop */\n"
    assert "--kd 2.0" in (out / "twr_config.h").read_text()


def test_a_new_export_replaces_the_files_of_the_previous_one(tmp_path, capsys):
    out = tmp_path / "fw"
    assert run_cli(capsys, *LFB, "--out", str(out))[0] == 0
    assert run_cli(capsys, "export-c", "--controller", "lqr", "--out", str(out))[0] == 0
    assert "typedef twr_lqr twr_config_controller;" in (out / "twr_config.h").read_text()


def test_files_the_export_did_not_write_are_kept(tmp_path, capsys):
    (tmp_path / "README.txt").write_text("notes of my own\n")
    code, _, err = run_cli(capsys, *LFB, "--out", str(tmp_path))
    assert code == 2 and "README.txt" in err
    assert (tmp_path / "README.txt").read_text() == "notes of my own\n"


def test_comment_text_cannot_close_the_comment():
    assert c_comment("--file 'a*/b.toml' /*x\nint y;") == "--file 'a* /b.toml' / *x int y;"


def test_a_path_that_would_end_the_comment_compiles_as_a_comment(tmp_path, capsys):
    cc = require_tool("cc", "apt-get install gcc")
    robot = tmp_path / "x*" / "int injected = 1; /*" / "robot.toml"
    robot.parent.mkdir(parents=True)
    robot.write_text('[robot]\nbase = "paper"\nplant = "paper"\nM = 40.0\n')
    out = tmp_path / "fw"
    assert run_cli(capsys, *LFB, "--file", str(robot), "--out", str(out))[0] == 0
    header = (out / "twr_config.h").read_text()
    comment = header[: header.index("*/") + 2]
    assert "int injected" in comment and str(robot.parent.parent.name) in comment
    check = tmp_path / "check.c"
    check.write_text('#include "twr_config.h"\nint main(void) { return injected; }\n')
    done = subprocess.run(
        [cc, "-std=c99", "-fsyntax-only", f"-I{out}", str(check)], capture_output=True, text=True
    )
    assert done.returncode != 0 and "injected" in done.stderr  # not declared: it stayed text
    plain = subprocess.run(
        [cc, "-std=c99", "-Wall", "-Werror", "-fsyntax-only", f"-I{out}", "-x", "c",
         str(out / "twr_config.h")], capture_output=True, text=True,
    )  # fmt: skip
    assert plain.returncode == 0, plain.stderr


@pytest.mark.parametrize(
    "options, named",
    [
        (["--controller", "lqr", "--K", "1e308,-100,-20"], "K[0]"),
        (["--controller", "lqr", "--K", "-1e-320,-100,-20"], "K[0]"),
        (["--controller", "lqr", "--K", "-10,-1e39,-20"], "K[1]"),
        (["--controller", "lfb", "--torque-limit", "1e-320"], "--torque-limit"),
        (["--controller", "lfb", "--control-period", "1e-320"], "--control-period"),
        (["--controller", "lfb", "--control-period", "1e-39"], "--control-period"),
    ],
)
def test_values_the_float_firmware_cannot_hold_are_refused(tmp_path, capsys, options, named):
    """1e308 becomes inf on the board and 1e-320 becomes 0: refused before a file is written."""
    out = tmp_path / "export"
    code, _, err = run_cli(capsys, "export-c", *options, "--out", str(out))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert named in err and "does not fit the float firmware" in err
    assert not (out / "twr_config.h").exists()


def test_the_float_range_is_the_normal_floats():
    assert real_literal(0.0, "x") == "0.0"
    assert float(real_literal(FLOAT_MAX, "x")) == FLOAT_MAX
    assert float(real_literal(-FLOAT_MIN, "x")) == -FLOAT_MIN
    assert FLOAT_MAX == float(np.float32(3.4028235e38)) and FLOAT_MIN == 2.0**-126
    for bad in (np.nextafter(FLOAT_MAX, math.inf), FLOAT_MIN / 2, math.nan, -math.inf):
        with pytest.raises(ValueError, match="x = .* does not fit the float firmware"):
            real_literal(bad, "x")
