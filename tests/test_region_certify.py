"""`twr region --controller lqr --certify sos`: the JSON keys, the plot, and its bad input."""

import json

import pytest

from tools import run_cli


@pytest.mark.slow
def test_lqr_sos_json_and_plot(capsys, tmp_path):
    plot = tmp_path / "sos.png"
    code, out, _ = run_cli(
        capsys, "region", "--controller", "lqr", "--certify", "sos", "--degree", "2",
        "--json", "--plot", str(plot), "--roa", "6",
    )  # fmt: skip
    assert code == 0
    data = json.loads(out)
    keys = {"certified_tilt_deg", "certified_fraction_of_empirical", "verified_by_sampling",
            "solver", "solve_time_s"}  # fmt: skip
    assert keys <= set(data)
    assert data["solver"] == "clarabel" and data["solve_time_s"] > 0
    assert data["verified_by_sampling"] is True and data["verified"] is True
    assert 0 < data["certified_tilt_deg"] < 90
    assert 0 < data["certified_fraction_of_empirical"] <= 1
    # No state of the empirical grid inside the certified set fails.
    assert data["comparison"]["certified_failed"] == 0
    assert data["comparison"]["certified_grid_states"] > 0
    assert plot.stat().st_size > 0 and data["plot"] == str(plot)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--certify", "sos"], "--certify needs --controller lqr"),
        (["--torque-limit", "50"], "--torque-limit needs --controller lqr"),
        (
            ["--controller", "lqr", "--certify", "sos", "--torque-limit", "-1"],
            "--torque-limit: must be in (0, inf) N m",
        ),
        (["--controller", "lqr"], "--controller lqr needs --certify sos"),
        (["--controller", "lqr", "--certify", "sos", "--degree", "4"], "--degree must be one of"),
        (["--controller", "lqr", "--certify", "sos", "--k1", "4"], "--k1 is for --controller lfb"),
        (["--q", "1,1,1"], "--q is for --controller lqr"),
        (["--controller", "lqr", "--certify", "sos", "--solver", "mosek"], "--solver"),
    ],
)
def test_bad_certify_options_are_one_line(capsys, args, needle):
    code, _, err = run_cli(capsys, "region", *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
