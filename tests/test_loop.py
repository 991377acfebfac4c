"""LoopSpec validation and the one map from control status to simulation status."""

import math

import pytest

from twr import LFBController, LFBGains, preset
from twr.controllers.base import ControlStatus
from twr.hardware.sensing import SensorModel
from twr.sim.loop import LoopSpec, SimStatus, sim_status

PARAMS = preset("paper")
LFB = LFBController(PARAMS, LFBGains(k1=30.0, kd=2.0, kv=0.5, kw=0.3))


def test_control_status_maps_to_simulation_status():
    assert sim_status(ControlStatus.OK) == SimStatus.COMPLETED
    assert sim_status(ControlStatus.SINGULAR) == SimStatus.SINGULAR
    assert sim_status(ControlStatus.NONFINITE) == SimStatus.NONFINITE
    assert list(sim_status([2, 0, 1])) == [SimStatus.NONFINITE, 0, SimStatus.SINGULAR]


def test_derived_grid_of_a_sampled_loop():
    spec = LoopSpec(PARAMS, LFB, t_final=2.0, dt=1e-3, control_period=0.01, record_every=10)
    assert (spec.n_steps, spec.hold_steps, spec.n_records) == (2000, 10, 201)
    assert spec.record_times[-1] == pytest.approx(2.0)
    assert LoopSpec(PARAMS, LFB, t_final=1.0).hold_steps is None


def test_spec_is_frozen():
    spec = LoopSpec(PARAMS, LFB, t_final=1.0)
    with pytest.raises(AttributeError):
        spec.dt = 2e-3


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (dict(t_final=0.0), "t_final must be a finite number > 0 s"),
        (dict(dt=math.inf), "dt must be a finite number > 0 s"),
        (dict(plant="segway"), "plant must be one of"),
        (dict(torque_limit=-1.0), "torque_limit must be a finite number > 0 N m"),
        (dict(speed_ref="fast"), "speed_ref must be a finite number"),
        (dict(record_every=1.5), "record_every must be an integer >= 1"),
        (dict(fall_angle=-0.1), "fall_angle must be a finite number > 0 rad"),
        (dict(control_period=0.0015), "control_period must be a positive multiple of dt"),
        (dict(sensor=SensorModel()), "sensor needs a sampled controller"),
        (
            dict(sensor="noisy", control_period=0.01),
            "sensor must be a twr.hardware.sensing.SensorModel",
        ),
    ],
)
def test_bad_fields_are_named(changes, message):
    with pytest.raises(ValueError, match=message):
        LoopSpec(**{"params": PARAMS, "controller": LFB, "t_final": 1.0, **changes})
