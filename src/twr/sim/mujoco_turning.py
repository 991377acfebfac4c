"""MuJoCo as an independent physics for the turning plant (:mod:`twr.plants.turning`; the
optional dependency ``mujoco``).

:func:`mjcf_turning` writes a 3-D model from :class:`RobotParams` (the turning fields ``d``,
``Ixx``, ``Izz``, ``Iwd`` included): a chassis on a free joint whose frame sits at the axle
midpoint, carrying the body (mass M at height l, principal inertias Ixx, Ip, Izz about its
centre of mass); two wheels at +-d along the axle (m/2 each, I/2 about the axle, Iwd/2 about a
diameter) on hinges relative to the chassis, each driven by its own torque motor, so each
motor's reaction acts on the body as in the turning plant; Coulomb friction mu in every
direction on the floor (side slip included), no torsional or rolling friction.

Each wheel touches the floor through a sphere of its radius (the cylinder drawn is not a
collision geometry): one contact point under the wheel centre, as the model's thin wheel has.
A wide cylinder's contact line would scrub when the robot turns (its edges roll at different
speeds), a yaw torque the turning plant does not have.

A wheel in MuJoCo is a rigid body, whose inertia about its axle is at most the sum of its two
about diameters: I/2 <= Iwd. Both presets' I holds the transmission's inertia as well (the
paper's I = 0.09 kg m^2 against Iwd = 0.028; the hobby robot's geared rotor), which the
turning plant, like the paper's, spins with the wheel. :func:`rigid_wheel_params` gives such a
robot the smallest rigid wheels of that spin inertia (Iwd raised to I/2); the model is built
of it, and MuJoCo is compared with the turning plant of that robot.

:func:`run_turning` integrates an open-loop torque function or a closed loop and reports each
wheel's contact forces, the friction they demand and lift-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from twr.params import RobotParams
from twr.plants import turning as T
from twr.sim.mujoco import (
    _SOLREF,
    DEFAULT_TIMESTEP,
    T_FINAL_MAX,
    TIMESTEP_RANGE,
    _count,
    _number,
    collected_warnings,
    numerical_warning_count,
    warning_message,
)

__all__ = [
    "rigid_wheel_params",
    "mjcf_turning",
    "MujocoTurningRobot",
    "MujocoTurningRun",
    "run_turning",
]

#: Most MuJoCo steps of one run of :func:`run_turning`: 1e8 steps of 0.1 ms are 10^4 s.
MAX_TURNING_STEPS = 10**8


def rigid_wheel_params(params: RobotParams) -> RobotParams:
    """``params`` with Iwd raised to I/2 where it is below (kg m^2): the robot whose wheels
    are rigid bodies of the same spin inertia I, which the 3-D MuJoCo model is built of."""
    params.require_turning("the 3-D MuJoCo model")
    return params if params.Iwd >= params.I / 2 else params.replace(Iwd=params.I / 2)


def mjcf_turning(params: RobotParams, mu: float, *, timestep: float = DEFAULT_TIMESTEP) -> str:
    """MJCF text of the turning robot on a floor with friction coefficient ``mu``
    (dimensionless), MuJoCo step ``timestep`` (s); the wheels of
    :func:`rigid_wheel_params`."""
    params = rigid_wheel_params(params)
    mu = _number("mu (wheel-floor friction coefficient)", mu, 0.0, 100.0, "", open_low=True)
    timestep = _number("timestep", timestep, *TIMESTEP_RANGE, "s")
    p = params
    wheel = (
        '<body name="wheel_{side}" pos="0 {y:.17g} 0">'
        '<joint name="wheel_{side}" type="hinge" axis="0 1 0" damping="0" armature="0"/>'
        '<inertial pos="0 0 0" mass="{mw:.17g}" diaginertia="{id:.17g} {ia:.17g} {id:.17g}"/>'
        '<geom name="contact_{side}" type="sphere" size="{r:.17g}" friction="{mu:.17g} 0 0"'
        ' solref="{tc:.17g} {zeta:.17g}" condim="3" rgba="0 0 0 0"/>'
        '<geom type="cylinder" size="{r:.17g} {w:.17g}" euler="90 0 0" contype="0"'
        ' conaffinity="0"/>'
        "</body>"
    )
    wheels = "".join(
        wheel.format(
            side=side,
            y=y,
            mw=p.m / 2,
            ia=p.I / 2,
            id=p.Iwd / 2,
            r=p.r,
            w=0.1 * p.r,
            mu=mu,
            tc=_SOLREF[0],
            zeta=_SOLREF[1],
        )
        for side, y in (("left", p.d), ("right", -p.d))
    )
    return f"""<mujoco model="twr-turning">
  <option timestep="{timestep:.17g}" gravity="0 0 {-p.g:.17g}" integrator="RK4" cone="elliptic"
          impratio="100" noslip_iterations="20"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" friction="{mu:.17g} 0 0"
          solref="{_SOLREF[0]:.17g} {_SOLREF[1]:.17g}" condim="3"/>
    <body name="chassis" pos="0 0 {p.r:.17g}">
      <freejoint name="chassis"/>
      <inertial pos="0 0 {p.l:.17g}" mass="{p.M:.17g}"
                diaginertia="{p.Ixx:.17g} {p.Ip:.17g} {p.Izz:.17g}"/>
      {wheels}
    </body>
  </worldbody>
  <actuator>
    <motor name="left" joint="wheel_left" gear="1"/>
    <motor name="right" joint="wheel_right" gear="1"/>
  </actuator>
</mujoco>
"""


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class MujocoTurningRobot:
    """The generated 3-D model and its data, with the turning plant's state on top.

    The chassis's orientation is R = Rz(psi) Ry(theta) Rx(phi): heading psi (+ to the left),
    pitch theta (+ leaning forward) and the roll phi the contact keeps near zero.

    Parameters
    ----------
    params : RobotParams
        With the turning fields; :attr:`params` is the robot built
        (:func:`rigid_wheel_params`).
    mu : float
        Wheel-floor friction coefficient.
    timestep : float
        MuJoCo step, s.
    """

    def __init__(self, params: RobotParams, mu: float, *, timestep: float = DEFAULT_TIMESTEP):
        import mujoco

        self._mj = mujoco
        self.params, self.mu = rigid_wheel_params(params), float(mu)
        self.model = mujoco.MjModel.from_xml_string(mjcf_turning(params, mu, timestep=timestep))
        self.data = mujoco.MjData(self.model)
        self._free = int(self.model.joint("chassis").qposadr[0])
        self._free_dof = int(self.model.joint("chassis").dofadr[0])
        wheels = ("wheel_left", "wheel_right")
        self._qpos = {w: int(self.model.joint(w).qposadr[0]) for w in wheels}
        self._dof = {w: int(self.model.joint(w).dofadr[0]) for w in wheels}
        self._geom = {
            side: int(self.model.geom(f"contact_{side}").id) for side in ("left", "right")
        }
        self._force = np.zeros(6)
        self._s0 = 0.0

    def reset(self, state) -> None:
        """Put the robot at the turning plant's full state (s, v, theta, thetadot, psi,
        psidot, X, Y), wheels rolling without slip or side slip and touching the floor."""
        mj, d, p = self._mj, self.data, self.params
        s, v, th, thd, psi, psid, x, y = (float(value) for value in state)
        mj.mj_resetData(self.model, d)
        q = self._free
        d.qpos[q : q + 3] = (x, y, p.r)
        quat = np.empty(4)
        mj.mju_mat2Quat(quat, (_rz(psi) @ _ry(th)).ravel())
        d.qpos[q + 3 : q + 7] = quat
        dof = self._free_dof
        d.qvel[dof : dof + 3] = (v * math.cos(psi), v * math.sin(psi), 0.0)
        # a free joint's angular velocity is in the body's frame: Ry(theta)^T (0, 0, psidot)
        # + (0, thetadot, 0)
        d.qvel[dof + 3 : dof + 6] = (-math.sin(th) * psid, thd, math.cos(th) * psid)
        for wheel, lateral in (("wheel_left", p.d), ("wheel_right", -p.d)):
            d.qpos[self._qpos[wheel]] = 0.0
            # each wheel rolls: r (thetadot + relative rate) = v -+ d psidot
            d.qvel[self._dof[wheel]] = (v - lateral * psid) / p.r - thd
        mj.mj_forward(self.model, d)
        self._s0 = s - self._rolled()

    def _rolled(self) -> float:
        """r times the mean of the wheels' angles about the axle (m): the path length, up to a
        constant, while they roll."""
        q = self.data.qpos
        rel = 0.5 * (q[self._qpos["wheel_left"]] + q[self._qpos["wheel_right"]])
        return self.params.r * (self.angles()[1] + rel)

    def angles(self) -> tuple[float, float, float]:
        """(psi, theta, phi) in rad: heading, pitch and roll of the chassis."""
        R = np.empty(9)
        self._mj.mju_quat2Mat(R, self.data.qpos[self._free + 3 : self._free + 7])
        R = R.reshape(3, 3)
        theta = math.asin(max(-1.0, min(1.0, -R[2, 0])))
        psi = math.atan2(R[1, 0], R[0, 0])
        phi = math.atan2(R[2, 1], R[2, 2])
        return psi, theta, phi

    def state(self) -> np.ndarray:
        """The turning plant's full state (s, v, theta, thetadot, psi, psidot, X, Y) read off
        the chassis (s from the wheels' angles, so it counts the distance they rolled)."""
        d = self.data
        psi, theta, phi = self.angles()
        dof = self._free_dof
        R = np.empty(9)
        self._mj.mju_quat2Mat(R, d.qpos[self._free + 3 : self._free + 7])
        omega = R.reshape(3, 3) @ d.qvel[dof + 3 : dof + 6]  # in the world's frame
        # omega = psidot e_z + thetadot Rz e_y + phidot Rz Ry e_x: solve for the rates
        rz = _rz(psi)
        basis = np.column_stack(((0.0, 0.0, 1.0), rz[:, 1], (rz @ _ry(theta))[:, 0]))
        psid, thd, _ = np.linalg.solve(basis, omega)
        vx, vy = d.qvel[dof], d.qvel[dof + 1]
        out = np.empty(T.FULL_STATE_SIZE)
        out[T.S] = self._s0 + self._rolled()
        out[T.V] = vx * math.cos(psi) + vy * math.sin(psi)
        out[T.THETA], out[T.THETADOT] = theta, thd
        out[T.PSI], out[T.PSIDOT] = psi, psid
        out[T.POSE_X], out[T.POSE_Y] = d.qpos[self._free], d.qpos[self._free + 1]
        return out

    def wheel_forces(self) -> dict[str, np.ndarray]:
        """The floor's force on each wheel in the heading frame (traction + forward, side + to
        the left, normal + up), N, summed over that wheel's contacts: {"left": (3,),
        "right": (3,)}; zeros for a wheel off the floor."""
        mj, d = self._mj, self.data
        psi = self.angles()[0]
        heading = _rz(psi)
        out = {"left": np.zeros(3), "right": np.zeros(3)}
        for i in range(d.ncon):
            contact = d.contact[i]
            for side, geom in self._geom.items():
                if geom not in (contact.geom1, contact.geom2):
                    continue
                mj.mj_contactForce(self.model, d, i, self._force)
                world = contact.frame.reshape(3, 3).T @ self._force[:3]
                # the force acts on geom2 from geom1: orient it onto the wheel
                sign = 1.0 if contact.geom2 == geom else -1.0
                out[side] += heading.T @ (sign * world)
        return out

    def step(self, tau_left: float, tau_right: float, n: int = 1) -> None:
        """``n`` MuJoCo steps under the motor torques ``tau_left``, ``tau_right`` (N m)."""
        self.data.ctrl[:] = (tau_left, tau_right)
        self._mj.mj_step(self.model, self.data, n)

    def numerical_warnings(self) -> int:
        """How many times MuJoCo found its state or control unusable since the last reset."""
        return numerical_warning_count(self.data)


@dataclass
class MujocoTurningRun:
    """Outcome of :func:`run_turning`: samples every ``record_every`` steps (t s, the full
    state, the torques (tau_L, tau_R) N m, each wheel's normal force N and friction demand)
    and the summary (``status``, ``min_normal_force_N``, ``peak_friction_demand``,
    ``max_roll_deg``)."""

    t: np.ndarray
    state: np.ndarray
    torques: np.ndarray
    normal_N: np.ndarray
    friction_demand: np.ndarray
    status: str
    summary: dict = field(default_factory=dict)


def _demand(force: np.ndarray) -> float:
    """|tangential| / normal of one wheel's floor force; inf off the floor."""
    return math.hypot(force[0], force[1]) / force[2] if force[2] > 0.0 else math.inf


def run_turning(
    params: RobotParams,
    *,
    mu: float,
    initial_state,
    t_final: float,
    torque_fn=None,
    controller=None,
    timestep: float = DEFAULT_TIMESTEP,
    record_every: int = 10,
    control_every: int = 1,
    fall_angle: float = math.pi / 2,
) -> MujocoTurningRun:
    """Integrate the 3-D MuJoCo model for ``t_final`` s from the full state
    ``initial_state`` (8 numbers, the turning plant's layout) under ``torque_fn(t)`` (open
    loop, -> (tau_L, tau_R) N m) or ``controller(state)`` (the same, on MuJoCo's state,
    evaluated every ``control_every`` steps and held in between).

    Observed at each control instant (every step for an open loop): the contact forces, the
    friction demand, lift-off and the fall. Status: "completed", "fell" (|theta| reached
    ``fall_angle`` rad), "lifted_off" (a wheel's normal force reached zero), "nonfinite" or
    "diverged" (MuJoCo reset its data).
    """
    if (controller is None) == (torque_fn is None):
        raise ValueError("give exactly one of controller and torque_fn")
    control_every = _count("control_every", control_every)
    record_every = _count("record_every", record_every)
    timestep = _number("timestep", timestep, *TIMESTEP_RANGE, "s")
    t_final = _number("t_final", t_final, 0.0, T_FINAL_MAX, "s", open_low=True)
    fall_angle = _number("fall_angle", fall_angle, 0.0, math.pi / 2, "rad", open_low=True)
    state0 = np.asarray(initial_state, dtype=float)
    if state0.shape != (T.FULL_STATE_SIZE,) or not np.all(np.isfinite(state0)):
        raise ValueError(
            f"initial_state must be {T.FULL_STATE_SIZE} finite numbers (s, v, theta, "
            f"thetadot, psi, psidot, X, Y); got {initial_state!r}"
        )
    if abs(state0[T.THETA]) >= fall_angle:
        raise ValueError(
            f"initial_state's theta must be within the fall angle ({fall_angle:g} rad); got "
            f"{state0[T.THETA]!r}"
        )
    n = int(round(t_final / timestep))
    if n > MAX_TURNING_STEPS:
        raise ValueError(
            f"t_final / timestep = {n:.3g} MuJoCo steps, more than {MAX_TURNING_STEPS:.0e}: "
            "give a larger timestep or a shorter t_final"
        )
    chunk = control_every if controller is not None else 1
    if record_every % chunk:
        raise ValueError(
            f"record_every ({record_every}) must be a multiple of control_every ({chunk})"
        )
    with collected_warnings() as said:
        robot = MujocoTurningRobot(params, mu, timestep=timestep)
        robot.reset(state0)
        return _loop(robot, n, timestep, chunk, record_every, fall_angle, torque_fn, controller,
                     said)  # fmt: skip


def _loop(robot, n, timestep, chunk, record_every, fall_angle, torque_fn, controller, said):
    """The stepping of :func:`run_turning`."""
    rows, status = [], "completed"
    min_normal, peak_demand, max_roll = math.inf, 0.0, 0.0
    for k in range(0, n + 1, chunk):
        t = k * timestep
        state = robot.state()
        torques = controller(state) if controller is not None else torque_fn(t)
        tau_l, tau_r = (float(v) for v in torques)
        forces = robot.wheel_forces()
        normals = (forces["left"][2], forces["right"][2])
        demands = (_demand(forces["left"]), _demand(forces["right"]))
        if k > 0:  # the first contact force is that of the unsettled start
            min_normal = min(min_normal, *normals)
            peak_demand = max(peak_demand, *demands)
        max_roll = max(max_roll, abs(robot.angles()[2]))
        if k % record_every == 0:
            rows.append((t, *state, tau_l, tau_r, *normals, *demands))
        if not (np.all(np.isfinite(state)) and math.isfinite(tau_l) and math.isfinite(tau_r)):
            status = "nonfinite"
            break
        if abs(state[T.THETA]) >= fall_angle:
            status = "fell"
            break
        if k > 0 and min(normals) <= 0.0:
            status = "lifted_off"
            break
        if k < n:
            robot.step(tau_l, tau_r, min(chunk, n - k))
            if robot.numerical_warnings():
                status = "diverged"
                break
    arr = np.array(rows)
    width = T.FULL_STATE_SIZE
    summary = {
        "status": status,
        "min_normal_force_N": min_normal,
        "peak_friction_demand": peak_demand,
        "max_roll_deg": math.degrees(max_roll),
    }
    if status == "diverged":
        summary["message"] = warning_message(said)
    return MujocoTurningRun(
        t=arr[:, 0],
        state=arr[:, 1 : 1 + width],
        torques=arr[:, 1 + width : 3 + width],
        normal_N=arr[:, 3 + width : 5 + width],
        friction_demand=arr[:, 5 + width : 7 + width],
        status=status,
        summary=summary,
    )
