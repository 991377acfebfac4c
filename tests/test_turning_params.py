"""The turning model's parameters (d, Ixx, Izz, Iwd): validation, presets, robot files, and the
planar view that does not see them."""

import json
import math
import pathlib
import re

import pytest

from twr import RobotParams, load_params, preset, save_params
from twr.cli import main
from twr.params import TURNING_FIELDS

PLANAR = dict(M=43.0, m=2.80, I=0.09, Ip=1.30, l=0.19, r=0.20, g=9.81)
TURNING = dict(d=0.25, Ixx=1.73, Izz=0.717, Iwd=0.028)


@pytest.mark.parametrize("field", TURNING_FIELDS)
@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan, math.inf, "wide", True, 1.0e6])
def test_every_bad_turning_value_names_the_field_its_unit_and_range(field, bad):
    with pytest.raises(ValueError) as err:
        RobotParams(**PLANAR, **{**TURNING, field: bad})
    spec = RobotParams.field_specs(turning=True)[field]
    text = str(err.value)
    assert text.startswith(f"{field} (") and spec["unit"] in text
    assert f"({spec['low']:g}, {spec['high']:g}]" in text


def test_a_planar_robot_has_no_turning_values_and_the_turning_model_names_them():
    p = RobotParams(**PLANAR)
    assert p.turning_values() == dict.fromkeys(TURNING_FIELDS)
    with pytest.raises(ValueError, match=r"the turning plant needs .*\['d', 'Ixx', 'Izz', 'Iwd'\]"):
        p.require_turning("the turning plant")
    with pytest.raises(ValueError, match=r"\['Izz'\].*Izz in kg m\^2"):
        RobotParams(**PLANAR, d=0.2, Ixx=1.0, Iwd=0.01).require_turning("x")


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_presets_have_turning_values_and_their_planar_view_is_unchanged(name):
    p = preset(name)
    p.require_turning("test")
    assert set(p.to_dict()) == set(PLANAR)
    assert set(p.to_dict(turning=True)) == set(PLANAR) | set(TURNING_FIELDS)
    assert set(RobotParams.field_specs()) == set(PLANAR)
    assert set(RobotParams.field_specs(turning=True)) == set(PLANAR) | set(TURNING_FIELDS)
    # a body is not thinner than its wheels' track in roll: the roll inertia includes the
    # pitch plane's height, so Ixx exceeds the yaw inertia for both upright bodies
    assert p.Ixx > p.Izz
    # wheels as uniform discs: the diameter inertia is a quarter of m r^2
    assert math.isclose(p.Iwd, p.m * p.r**2 / 4.0, rel_tol=1e-9)


def test_replace_keeps_the_turning_values():
    p = preset("hobby").replace(M=1.5)
    assert p.turning_values() == preset("hobby").turning_values()
    assert preset("hobby").replace(d=0.12).d == 0.12


def test_robot_files_take_the_turning_keys(tmp_path):
    path = tmp_path / "robot.toml"
    keys = "".join(f"{k} = {v}\n" for k, v in {**PLANAR, **TURNING}.items())
    path.write_text("[robot]\n" + keys)
    loaded = load_params(path)
    assert loaded == RobotParams(**PLANAR) and loaded.turning_values() == TURNING
    # a planar file loads as before, without them
    path.write_text("[robot]\n" + "".join(f"{k} = {v}\n" for k, v in PLANAR.items()))
    assert load_params(path).turning_values() == dict.fromkeys(TURNING_FIELDS)
    # a preset's turning values come with its base, and a key changes one of them
    path.write_text('base = "hobby"\nIzz = 0.003\n')
    loaded = load_params(path)
    assert loaded.turning_values() == {**preset("hobby").turning_values(), "Izz": 0.003}


def test_a_bad_turning_key_in_a_robot_file_names_the_key_and_range(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('base = "paper"\nd = -0.2\n')
    with pytest.raises(
        ValueError, match=r"robot\.toml: d \(half the track width.*\(0\.001, 100\] m"
    ):
        load_params(path)
    path.write_text('base = "paper"\nIwd = "heavy"\n')
    with pytest.raises(ValueError, match=r"robot\.toml: Iwd \(.*kg m\^2.*got 'heavy'"):
        load_params(path)


@pytest.mark.parametrize("params", [preset("hobby"), RobotParams(**PLANAR, d=0.3, Iwd=0.02)])
def test_toml_round_trip_with_turning_values(tmp_path, params):
    path = tmp_path / "robot.toml"
    save_params(params, path)
    loaded = load_params(path)
    assert loaded == params and loaded.turning_values() == params.turning_values()


def test_equality_is_that_of_the_planar_parameters():
    """Equality and hash are the planar seven's (what to_dict() rebuilds), not the turning
    fields: the planar callers that rebuild a robot from to_dict() keep finding it equal."""
    p = preset("paper")
    assert RobotParams(**p.to_dict()) == p and hash(RobotParams(**p.to_dict())) == hash(p)
    assert p.replace(d=0.3) == p and p.replace(d=0.3).turning_values() != p.turning_values()


def test_the_build_guides_robot_file_has_the_hobby_robots_turning_values():
    """docs/build-a-robot.md's robot file is the hobby preset's robot: its turning keys too."""
    doc = pathlib.Path(__file__).resolve().parents[1] / "docs" / "build-a-robot.md"
    (block,) = re.findall(r"```toml\n(.*?)```", doc.read_text(), re.S)
    values = dict(re.findall(r"^(d|Ixx|Izz|Iwd) = ([\d.e-]+)", block, re.M))
    assert {k: float(v) for k, v in values.items()} == preset("hobby").turning_values()


def test_twr_params_shows_the_turning_values_the_robot_has(capsys, tmp_path):
    assert main(["params", "--preset", "hobby", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["turning"] == preset("hobby").turning_values()
    assert set(data["params"]) == set(PLANAR)
    path = tmp_path / "robot.toml"
    path.write_text("".join(f"{k} = {v}\n" for k, v in PLANAR.items()) + "d = 0.3\n")
    assert main(["params", "--file", str(path)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^d +0\.3 +m +half the track width", out, re.M)
    assert not re.search(r"^(Ixx|Izz|Iwd) ", out, re.M)
    assert main(["params", "--file", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["turning"] == {
        **dict.fromkeys(TURNING_FIELDS),
        "d": 0.3,
    }
