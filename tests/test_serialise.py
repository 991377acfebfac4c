"""JSON for results: NaN and inf become null, numpy values plain numbers, and null comes back
as NaN."""

import json
import math

import numpy as np
import pytest

from twr.util.serialise import jsonable, nan_for_null, read_json, value_text, write_json


def test_values_become_strict_json():
    value = {"a": np.float64(1.5), "b": [np.int8(3), math.nan], "c": np.array([1.0, np.inf])}
    assert jsonable(value) == {"a": 1.5, "b": [3, None], "c": [1.0, None]}
    json.dumps(jsonable(value), allow_nan=False)  # raises on any NaN left


def test_round_trip_turns_null_back_into_nan(tmp_path):
    path = tmp_path / "m.json"
    write_json(path, {"settling_s": math.nan, "peak": [2.0, math.inf], "name": "E1"})
    back = read_json(path)
    assert math.isnan(back["settling_s"]) and back["peak"][0] == 2.0
    assert math.isnan(back["peak"][1]) and back["name"] == "E1"
    nested = nan_for_null([None, {"x": None, "y": 1}])
    assert math.isnan(nested[0]) and math.isnan(nested[1]["x"]) and nested[1]["y"] == 1


def test_floats_are_written_without_representation_noise():
    import json as _json

    from tolerances import JSON_DIGITS
    from twr.util.serialise import dumps

    values = [86 * 0.001, 40.0 - 1.4e-14, 0.1 + 0.2, 1.0 / 3.0, 6.02214076e23, -2.5e-300]
    text = dumps(values, indent=None)
    assert text.startswith("[0.086, 40.0, 0.3, 0.333333333333333, ")
    back = _json.loads(text)
    assert all(abs(b - v) <= JSON_DIGITS * abs(v) for b, v in zip(back, values, strict=True))


def test_json_digits_is_the_rounding_of_fifteen_digits():
    """Half a unit of the 15th digit is 5e-15 relative for a leading digit 1: the tolerance is
    that bound, and values in [1, 2) come near it (a check at 1e-15 fails on some of them)."""
    import json as _json

    from tolerances import JSON_DIGITS
    from twr.util.serialise import dumps

    values = np.random.default_rng(7).uniform(1.0, 2.0, 20000).tolist()
    back = _json.loads(dumps(values, indent=None))
    worst = max(abs(b - v) / v for b, v in zip(back, values, strict=True))
    assert JSON_DIGITS / 2 < worst <= JSON_DIGITS


@pytest.mark.parametrize(
    ("value", "key", "text"),
    [
        (float("nan"), "loop_settling_time_s", "not settled"),
        (float("nan"), "peak_torque_Nm", "none"),
        (None, "gain_margin_db", "none"),
        (float("inf"), "upper_gain_margin_db", "none"),
        (np.float64(2.5), "peak_torque_Nm", "2.5 N m"),
        (True, "matched", "True"),
    ],
)
def test_value_text_never_prints_nan(value, key, text):
    unit = " N m" if text.endswith("N m") else ""
    assert value_text(value, ".3g", key, unit) == text
