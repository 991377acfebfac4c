"""MuJoCo as an independent physics for twr's planar models (optional dependency ``mujoco``).

:func:`mjcf` writes a model from :class:`RobotParams`: a chassis on a slide in x, a slide in z
(so the wheels can leave the floor) and a pitch hinge, carrying the body (mass M, inertia Ip at
height l above the axle); two wheels (m/2, I/2 each about the axle) on hinges relative to the
chassis, each driven by a torque motor of T/2; wheel-floor contact with Coulomb friction mu.

Because the motors sit between chassis and wheels, the body feels -T by itself: that is the
reaction plant. The paper's plant (eq. 1 has no T) is obtained by cancelling the reaction
explicitly: each step also applies +T as a generalised force on the pitch hinge
(``qfrc_applied``), which is an external torque T on the body.

:func:`run` integrates a closed loop (or an open-loop torque function) and reports the outcome
(``status``, ``recovered``, ``max_slip_m``, ``peak_friction_demand``).
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from twr.params import RobotParams, finite_real, real_array, whole_number
from twr.plants import Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT, X

__all__ = ["mjcf", "MujocoRobot", "MujocoRun", "run", "DEFAULT_TIMESTEP", "RECOVERED_PITCH_DEG"]

#: Integration step of the MuJoCo model, s: the stiff contact (time constant 2 ms) needs it.
DEFAULT_TIMESTEP = 1e-4
#: A run counts as recovered when it completes with |theta| below this at the end, degrees.
RECOVERED_PITCH_DEG = 2.0
#: Contact stiffness (solref time constant, s; damping ratio): stiff enough that the
#: penetration (~g tc^2) is a few tenths of a millimetre.
_SOLREF = (0.002, 1.0)


#: Ranges of :func:`run`'s numbers (closed unless the low end is 0): the MuJoCo step, s; the
#: horizon, s; the speed reference, m/s; the fall angle, rad; and the most MuJoCo steps of
#: one run (a 1e-320 s step was an OverflowError, a NaN horizon no run at all).
TIMESTEP_RANGE = (1e-6, 0.01)
T_FINAL_MAX = 1e4
SPEED_REF_MAX = 50.0
MAX_MUJOCO_STEPS = 10**9


def _number(name: str, value, low: float, high: float, unit: str, *, open_low=False) -> float:
    # open_low: the range (0, high] (every open bound here is 0)
    bounds = {"positive": True} if open_low else {"low": low}
    return finite_real(value, name, unit, high=high, **bounds)


def numerical_warning_count(data) -> int:
    """How many times MuJoCo found the state or control of ``data`` (an ``MjData``) unusable
    (NaN, inf or huge accelerations, positions, velocities or controls) since the last reset:
    MuJoCo then resets the data and goes on, so a run with any is not a run of the model."""
    import mujoco

    w = mujoco.mjtWarning
    kinds = (w.mjWARN_BADQACC, w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADCTRL)
    return sum(int(data.warning[k].number) for k in kinds)


@contextmanager
def collected_warnings():
    """MuJoCo's warnings, collected into the list this yields instead of MuJoCo's stdout and
    MUJOCO_LOG.TXT (the previous handler is put back after)."""
    import mujoco

    said: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)
    try:
        yield said
    finally:
        mujoco.set_mju_user_warning(previous)


def warning_message(said: list[str]) -> str:
    """The first of MuJoCo's warnings on one line (the message of a "diverged" run)."""
    return " ".join((said[0] if said else "MuJoCo reset the state").split())


def _count(name: str, value) -> int:
    return whole_number(value, name, low=1, high=MAX_MUJOCO_STEPS)


def mjcf(params: RobotParams, mu: float, *, timestep: float = DEFAULT_TIMESTEP) -> str:
    """MJCF text of the robot on a floor with friction coefficient ``mu`` (dimensionless)."""
    mu = _number("mu (wheel-floor friction coefficient)", mu, 0.0, 100.0, "", open_low=True)
    timestep = _number("timestep", timestep, *TIMESTEP_RANGE, "s")
    M, m, I, Ip, l, r, g = params.M, params.m, params.I, params.Ip, params.l, params.r, params.g
    half_track, width = 2.0 * r, 0.2 * r
    wheel = (
        '<body name="wheel_{side}" pos="0 {y:.17g} 0">'
        '<joint name="wheel_{side}" type="hinge" axis="0 1 0" damping="0" armature="0"/>'
        '<inertial pos="0 0 0" mass="{mw:.17g}" diaginertia="{ia:.17g} {iw:.17g} {ia:.17g}"/>'
        '<geom type="cylinder" size="{r:.17g} {w:.17g}" euler="90 0 0" friction="{mu:.17g} 0 0"'
        ' solref="{tc:.17g} {zeta:.17g}" condim="3"/>'
        "</body>"
    )
    wheels = "".join(
        wheel.format(
            side=side,
            y=y,
            mw=m / 2,
            iw=I / 2,
            ia=I / 4,
            r=r,
            w=width,
            mu=mu,
            tc=_SOLREF[0],
            zeta=_SOLREF[1],
        )
        for side, y in (("left", half_track), ("right", -half_track))
    )
    return f"""<mujoco model="twr">
  <option timestep="{timestep:.17g}" gravity="0 0 {-g:.17g}" integrator="RK4" cone="elliptic"
          impratio="100" noslip_iterations="20"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" friction="{mu:.17g} 0 0"
          solref="{_SOLREF[0]:.17g} {_SOLREF[1]:.17g}" condim="3"/>
    <body name="chassis" pos="0 0 {r:.17g}">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 {l:.17g}" mass="{M:.17g}" diaginertia="{Ip:.17g} {Ip:.17g} {Ip:.17g}"/>
      {wheels}
    </body>
  </worldbody>
  <actuator>
    <motor name="left" joint="wheel_left" gear="1"/>
    <motor name="right" joint="wheel_right" gear="1"/>
  </actuator>
</mujoco>
"""


class MujocoRobot:
    """The generated model and its data, with twr's state layout on top.

    Parameters
    ----------
    params : RobotParams
    plant : str or Plant
        A plant of eqs. 1-2 with the body torque -eps T (:attr:`twr.plants.Plant.body_reaction`):
        "reaction" (eps = 1) is the model as built; "paper" (eps = 0) cancels the motors'
        reaction on the body. Another plant is refused by name.
    mu : float
        Wheel-floor friction coefficient.
    timestep : float
        MuJoCo step, s.
    """

    def __init__(
        self,
        params: RobotParams,
        plant: str | Plant,
        mu: float,
        *,
        timestep: float = DEFAULT_TIMESTEP,
    ):
        import mujoco

        plant = get_plant(plant)
        plant.require("body_reaction", "the MuJoCo model")
        #: The share of the stator's reaction cancelled by an applied pitch torque.
        self._cancelled = 1.0 - plant.body_reaction
        self._mj = mujoco
        mu = _number("mu (wheel-floor friction coefficient)", mu, 0.0, 100.0, "", open_low=True)
        self.params, self.plant, self.mu = params, plant, mu
        self.model = mujoco.MjModel.from_xml_string(mjcf(params, mu, timestep=timestep))
        self.data = mujoco.MjData(self.model)
        jid = {n: self.model.joint(n) for n in ("x", "z", "pitch", "wheel_left", "wheel_right")}
        self._qpos = {n: int(j.qposadr[0]) for n, j in jid.items()}
        self._dof = {n: int(j.dofadr[0]) for n, j in jid.items()}
        self._force = np.zeros(6)

    def reset(self, state) -> None:
        """Put the robot at the physical state (x, xdot, theta, thetadot), wheels rolling
        without slip and touching the floor (the soft contact then sinks by a fraction of a
        millimetre in the first milliseconds)."""
        mj, d, p = self._mj, self.data, self.params
        mj.mj_resetData(self.model, d)
        x, xd, th, thd = (float(v) for v in state)
        d.qpos[self._qpos["x"]] = x
        d.qpos[self._qpos["pitch"]] = th
        d.qvel[self._dof["x"]] = xd
        d.qvel[self._dof["pitch"]] = thd
        for w in ("wheel_left", "wheel_right"):
            # absolute wheel angle x/r = theta + relative angle
            d.qpos[self._qpos[w]] = x / p.r - th
            d.qvel[self._dof[w]] = xd / p.r - thd
        mj.mj_forward(self.model, d)
        self._slip0 = self.slip_distance()

    def state(self) -> np.ndarray:
        """(x m, xdot m/s, theta rad, thetadot rad/s) of the chassis."""
        q, v = self.data.qpos, self.data.qvel
        out = np.empty(4)
        out[X], out[XDOT] = q[self._qpos["x"]], v[self._dof["x"]]
        out[THETA], out[THETADOT] = q[self._qpos["pitch"]], v[self._dof["pitch"]]
        return out

    def wheel_speed(self) -> float:
        """Encoder speed r (thetadot + mean relative wheel rate), m/s: what a robot measures."""
        v = self.data.qvel
        rel = 0.5 * (v[self._dof["wheel_left"]] + v[self._dof["wheel_right"]])
        return self.params.r * (v[self._dof["pitch"]] + rel)

    def slip_distance(self) -> float:
        """x - r * (absolute wheel angle), m, mean of the two wheels (constant while rolling)."""
        q = self.data.qpos
        rel = 0.5 * (q[self._qpos["wheel_left"]] + q[self._qpos["wheel_right"]])
        return q[self._qpos["x"]] - self.params.r * (q[self._qpos["pitch"]] + rel)

    def contact_forces(self) -> tuple[float, float]:
        """(F_t, F_n) in N, the floor's force on the wheels summed over the contacts
        (F_t + forward, F_n + up); (0, 0) when no wheel touches the floor."""
        mj, d = self._mj, self.data
        total = np.zeros(3)
        for i in range(d.ncon):
            mj.mj_contactForce(self.model, d, i, self._force)
            frame = d.contact[i].frame.reshape(3, 3)
            world = frame.T @ self._force[:3]
            # the force acts on geom2 from geom1; orient it onto the wheel (the non-floor geom)
            sign = 1.0 if d.contact[i].geom1 == 0 else -1.0
            total += sign * world
        return float(total[0]), float(total[2])

    def step(self, torque: float, n: int = 1) -> None:
        """``n`` MuJoCo steps under the total motor torque ``torque`` (N m), T/2 per wheel."""
        d = self.data
        d.ctrl[:] = 0.5 * torque
        d.qfrc_applied[:] = 0.0
        if self._cancelled:
            d.qfrc_applied[self._dof["pitch"]] = self._cancelled * torque  # the stator's reaction
        self._mj.mj_step(self.model, d, n)

    def numerical_warnings(self) -> int:
        """How many times MuJoCo found its state or control unusable since the last reset
        (:func:`numerical_warning_count`)."""
        return numerical_warning_count(self.data)


@dataclass
class MujocoRun:
    """Outcome of :func:`run`: samples every ``record_every`` steps and the summary keys."""

    t: np.ndarray
    state: np.ndarray
    torque: np.ndarray
    slip_m: np.ndarray
    friction_demand: np.ndarray
    normal_N: np.ndarray
    status: str
    summary: dict = field(default_factory=dict)


def run(
    params: RobotParams,
    *,
    plant: str | Plant,
    mu: float,
    initial_state,
    t_final: float,
    controller=None,
    torque_fn=None,
    speed_ref: float = 0.0,
    speed_from: str = "true",
    timestep: float = DEFAULT_TIMESTEP,
    record_every: int = 10,
    fall_angle: float = math.pi / 2,
    control_every: int = 1,
) -> MujocoRun:
    """Integrate the MuJoCo model for ``t_final`` s under ``controller`` (evaluated at every
    step on the MuJoCo state) or ``torque_fn(t)`` (N m, open loop).

    The run is observed (contact forces, slip, fall, lift-off, samples) at each control
    instant: ``control_every`` > 1 steps MuJoCo that many times in one call between them (a
    1 kHz loop on 0.1 ms steps costs a tenth of the Python work), so ``record_every`` must be
    a multiple of it.

    ``speed_from="encoder"`` feeds the controller the wheel speed instead of the true axle
    speed (they differ only while slipping). ``control_every`` > 1 evaluates the controller
    every that many steps and holds its torque in between (a sampled loop). Status:
    "completed", "fell" (|theta| reached ``fall_angle``), "lifted_off" (no wheel on the
    floor), "nonfinite" or "diverged" (MuJoCo found its accelerations, state or control
    unusable and reset the data: the run ends there, its last sample the one before, and the
    summary's "message" is MuJoCo's warning).
    """
    if (controller is None) == (torque_fn is None):
        raise ValueError("give exactly one of controller and torque_fn")
    if speed_from not in ("true", "encoder"):
        raise ValueError(f"speed_from must be 'true' or 'encoder'; got {speed_from!r}")
    initial_state = real_array(initial_state, "initial_state")
    if initial_state.shape != (4,):
        raise ValueError(f"initial_state must have shape (4,); got {initial_state.shape}")
    control_every = _count("control_every", control_every)
    record_every = _count("record_every", record_every)
    timestep = _number("timestep", timestep, *TIMESTEP_RANGE, "s")
    t_final = _number("t_final", t_final, 0.0, T_FINAL_MAX, "s", open_low=True)
    speed_ref = _number("speed_ref", speed_ref, -SPEED_REF_MAX, SPEED_REF_MAX, "m/s")
    fall_angle = _number("fall_angle", fall_angle, 0.0, math.pi, "rad", open_low=True)
    if t_final / timestep > MAX_MUJOCO_STEPS:
        raise ValueError(
            f"t_final / timestep = {t_final / timestep:.3g} MuJoCo steps, more than "
            f"{MAX_MUJOCO_STEPS:.0e}: give a larger timestep or a shorter t_final"
        )
    chunk = control_every if controller is not None else 1
    if record_every % chunk:
        raise ValueError(
            f"record_every ({record_every}) must be a multiple of control_every ({chunk})"
        )
    with collected_warnings() as said:
        robot = MujocoRobot(params, plant, mu, timestep=timestep)  # loading may warn too
        return _run(robot, params, initial_state, t_final, controller, torque_fn, speed_ref,
                    speed_from, timestep, record_every, fall_angle, chunk, said)  # fmt: skip


def _run(robot, params, initial_state, t_final, controller, torque_fn, speed_ref, speed_from,
         timestep, record_every, fall_angle, chunk, said) -> MujocoRun:  # fmt: skip
    """The loop of :func:`run`; ``said`` collects MuJoCo's warnings."""
    robot.reset(initial_state)
    n = int(round(t_final / timestep))
    rows, status = [], "completed"
    peak, max_slip, min_fn = 0.0, 0.0, math.inf
    for k in range(0, n + 1, chunk):
        t = k * timestep
        state = robot.state()
        if controller is not None:
            seen = state.copy()
            if speed_from == "encoder":
                seen[XDOT] = robot.wheel_speed()
            torque = float(controller(seen, speed_ref).torque)
        elif controller is None:
            torque = float(torque_fn(t))
        f_t, f_n = robot.contact_forces()
        slip = robot.slip_distance() - robot._slip0
        demand = abs(f_t) / f_n if f_n > 0 else math.inf
        if k > 0:  # the first contact force is that of the unsettled start
            peak, min_fn = max(peak, demand), min(min_fn, f_n)
        max_slip = max(max_slip, abs(slip))
        if k % record_every == 0:
            rows.append((t, *state, torque, slip, demand, f_n))
        if not (np.all(np.isfinite(state)) and math.isfinite(torque)):
            status = "nonfinite"
            break
        if abs(state[THETA]) >= fall_angle:
            status = "fell"
            break
        if k > 0 and f_n <= 0.0 and robot.data.qpos[robot._qpos["z"]] > 1e-3 * params.r:
            status = "lifted_off"
            break
        if k < n:
            robot.step(torque, min(chunk, n - k))
            if robot.numerical_warnings():  # MuJoCo reset the state: what follows is not a run
                status = "diverged"
                break
    arr = np.array(rows)
    final = arr[-1, 1:5]
    recovered = status == "completed" and abs(math.degrees(final[THETA])) < RECOVERED_PITCH_DEG
    summary = {
        "status": status,
        "recovered": bool(recovered),
        "max_slip_m": max_slip,
        "peak_friction_demand": peak,
        "min_normal_force_N": min_fn,
        "final_pitch_deg": math.degrees(final[THETA]),
    }
    if status == "diverged":
        summary["message"] = warning_message(said)
    return MujocoRun(
        t=arr[:, 0],
        state=arr[:, 1:5],
        torque=arr[:, 5],
        slip_m=arr[:, 6],
        friction_demand=arr[:, 7],
        normal_N=arr[:, 8],
        status=status,
        summary=summary,
    )
