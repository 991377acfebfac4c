"""twr sweep refuses what it used to take silently or die on: numbers that are not TOML
numbers, tables of the wrong type, grids too big to count or to hold (before anything is
allocated), spec files that are folders, devices, binary or huge, a broken manifest or
stray files among the chunks; and it runs the plant of the robot file."""

import math
import os
from dataclasses import replace

import numpy as np
import pytest

import twr
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.interop.sweep import SweepStore, load_spec, parse_spec, run_rows
from twr.interop.sweep.spec import MAX_CHUNKS, MAX_ROWS
from twr.interop.sweep.store import read_rows
from twr.sim.c import binding as cengine


@pytest.mark.parametrize(
    "text, message",
    [
        ("[grid]\nM = [true]", r"\[grid\] M \(kg\) must be a finite number"),
        ('[grid]\nM = ["43"]', r"\[grid\] M \(kg\) must be a finite number"),
        ("[sweep]\nt_final_s = true", r"\[sweep\] t_final_s must be a finite number"),
        ('[sweep]\nr = "0.01"', r"\[sweep\] r must be a finite number"),
        ('[sweep]\nq = [1, "2", 3]', r"\[sweep\] q must be a finite number"),
        ("[sweep]\nchunk_size = true", "chunk_size must be an integer"),
        ("[sweep]\ncontroller = 3", "controller must be one of"),
        ("sweep = 3", r"sweep must be a table \[sweep\]"),
        ("grid = [1, 2]", r"grid must be a table \[grid\]"),
        ("[robot]\nfile = 3", r"\[robot\] file must be a path"),
        ('[sweep]\nplant = "moon"', "plant must be one of"),
        ('[sweep]\nplant = "reaction"\ngains = "paper"', "gains must be 'designed'"),
    ],
)
def test_wrong_types_are_refused_naming_the_key(text, message):
    with pytest.raises(ValueError, match=message):
        parse_spec(text)


def _grid(axes: dict[str, int], chunk: int = 256) -> str:
    lines = [f"[sweep]\nchunk_size = {chunk}\n[grid]"]
    for name, n in axes.items():
        lines.append(f"{name} = [{', '.join(str(1.0 + i * 1e-3) for i in range(n))}]")
    return "\n".join(lines)


ROBOT_AND_STARTS = ("M", "m", "I", "Ip", "l", "r", "g", "speed_ref_m_s", "torque_limit_Nm",
                    "pitch0_deg", "pitch_rate0_deg_s", "speed0_m_s")  # fmt: skip


def test_a_grid_too_big_is_refused_before_it_is_counted_wrong_or_allocated():
    # 32^12 x 16 rows overflowed int64 to "0 rows"; 5^13 died allocating its chunk set
    overflow = _grid({name: 32 for name in ROBOT_AND_STARTS} | {"theta_tilde_deg": 16})
    with pytest.raises(ValueError, match=r"gives 1\.845e\+19 rows .* at most 1e\+10 rows"):
        parse_spec(overflow)
    many_chunks = _grid({name: 5 for name in ROBOT_AND_STARTS} | {"theta_tilde_deg": 5})
    with pytest.raises(ValueError, match=r"4\.768e\+06 chunks of 256"):
        parse_spec(many_chunks)
    # the same rows in bigger chunks are a (long) sweep, counted exactly
    big = parse_spec(_grid({name: 5 for name in ROBOT_AND_STARTS} | {"theta_tilde_deg": 5}, 10**7))
    assert big.n_rows == 5**13 and big.n_chunks == -(-(5**13) // 10**7) <= MAX_CHUNKS
    assert MAX_ROWS < 2**63


def test_spec_files_are_read_with_a_limit_and_named(tmp_path):
    cases = {
        "folder": (tmp_path, "is a folder"),
        "device": ("/dev/zero", "is not a regular file"),
        "missing": (tmp_path / "nope.toml", "does not exist"),
    }
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00 not text")
    cases["binary"] = (binary, "is not UTF-8")
    huge = tmp_path / "huge.toml"
    huge.write_bytes(b"# " + b"x" * (1 << 20) + b"\n")
    cases["huge"] = (huge, "is larger than 1048576 bytes")
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    cases["fifo"] = (fifo, "is not a regular file")  # read would block forever
    for name, (path, message) in cases.items():
        with pytest.raises(ValueError, match=message):
            load_spec(path)
        assert str(path) in str(pytest.raises(ValueError, load_spec, path).value), name


def test_a_broken_manifest_and_stray_chunk_names_are_handled(tmp_path):
    spec = parse_spec("[grid]\npitch0_deg = [1.0]\n")
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"manifest.json is not the manifest of a twr sweep"):
        SweepStore(tmp_path, spec, "v1")
    (tmp_path / "manifest.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="not a JSON object"):
        SweepStore(tmp_path, spec, "v1")
    out = tmp_path / "fresh"
    store = SweepStore(out, spec, "v1")
    (out / "chunks" / "chunk-abc.parquet").write_text("stray")
    (out / "chunks" / "chunk-000000.parquet").mkdir()  # a folder of a chunk's name
    assert store.done() == set()
    assert len(read_rows(out)["row"]) == 0
    (out / "chunks" / "chunk-000000.parquet").rmdir()
    store.write(0, run_rows(spec, spec.chunk_rows(0)))
    assert store.done() == {0} and list(read_rows(out)["row"]) == [0]
    (out / "chunks" / "chunk-000001.parquet").write_bytes(b"PAR1 broken")
    with pytest.raises(ValueError, match=r"chunk-000001.parquet is not a chunk of a twr sweep"):
        read_rows(out)


def test_a_robot_file_with_the_reaction_plant_sweeps_that_plant(tmp_path):
    """The sweep ran the paper's plant whatever the robot file said: its rows are now the
    reaction plant's C batch, with the law re-derived for it."""
    params = twr.preset("hobby")
    robot = tmp_path / "robot.toml"
    twr.save_params(params, robot)
    robot.write_text(robot.read_text().replace("[robot]\n", '[robot]\nplant = "reaction"\n', 1))
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(
        '[sweep]\nt_final_s = 2.0\ndt_s = 0.001\n[robot]\nfile = "robot.toml"\n'
        "[grid]\ntheta_tilde_deg = [60.0]\npitch0_deg = [5.0, 20.0, 40.0]\n"
    )
    text = robot.read_text()
    robot.write_text(text.replace('plant = "reaction"', 'plant = "paper"'))
    assert load_spec(spec_file).plant == "paper"  # the file's plant, not robot files' default
    robot.write_text(text)
    spec = load_spec(spec_file)
    assert spec.plant == "reaction"
    assert spec.digest() != replace(spec, plant="paper").digest()
    cols = run_rows(spec, spec.chunk_rows(0))
    law = LFBReactionController(params, design_lfb_reaction(params, math.radians(60.0)))
    x0 = np.zeros((3, 4))
    x0[:, 2] = np.radians([5.0, 20.0, 40.0])
    status, end, final = cengine.rollout_final(x0, params=params, controller=law, t_final=2.0,
                                               dt=1e-3, plant="reaction")  # fmt: skip
    np.testing.assert_array_equal(cols["status"], status)
    np.testing.assert_array_equal(cols["theta_f"], final[:, 2])
    np.testing.assert_array_equal(cols["certified"], law.in_region(x0))
    paper = parse_spec(spec_file.read_text().replace('file = "robot.toml"', 'preset = "hobby"'))
    assert paper.plant == "paper"
    assert not np.array_equal(run_rows(paper, paper.chunk_rows(0))["theta_f"], cols["theta_f"])
    # an explicit [sweep] plant wins over the file's
    explicit = spec_file.read_text().replace("[sweep]\n", '[sweep]\nplant = "paper"\n')
    assert parse_spec(explicit, base_dir=tmp_path).plant == "paper"


def test_the_command_writes_only_its_own_folder(tmp_path, capsys):
    """A folder of other files, or a sweep folder whose chunks/ is a link elsewhere, is
    refused before a chunk is computed."""
    from tools import run_cli

    spec = tmp_path / "spec.toml"
    spec.write_text("[sweep]\nt_final_s = 0.1\n[grid]\npitch0_deg = [1.0]\n")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    argv = ["sweep", str(spec), "--scheduler", "threads", "--workers", "1", "--no-progress"]
    code, _, err = run_cli(capsys, *argv, "--out", str(mine))
    assert code == 2 and "holds no output of twr sweep" in err
    linked, elsewhere = tmp_path / "linked", tmp_path / "elsewhere"
    elsewhere.mkdir()
    linked.mkdir()
    (linked / "manifest.json").write_text("{}")
    (linked / "chunks").symlink_to(elsewhere, target_is_directory=True)
    code, _, err = run_cli(capsys, *argv, "--out", str(linked))
    assert code == 2 and "holds a symbolic link chunks" in err
    assert list(elsewhere.iterdir()) == []
