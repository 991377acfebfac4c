"""Plant registry: the paper's plant by name, a clear error for unknown names, and engines
that integrate the plant named in the spec."""

import dataclasses
import math

import numpy as np
import pytest

from tolerances import MEASURABLE_CHANGE, RK4_VS_REFERENCE, SAME_FORMULA
from twr import LFBController, LFBGains, plants, preset, simulate
from twr.plants import model, paper

PARAMS = preset("paper")
LFB = LFBController(PARAMS, LFBGains(k1=30.0, kd=2.0, kv=0.5, kw=0.3))
START = [0.0, 0.0, math.radians(20.0), 0.0]
#: Same robot on a planet with 5 % more gravity: a plant the paper's model with other params
#: computes independently, so a test can tell whether an engine used the registered function.
HEAVY = dataclasses.replace(PARAMS, g=1.05 * PARAMS.g)


def _heavy_accelerations(params, theta, thetadot, torque):
    """The paper's plant with g scaled by 1.05 (a stand-in for a second plant model)."""
    return paper.accelerations(
        dataclasses.replace(params, g=1.05 * params.g), theta, thetadot, torque
    )


@pytest.fixture
def heavy_plant(monkeypatch):
    plant = plants.Plant(name="heavy", summary="g x 1.05", accelerations=_heavy_accelerations)
    monkeypatch.setitem(plants.PLANTS, "heavy", plant)
    return "heavy"


def test_paper_plant_is_registered_and_re_exported_by_model():
    assert plants.get_plant("paper").accelerations is paper.accelerations is model.accelerations
    assert plants.get_plant(plants.PAPER) is plants.PAPER


def test_unknown_plant_names_the_known_ones():
    with pytest.raises(ValueError, match=r"plant must be one of \['paper'.*got 'cart'"):
        plants.get_plant("cart")


@pytest.mark.parametrize("method", ["rk4", "reference"])
def test_engines_integrate_the_plant_of_the_spec(heavy_plant, method):
    kw = dict(controller=LFB, initial_state=START, t_final=1.0, method=method,
              engine="numpy" if method == "rk4" else "auto")  # fmt: skip
    named = simulate(params=PARAMS, plant=heavy_plant, **kw)
    direct = simulate(params=HEAVY, **kw)
    default = simulate(params=PARAMS, **kw)
    assert named.meta["plant"] == "heavy"
    tol = SAME_FORMULA if method == "rk4" else RK4_VS_REFERENCE
    assert named.status == direct.status == default.status == 0
    np.testing.assert_allclose(named.state, direct.state, rtol=0, atol=tol)
    assert np.max(np.abs(named.state - default.state)) > MEASURABLE_CHANGE


def test_c_engine_refuses_a_plant_it_does_not_implement(heavy_plant):
    kw = dict(params=PARAMS, controller=LFB, initial_state=START, t_final=0.1, plant=heavy_plant)
    with pytest.raises(ValueError, match="engine='c' implements the plants"):
        simulate(engine="c", **kw)
    assert simulate(engine="auto", **kw).meta["engine"] == "numpy"
