"""Coulomb slip of the wheels: the closed loop past the friction bound (docs/reaction-plant.md,
section 8).

While the wheels stick, the plant is the no-slip model (x, theta) of :mod:`twr.plants.model` or
:mod:`twr.plants.reaction`. When the traction it needs exceeds mu F_n the wheels slip and their
absolute angle phi becomes its own degree of freedom; Lagrange's equations in (x, theta, phi)
with the floor's force F_t on the contact point::

    (M + m) xddot + M l c thetaddot - M l s thetadot^2 = F_t
    M l c xddot + (M l^2 + Ip) thetaddot - M g l s    = -eps T    (eps = 1 reaction, 0 paper)
    I phiddot                                          = T - r F_t
    F_t = -sign(v_s) mu F_n,  v_s = xdot - r phidot (slip speed of the contact point),
    F_n = (M + m) g - M l (s thetaddot + c thetadot^2).

The wheels stick again when v_s reaches zero and the no-slip traction fits in the friction
cone. Each phase is integrated by DOP853 up to its switching event. The controller sees the
true speed xdot or, with ``speed_from="encoder"``, the wheel speed r phidot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from twr.hardware.contact import accelerations_of, contact_forces
from twr.params import RobotParams, finite_real, real_array, whole_number
from twr.plants import Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT, X
from twr.sim.loop import ATOL_RANGE, RTOL_RANGE

__all__ = ["PHI", "PHIDOT", "SlipRun", "slip_accelerations", "run_slip", "energy_with_spin"]

#: Extra state entries of the slip model: absolute wheel angle (rad, + rolling forward) and
#: its rate (rad/s), after the four of the state layout.
PHI, PHIDOT = 4, 5
#: Final |theta| (deg) below which a completed run counts as recovered (as twr.sim.mujoco).
_RECOVERED_PITCH_DEG = 2.0


def slip_accelerations(
    params: RobotParams, state6, torque: float, mu: float, sign: float, plant: str | Plant
):
    """(xddot, thetaddot, phiddot, F_t, F_n) while slipping with sign(v_s) = ``sign``; the
    plant's body feels -eps T (:attr:`twr.plants.Plant.body_reaction`), a plant of another
    form is refused by name."""
    state6 = real_array(state6, "state6", last=6, finite=False)
    torque = finite_real(torque, "torque", "N m", low=-MAX_TORQUE_NM, high=MAX_TORQUE_NM)
    mu = finite_real(mu, "mu", positive=True, high=100.0)
    if finite_real(sign, "sign") not in (-1.0, 1.0):
        raise ValueError(f"sign must be one of -1, 1 (the sign of the slip speed); got {sign!r}")
    M, m, I, Ip, l, r, g = params.M, params.m, params.I, params.Ip, params.l, params.r, params.g
    th, thd = state6[THETA], state6[THETADOT]
    s, c = math.sin(th), math.cos(th)
    eps = _body_reaction(plant)
    k = sign * mu
    # F_t = -k F_n with F_n = (M+m) g - M l (s thdd + c thd^2), moved to the left
    a11, a12 = M + m, M * l * c - k * M * l * s
    b1 = M * l * s * thd * thd - k * ((M + m) * g - M * l * c * thd * thd)
    a21, a22 = M * l * c, M * l * l + Ip
    b2 = M * g * l * s - eps * torque
    det = a11 * a22 - a12 * a21
    xdd = (b1 * a22 - a12 * b2) / det
    thdd = (a11 * b2 - a21 * b1) / det
    f_n = (M + m) * g - M * l * (s * thdd + c * thd * thd)
    f_t = -k * f_n
    return xdd, thdd, (torque - r * f_t) / I, f_t, f_n


def _body_reaction(plant: str | Plant) -> float:
    plant = get_plant(plant)
    plant.require("body_reaction", "the slip model")
    return plant.body_reaction


def energy_with_spin(params: RobotParams, state6) -> np.ndarray:
    """Mechanical energy (J) with the wheels' spin as its own term, 1/2 I phidot^2 (equal to
    :func:`twr.plants.model.energy` while the wheels roll, phidot = xdot/r)."""
    M, m, I, Ip, l, g = params.M, params.m, params.I, params.Ip, params.l, params.g
    y = real_array(state6, "state6", last=6, finite=False)
    xd, th, thd, phd = y[..., XDOT], y[..., THETA], y[..., THETADOT], y[..., PHIDOT]
    kinetic = (
        0.5 * (M + m) * xd**2
        + M * l * np.cos(th) * xd * thd
        + 0.5 * (M * l * l + Ip) * thd**2
        + 0.5 * I * phd**2
    )
    return kinetic + M * g * l * np.cos(th)


@dataclass
class SlipRun:
    """Result of :func:`run_slip`: samples (t s, 6-vector states, torque N m, sticking flag,
    F_t and F_n in N) and the summary keys ``status``, ``recovered``, ``max_slip_m``,
    ``peak_friction_demand``, ``slip_time_s``."""

    t: np.ndarray
    state: np.ndarray
    torque: np.ndarray
    sticking: np.ndarray
    traction_N: np.ndarray
    normal_N: np.ndarray
    status: str
    summary: dict = field(default_factory=dict)


#: Largest torque of the slip model, N m: beyond any motor, and far below where its products
#: overflow.
MAX_TORQUE_NM = 1e12
#: Bounds of a run with slip: its horizon (s), its samples and its stick/slip switches.
MAX_T_FINAL_S, MAX_SAMPLES, MAX_SWITCHES = 1e4, 10**7, 10**6


def run_slip(
    params: RobotParams,
    controller,
    *,
    plant: str | Plant,
    mu: float,
    initial_state,
    t_final: float,
    speed_ref: float = 0.0,
    speed_from: str = "true",
    fall_angle: float = math.pi / 2,
    sample_dt: float = 1e-3,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    max_switches: int = 10_000,
) -> SlipRun:
    """Closed loop with Coulomb slip from ``initial_state`` (x, xdot, theta, thetadot; the
    wheels rolling) for ``t_final`` s. Status: "completed", "fell", "lifted_off" (F_n <= 0)
    or "chattering" (more than ``max_switches`` stick/slip switches)."""
    plant = get_plant(plant)
    _body_reaction(plant)
    mu = finite_real(mu, "mu (wheel-floor friction coefficient)", positive=True, high=100.0)
    initial_state = real_array(initial_state, "initial_state")
    if initial_state.shape != (4,):
        raise ValueError(f"initial_state must have shape (4,); got {initial_state.shape}")
    t_final = finite_real(t_final, "t_final", "s", positive=True, high=MAX_T_FINAL_S)
    sample_dt = finite_real(sample_dt, "sample_dt", "s", positive=True, high=t_final)
    if t_final / sample_dt > MAX_SAMPLES:
        raise ValueError(
            f"sample_dt must keep t_final / sample_dt at most {MAX_SAMPLES:.0e} samples; "
            f"got {sample_dt:g} s"
        )
    speed_ref = finite_real(speed_ref, "speed_ref", "m/s")
    fall_angle = finite_real(fall_angle, "fall_angle", "rad", positive=True, high=math.pi)
    rtol = finite_real(rtol, "rtol", low=RTOL_RANGE[0], high=RTOL_RANGE[1])
    # atol > 0: a state crossing 0 at a pure relative tolerance shrinks the step without end
    atol = finite_real(atol, "atol", positive=True, high=ATOL_RANGE[1])
    max_switches = whole_number(max_switches, "max_switches", low=1, high=MAX_SWITCHES)
    if speed_from not in ("true", "encoder"):
        raise ValueError(f"speed_from must be 'true' or 'encoder'; got {speed_from!r}")
    loop = _SlipLoop(params, controller, plant, mu, speed_ref, speed_from, fall_angle)
    solver = dict(method="DOP853", rtol=rtol, atol=atol, dense_output=True)
    phases = _phases(loop, initial_state, t_final, sample_dt, solver, max_switches)
    t_all, y_all, stick_all = (np.concatenate(c, axis=-1) for c in phases.samples)
    y_all = y_all.T
    torque, f_t, f_n = _forces(loop, y_all, stick_all, phases.sign)
    _, step_y, step_stick = (np.concatenate(c, axis=-1) for c in phases.steps)
    _, step_f_t, step_f_n = _forces(loop, step_y.T, step_stick, phases.sign)
    summary = _summary(params, phases, y_all, step_y.T, step_f_t, step_f_n)
    return SlipRun(t_all, y_all, torque, stick_all, f_t, f_n, phases.status, summary)


class _SlipLoop:
    """The closed loop of :func:`run_slip`: the torque the law gives at a 6-state, the
    right-hand sides and switching events of the sticking and slipping phases."""

    def __init__(self, params, controller, plant, mu, speed_ref, speed_from, fall_angle):
        self.params, self.controller, self.plant, self.mu = params, controller, plant, mu
        self.speed_ref, self.speed_from, self.fall_angle = speed_ref, speed_from, fall_angle
        self.r = params.r
        self.accel = accelerations_of(plant)

    def torque_of(self, y):
        seen = np.array(y[:4], dtype=float)
        if self.speed_from == "encoder":
            seen[XDOT] = self.r * y[PHIDOT]
        return float(self.controller(seen, self.speed_ref).torque)

    def stick_forces(self, y, T):
        f_t, f_n = contact_forces(self.params, np.asarray(y[:4]), T, self.plant)
        return float(f_t), float(f_n)

    def slip(self, y, T, sign):
        return slip_accelerations(self.params, y, T, self.mu, sign, self.plant)

    def sticking_phase(self):
        """(right-hand side, events: fall, leaving the cone, lift-off) while sticking."""
        r = self.r

        def rhs(_t, y):
            xdd, thdd = self.accel(self.params, y[THETA], y[THETADOT], self.torque_of(y))
            return [y[XDOT], xdd, y[THETADOT], thdd, y[XDOT] / r, xdd / r]

        def ev_cone(_t, y):  # stick -> slip: the needed traction leaves the cone
            f_t, f_n = self.stick_forces(y, self.torque_of(y))
            return self.mu * f_n - abs(f_t)

        def ev_normal(_t, y):
            return self.stick_forces(y, self.torque_of(y))[1]

        ev_cone.terminal = ev_normal.terminal = True
        ev_cone.direction = -1.0  # leaving the cone (it may start on its boundary)
        return rhs, [self._ev_fall(), ev_cone, ev_normal]

    def slipping_phase(self, sign: float):
        """(right-hand side, events: fall, slip speed back to zero, lift-off) while slipping
        with sign(v_s) = ``sign``."""
        r = self.r

        def rhs(_t, y):
            xdd, thdd, phdd, _, _ = self.slip(y, self.torque_of(y), sign)
            return [y[XDOT], xdd, y[THETADOT], thdd, y[PHIDOT], phdd]

        def ev_stop(_t, y):  # slip -> stick candidate: the slip speed returns to zero
            return y[XDOT] - r * y[PHIDOT]

        def ev_normal(_t, y):
            return self.slip(y, self.torque_of(y), sign)[4]

        ev_stop.terminal, ev_stop.direction = True, -sign  # v_s starts at 0 with that sign
        ev_normal.terminal = True
        return rhs, [self._ev_fall(), ev_stop, ev_normal]

    def _ev_fall(self):
        fall_angle = self.fall_angle

        def ev_fall(_t, y):
            return fall_angle - abs(y[THETA])

        ev_fall.terminal = True
        return ev_fall


@dataclass
class _Phases:
    """The samples (t, 6-states, sticking flags) of the phases run so far, the status and the
    last phase's slip direction."""

    samples: tuple
    status: str
    sign: float
    #: (t, 6-states, sticking flags) at every step the integrator took (its step nodes), and
    #: the time spent slipping (s, from the phases' exact ends)
    steps: tuple = ()
    slip_time: float = 0.0


def _phases(loop: _SlipLoop, initial_state, t_final, sample_dt, solver, max_switches):
    """Stick and slip phases, each integrated up to its switching event, until the horizon,
    a fall, a lift-off or ``max_switches`` switches."""
    r, mu = loop.r, loop.mu
    x0 = [float(v) for v in initial_state]
    y = np.array([*x0, x0[X] / r, x0[XDOT] / r])
    t, sign, status = 0.0, 0.0, "completed"
    f_t, f_n = loop.stick_forces(y, loop.torque_of(y))
    sticking = abs(f_t) <= mu * f_n
    if not sticking:  # the first torque already asks for more than the cone: slip at once
        sign = -math.copysign(1.0, f_t)
    ts, ys, modes = [np.array([0.0])], [y[:, None]], [np.array([sticking])]
    steps: tuple[list, list, list] = ([], [], [])
    slip_time = 0.0
    for _ in range(max_switches):
        fun, events = loop.sticking_phase() if sticking else loop.slipping_phase(sign)
        grid = np.arange(t, t_final, sample_dt)[1:]
        sol = solve_ivp(fun, (t, t_final), y, events=events, t_eval=grid, **solver)
        t_end = float(sol.t_events and min((e[0] for e in sol.t_events if e.size), default=t_final))
        if sol.status < 0:
            raise RuntimeError(f"slip model: the integrator failed at t = {t:g} s: {sol.message}")
        sol_t = np.asarray(sol.t, dtype=float)  # a list when no grid point lies in the segment
        sol_y = np.asarray(sol.y, dtype=float).reshape(len(y), sol_t.size)
        keep = sol_t < t_end
        ts.append(sol_t[keep])
        ys.append(sol_y[:, keep])
        modes.append(np.full(int(keep.sum()), sticking))
        nodes = np.asarray(sol.sol.ts, dtype=float)  # where each accepted step began or ended
        nodes = nodes[(nodes >= t) & (nodes < t_end)]
        steps[0].append(nodes)
        steps[1].append(np.asarray(sol.sol(nodes), dtype=float).reshape(len(y), nodes.size))
        steps[2].append(np.full(nodes.size, sticking))
        slip_time += 0.0 if sticking else t_end - t
        y = np.array(sol.sol(t_end))
        t = t_end
        hit = [e.size > 0 and e[0] == t_end for e in sol.t_events]
        if t >= t_final or sol.status == 0:
            break
        if hit[0]:
            status = "fell"
            break
        if hit[2]:
            status = "lifted_off"
            break
        sticking, sign = _switch(loop, y, sticking)
    else:
        status = "chattering"
    for kept, last in zip((ts, ys, modes, *steps), ([t], y[:, None], [sticking]) * 2, strict=True):
        kept.append(np.asarray(last))
    return _Phases((ts, ys, modes), status, sign, steps, slip_time)


def _switch(loop: _SlipLoop, y, sticking: bool) -> tuple[bool, float]:
    """The phase after a switching event at the state ``y`` (changed in place when the wheels
    may stick again): (sticking, slip direction)."""
    if sticking:  # left the cone: slide in the direction opposite to the needed traction
        f_t, _ = loop.stick_forces(y, loop.torque_of(y))
        return False, -math.copysign(1.0, f_t)
    # slip speed zero: stick if the cone allows it, otherwise slide the other way
    y[PHIDOT] = y[XDOT] / loop.r
    f_t, f_n = loop.stick_forces(y, loop.torque_of(y))
    return abs(f_t) <= loop.mu * f_n, -math.copysign(1.0, f_t)


def _forces(loop: _SlipLoop, y_all, stick_all, sign: float):
    """The law's torque (N m) and the floor's F_t, F_n (N) at every sample: the no-slip forces
    while sticking, the Coulomb force while slipping."""
    r = loop.r
    torque = np.array([loop.torque_of(row) for row in y_all])
    f_t, f_n = contact_forces(loop.params, y_all[:, :4], torque, loop.plant)
    for i in np.nonzero(~stick_all)[0]:  # slipping samples carry the Coulomb force
        v_s = y_all[i, XDOT] - r * y_all[i, PHIDOT]
        *_, f_t[i], f_n[i] = loop.slip(
            y_all[i], torque[i], math.copysign(1.0, v_s) if v_s else sign
        )
    return torque, f_t, f_n


def _summary(params: RobotParams, phases: _Phases, y_all, step_y, step_f_t, step_f_n) -> dict:
    """The summary keys of :class:`SlipRun`: the slip and the friction demand at every step
    the integrator took (its step nodes; the samples lie between them), the time spent
    slipping from the phases' exact ends."""
    r = params.r
    slip = step_y[:, X] - r * step_y[:, PHI] - (y_all[0, X] - r * y_all[0, PHI])
    with np.errstate(divide="ignore", invalid="ignore"):
        demand = np.where(step_f_n > 0, np.abs(step_f_t) / step_f_n, np.inf)
    final_pitch = math.degrees(y_all[-1, THETA])
    return {
        "status": phases.status,
        "recovered": phases.status == "completed" and abs(final_pitch) < _RECOVERED_PITCH_DEG,
        "max_slip_m": float(np.max(np.abs(slip))),
        "peak_friction_demand": float(np.max(demand)),
        "slip_time_s": phases.slip_time,
        "final_pitch_deg": final_pitch,
    }
