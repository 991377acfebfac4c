"""Wheel contact of the turning plant (twr.hardware.contact_turning) against the Newton-Euler
balances of the sympy model, the steady turn and its lift-off, and ``twr contact --yaw-rate``."""

import json
import math
import pathlib
import re

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from tolerances import EQUIVALENT_FORMULATIONS, QUOTED_LAST_DIGIT, SAME_FORMULA
from turning_model import SYM, W, Wd, cpsi, cth, model, spsi, sth, tL, tR, v, vd, w, wd
from twr import RobotParams, preset
from twr.cli import main
from twr.hardware import contact
from twr.hardware import contact_turning as C
from twr.plants import turning

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _balances(params, state, tau_l, tau_r):
    """The residuals (N, N m) of the whole robot's momentum and angular momentum balances
    (about the axle midpoint) and of each wheel's spin, with the module's forces and
    accelerations, from the sympy model's kinematics (an independent formulation)."""
    mdl = model()
    N, A, P = mdl.N, mdl.A, mdl.P
    r = SYM["r"]
    f = C.wheel_forces(params, state, tau_l, tau_r)
    floor = {
        "left": (mdl.CL.locatenew("KL", -r * N.z), f.traction_left, f.side_left, f.normal_left),
        "right": (mdl.CR.locatenew("KR", -r * N.z), f.traction_right, f.side_right, f.normal_right),
    }
    forces = {
        k: float(t) * A.x + float(s) * A.y + float(n) * N.z for k, (_, t, s, n) in floor.items()
    }
    parts = ((mdl.body, mdl.G), (mdl.left, mdl.CL), (mdl.right, mdl.CR))
    g = SYM["g"]
    linear = sum((b.mass * pt.acc(N) for b, pt in parts), 0 * N.x) - sum(forces.values(), 0 * N.x)
    linear += sum((b.mass * g * N.z for b, _ in parts), 0 * N.x)
    angular = sum(
        (
            pt.pos_from(P).cross(b.mass * pt.acc(N)) + b.angular_momentum(pt, N).dt(N)
            for b, pt in parts
        ),
        0 * N.x,
    )
    angular -= sum((k.pos_from(P).cross(forces[n]) for n, (k, *_) in floor.items()), 0 * N.x)
    angular += sum((pt.pos_from(P).cross(b.mass * g * N.z) for b, pt in parts), 0 * N.x)
    spins = [
        mdl.left.angular_momentum(mdl.CL, N).dt(N).dot(A.y)
        - tL
        - (floor["left"][0].pos_from(mdl.CL).cross(forces["left"])).dot(A.y),
        mdl.right.angular_momentum(mdl.CR, N).dt(N).dot(A.y)
        - tR
        - (floor["right"][0].pos_from(mdl.CR).cross(forces["right"])).dot(A.y),
    ]
    exprs = [linear.dot(a) for a in (A.x, A.y, A.z)] + [angular.dot(a) for a in (A.x, A.y, A.z)]
    vdot, thdd, psidd = (float(a) for a in turning.accelerations(params, state, tau_l, tau_r))
    th = float(state[turning.THETA])
    numbers = {SYM[k]: getattr(params, k) for k in SYM}
    numbers |= {v: state[turning.V], w: state[turning.THETADOT], W: state[turning.PSIDOT]}
    numbers |= {vd: vdot, wd: thdd, Wd: psidd, tL: tau_l, tR: tau_r}
    numbers |= {cth: math.cos(th), sth: math.sin(th), cpsi: math.cos(0.7), spsi: math.sin(0.7)}
    # any heading and wheel angles: the balances do not depend on them
    angles = {mdl.q[2]: 0.7, mdl.q[3]: th, mdl.q[4]: 0.3, mdl.q[5]: 0.6}
    out = []
    for e in exprs + spins:
        value = mdl.substitute(e).subs(numbers).subs(angles)
        out.append(float(value))
    return np.array(out)


def _states():
    rng = np.random.default_rng(1)
    for _ in range(3):
        x = rng.normal(size=6) * [1.0, 1.0, 0.4, 1.5, 1.0, 2.0]
        yield x, *rng.normal(size=2)
    yield np.array([0.0, 1.2, 0.0, 0.0, 0.0, 2.0]), 0.0, 0.0  # a steady turn


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_the_forces_satisfy_the_newton_euler_balances_of_the_sympy_model(name):
    params = preset(name)
    scale = (params.M + params.m) * params.g
    for state, tau_l, tau_r in _states():
        torque = params.torque_scale * np.array([tau_l, tau_r]) * 0.1
        residual = _balances(params, state, *torque)
        lever = max(params.l, params.d, params.r)
        assert np.max(np.abs(residual[:3])) <= EQUIVALENT_FORMULATIONS * scale, residual
        assert np.max(np.abs(residual[3:])) <= EQUIVALENT_FORMULATIONS * scale * lever, residual


def test_without_yaw_the_wheels_share_the_planar_forces():
    """psidot = 0 and equal torques: the wheels' sums are the planar contact forces of the
    reaction plant, each wheel half of them, no side force."""
    params = preset("paper")
    for theta, thetadot, torque in [(0.3, -0.5, 20.0), (-0.8, 1.5, -60.0)]:
        f = C.wheel_forces(params, [0.0, 0.7, theta, thetadot, 0.0, 0.0], torque / 2, torque / 2)
        f_t, f_n = contact.contact_forces(params, [0.0, 0.7, theta, thetadot], torque, "reaction")
        assert f.traction_left + f.traction_right == pytest.approx(f_t, rel=EQUIVALENT_FORMULATIONS)
        assert f.normal_left == pytest.approx(f_n / 2, rel=EQUIVALENT_FORMULATIONS)
        assert f.normal_right == pytest.approx(f_n / 2, rel=EQUIVALENT_FORMULATIONS)
        assert f.side_left == f.side_right == 0.0


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_a_straight_run_loads_each_wheel_with_half_the_weight(name):
    params = preset(name)
    turn = C.steady_turn(params, 1.5, 0.0)
    half = 0.5 * (params.M + params.m) * params.g
    assert turn.normal_force_inner_N == pytest.approx(half, rel=SAME_FORMULA)
    assert turn.normal_force_outer_N == pytest.approx(half, rel=SAME_FORMULA)
    assert turn.side_friction_demand == 0.0


@pytest.mark.parametrize("name", ["paper", "hobby"])
@pytest.mark.parametrize("speed", [0.5, -1.0, 2.0])
def test_the_steady_turn_and_its_mirror(name, speed):
    params = preset(name)
    rate = 0.6 * C.liftoff_turn_rate(params, speed)
    turn, mirror = C.steady_turn(params, speed, rate), C.steady_turn(params, speed, -rate)
    assert {turn.inner_wheel, mirror.inner_wheel} == {"left", "right"}
    assert turn.inner_wheel == ("left" if speed * rate > 0 else "right")
    for key in ("normal_force_inner_N", "normal_force_outer_N", "side_friction_demand"):
        assert getattr(mirror, key) == pytest.approx(getattr(turn, key), rel=SAME_FORMULA)
    assert turn.normal_force_inner_N < turn.normal_force_outer_N
    # the turn holds itself: every acceleration is zero under the torques it names
    state = np.array([0.0, speed, turn.pitch_rad, 0.0, 0.0, rate])
    acc = turning.accelerations(params, state, turn.tau_left_Nm, turn.tau_right_Nm)
    assert np.max(np.abs(acc)) <= SAME_FORMULA
    # the centripetal force (M + m) V W is the floor's side force: mu >= |V W| / g
    assert turn.side_force_N == pytest.approx(
        (params.M + params.m) * speed * rate, rel=SAME_FORMULA
    )
    assert turn.side_friction_demand == pytest.approx(
        abs(speed * rate) / params.g, rel=SAME_FORMULA
    )
    # the wheels' forces mirror: the left wheel of one is the right wheel of the other
    f = C.wheel_forces(params, state, 0.0, 0.0)
    g = C.wheel_forces(params, state * [1, 1, 1, 1, 1, -1], 0.0, 0.0)
    assert g.normal_left == pytest.approx(f.normal_right, rel=SAME_FORMULA)
    assert g.side_left == pytest.approx(-f.side_right, rel=SAME_FORMULA)


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_at_the_liftoff_rate_the_inner_wheel_carries_nothing(name):
    params = preset(name)
    weight = (params.M + params.m) * params.g
    for speed in (0.5, 2.0):
        rate = C.liftoff_turn_rate(params, speed)
        f = C.wheel_forces(params, [0.0, speed, 0.0, 0.0, 0.0, rate], 0.0, 0.0)
        assert abs(float(f.normal_left)) <= SAME_FORMULA * weight
        assert float(f.normal_right) == pytest.approx(weight, rel=SAME_FORMULA)
        below = C.steady_turn(params, speed, rate * (1 - 1e-6))
        assert 0.0 < below.normal_force_inner_N <= 1e-5 * weight
        with pytest.raises(ValueError, match=r"yaw_rate must be in \(-.*lifts off"):
            C.steady_turn(params, speed, rate)
    assert C.liftoff_turn_rate(params, 0.0) == math.inf


def test_a_body_wider_in_yaw_has_a_tilted_steady_turn():
    """M l^2 + Ixx < Izz: besides the upright, cos theta = -M l (g + r W^2) / (k W^2) is a
    steady turn too, held by T = -r M l s W^2 (every acceleration zero)."""
    params = RobotParams(M=1.0, m=0.1, I=1e-3, Ip=0.02, l=0.02, r=0.05, g=9.81,
                         d=0.2, Ixx=0.005, Izz=0.05, Iwd=1e-4)  # fmt: skip
    rate, speed = 30.0, 0.0
    pitches = C.steady_turn_pitches(params, rate)
    assert pitches[0] == 0.0 and len(pitches) == 3
    for theta in pitches[1:]:
        s = math.sin(theta)
        total = -params.r * params.M * params.l * s * rate**2
        state = [0.0, speed, theta, 0.0, 0.0, rate]
        acc = turning.accelerations(params, state, total / 2, total / 2)
        assert np.max(np.abs(acc)) <= EQUIVALENT_FORMULATIONS * rate**2
    assert C.steady_turn_pitches(preset("paper"), 50.0) == (0.0,)


def test_a_planar_robot_is_refused_by_name():
    params = RobotParams(**preset("paper").to_dict())
    with pytest.raises(ValueError, match=r"the steady turn needs the turning parameters"):
        C.steady_turn(params, 1.0, 1.0)


def _cli(capsys, *argv):
    code = main(["contact", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


KEYS = {
    "normal_force_inner_N",
    "normal_force_outer_N",
    "side_friction_demand",
    "liftoff_turn_rate_rad_s",
    "pitch_rad",
    "pitch_deg",
    "traction_demand_inner",
    "traction_demand_outer",
}


@pytest.mark.parametrize("preset_name", ["paper", "hobby"])
def test_contact_turn_json_is_the_api(capsys, preset_name):
    code, out, _ = _cli(
        capsys, "--preset", preset_name, "--speed", "1.5", "--yaw-rate", "2", "--json"
    )
    data = json.loads(out)
    assert code == 0 and KEYS <= set(data)
    turn = C.steady_turn(preset(preset_name), 1.5, 2.0)
    for key, value in turn.to_dict().items():
        assert data[key] == (
            pytest.approx(value, rel=SAME_FORMULA) if isinstance(value, float) else value
        )
    code, out, _ = _cli(
        capsys, "--preset", preset_name, "--speed", "1.5", "--yaw-rate", "-2", "--json"
    )
    mirror = json.loads(out)
    assert mirror["inner_wheel"] != data["inner_wheel"]
    assert mirror["normal_force_inner_N"] == pytest.approx(
        data["normal_force_inner_N"], rel=SAME_FORMULA
    )
    code, out, _ = _cli(capsys, "--preset", preset_name, "--speed", "1.5", "--yaw-rate", "2")
    assert code == 0 and "inner (left) wheel" in out and "lifts off at" in out


def test_contact_turn_from_a_robot_file(capsys, tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('base = "hobby"\nd = 0.15\n')
    code, out, _ = _cli(capsys, "--file", str(path), "--speed", "1", "--yaw-rate", "1", "--json")
    expected = C.liftoff_turn_rate(preset("hobby").replace(d=0.15), 1.0)
    assert code == 0 and json.loads(out)["liftoff_turn_rate_rad_s"] == pytest.approx(expected)
    path.write_text("".join(f"{k} = {v}\n" for k, v in preset("hobby").to_dict().items()))
    code, _, err = _cli(capsys, "--file", str(path), "--speed", "1", "--yaw-rate", "1")
    assert code == 2 and "needs the turning parameters ['d', 'Ixx', 'Izz', 'Iwd']" in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--speed", "1", "--yaw-rate", "7"], r"--yaw-rate must be in \(-6\.3\d+, 6\.3\d+\) rad/s"),
        (["--speed", "nan", "--yaw-rate", "1"], r"--speed: must be in \(-50, 50\) m/s"),
        (["--speed", "1", "--yaw-rate", "inf"], r"--yaw-rate: must be in \(-100, 100\) rad/s"),
        (["--yaw-rate", "1"], "needs both --speed"),
        (["--speed", "1"], "needs both --speed"),
        (["--speed", "1", "--yaw-rate", "1", "--pitch0", "5"], "--pitch0 is the friction bound"),
        (["--speed", "1", "--yaw-rate", "1", "--plant", "paper"], "--plant paper has no 3-D"),
        ([], r"give --pitch0 DEG .* or --speed V --yaw-rate W"),
    ],
)
def test_contact_turn_bad_input_is_one_line(capsys, argv, message):
    try:
        code, _, err = _cli(capsys, *argv)
    except SystemExit as exc:  # argparse's own errors
        code, err = exc.code, capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert re.search(message, err), err


def test_contact_without_a_turn_is_the_planar_bound(capsys):
    code, out, _ = _cli(capsys, "--plant", "reaction", "--pitch0", "60", "--json")
    data = json.loads(out)
    assert code == 0 and "side_friction_demand" not in data
    expected = contact.mu_lower_bound(preset("paper"), math.radians(60.0), "reaction")
    assert data["mu_lower_bound"] == pytest.approx(expected, rel=SAME_FORMULA)


def _matches_quote(quoted: str, value: float) -> bool:
    decimals = len(quoted.split(".")[1]) if "." in quoted else 0
    return abs(float(quoted) - value) <= QUOTED_LAST_DIGIT * 10.0**-decimals


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_the_figures_docs_turning_quotes(name):
    """The table of docs/turning.md, section 5, and the yaw input gains of section 3."""
    text = re.sub(r"\s+", " ", (ROOT / "docs" / "turning.md").read_text())
    num = r"([\d.]+)"
    row = re.search(
        rf"\| {name} \| {num} \| {num} rad/s \| {num} \| {num} N, {num} N, {num} \|", text
    )
    assert row, f"docs/turning.md has no row for {name}"
    params = preset(name)
    lever = (params.M + params.m) * params.r + params.M * params.l + params.I / params.r
    turn = C.steady_turn(params, 1.0, 2.0)
    computed = [
        lever,
        C.liftoff_turn_rate(params, 1.0),
        (params.M + params.m) * params.d / lever,
        turn.normal_force_inner_N,
        turn.normal_force_outer_N,
        turn.side_friction_demand,
    ]
    for quoted, value in zip(row.groups(), computed, strict=True):
        assert _matches_quote(quoted, value), (quoted, value)
    gain = re.search(rf"b_ψ is {num} rad/s² per N m for the paper's robot \(J\(0\) = {num} kg m²\) "
                     rf"and {num} for the hobby robot \(J\(0\) = {num} kg m²\)", text)  # fmt: skip
    assert gain
    at = {"paper": gain.groups()[:2], "hobby": gain.groups()[2:]}[name]
    _, B = turning.linearise(params)
    assert _matches_quote(at[0], B[turning.PSIDOT, 1])
    assert _matches_quote(at[1], turning.yaw_inertia(params, 0.0))


def test_the_steady_turn_solves_the_symbolic_balances():
    """Symbolically, in every parameter: the upright steady turn (V, W, all accelerations 0)
    in the sympy model's force and moment balances gives S = (M + m) V W, N_L + N_R = (M + m) g
    and N_L - N_R = -V W K / d with K = (M + m) r + M l + I/r; N_L = 0 at the module's lift-off
    rate (its function evaluated on the symbols)."""
    mdl = model()
    N, A, P = mdl.N, mdl.A, mdl.P
    r, g, d = SYM["r"], SYM["g"], SYM["d"]
    V = sp.Symbol("V", positive=True)
    FL, FR, SL, SR, NL, NR = sp.symbols("F_L F_R S_L S_R N_L N_R", real=True)
    floor = [
        (mdl.CL.locatenew("KL", -r * N.z), FL * A.x + SL * A.y + NL * N.z),
        (mdl.CR.locatenew("KR", -r * N.z), FR * A.x + SR * A.y + NR * N.z),
    ]
    parts = ((mdl.body, mdl.G), (mdl.left, mdl.CL), (mdl.right, mdl.CR))
    zero = 0 * N.x
    linear = sum((b.mass * (pt.acc(N) + g * N.z) for b, pt in parts), zero)
    linear -= sum((f for _, f in floor), zero)
    angular = sum(
        (
            pt.pos_from(P).cross(b.mass * (pt.acc(N) + g * N.z)) + b.angular_momentum(pt, N).dt(N)
            for b, pt in parts
        ),
        zero,
    )
    angular -= sum((k.pos_from(P).cross(f) for k, f in floor), zero)
    steady = {v: V, w: 0, vd: 0, wd: 0, Wd: 0, cth: 1, sth: 0}
    equations = [
        sp.expand(sp.expand(mdl.substitute(e.dot(a)).subs(steady)).subs(cpsi**2, 1 - spsi**2))
        for e, a in ((linear, A.y), (linear, N.z), (angular, A.x))
    ]
    total = sp.Symbol("S")
    equations[0] = equations[0].subs(SL, total - SR)
    equations[2] = equations[2].subs(SL, total - SR)
    sol = sp.solve(equations, [total, NL, NR], dict=True)[0]
    M, m, I, l = SYM["M"], SYM["m"], SYM["I"], SYM["l"]
    K = (M + m) * r + M * l + I / r
    assert sp.simplify(sol[total] - (M + m) * V * W) == 0
    assert sp.simplify(sol[NL] + sol[NR] - (M + m) * g) == 0
    assert sp.simplify(sol[NL] - sol[NR] + V * W * K / d) == 0
    params = type("Symbolic", (), {**SYM, "require_turning": lambda self, user: None})()
    rate = C.liftoff_turn_rate(params, 2.0)  # V = 2 m/s
    assert sp.simplify(sp.nsimplify(sol[NL].subs({V: 2, W: rate}))) == 0


def test_a_run_that_turns_ever_tighter_lifts_its_inner_wheel_at_the_liftoff_rate():
    """A DOP853 run of the turning plant whose motors spin it up to the left (tau_R > tau_L,
    T = 0) at speed: upright and with T = 0 it stays upright at constant speed, so its inner
    (left) wheel leaves the floor at the first sample past the upright lift-off rate, and
    only that wheel."""
    params = preset("hobby")
    speed = 1.0
    limit = C.liftoff_turn_rate(params, speed)
    x0 = np.array([0.0, speed, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    delta = 0.02  # N m: tau_R - tau_L

    def rhs(_t, x):
        return turning.derivatives(params, x, -delta / 2, delta / 2)

    run = solve_ivp(rhs, (0.0, 3.0), x0, method="DOP853", rtol=1e-10, atol=1e-10, max_step=1e-3)
    summary = C.contact_summary(params, run.t, run.y.T, -delta / 2, delta / 2)
    rates = run.y[turning.PSIDOT]
    assert rates[-1] > limit and np.all(run.y[turning.THETA] == 0.0)
    assert summary["lifted_off"] and summary["min_normal_force_left_N"] <= 0.0
    assert summary["min_normal_force_right_N"] > 0.0 and summary["peak_friction_demand"] == math.inf
    first = int(np.argmax(run.t >= summary["liftoff_time_s"]))
    assert rates[first - 1] < limit <= rates[first]
    calm = C.contact_summary(params, run.t[:first], run.y.T[:first], -delta / 2, delta / 2)
    assert not calm["lifted_off"] and math.isnan(calm["liftoff_time_s"])
    assert calm["min_normal_force_left_N"] > 0.0
    assert calm["peak_side_friction_demand"] == pytest.approx(
        speed * rates[first - 1] / params.g, rel=SAME_FORMULA
    )
