"""The turning robot as a sympy.physics.mechanics model, shared by the derivation and the
contact tests: frames, points, bodies, forces, the rolling constraints, and the substitution of
the admissible velocities (v, omega = thetadot, W = psidot) and their derivatives."""

from functools import cache
from types import SimpleNamespace

import sympy as sp
from sympy.physics import mechanics as me

NAMES = "M m I Ip l r g d Ixx Izz Iwd"
SYM = dict(zip(NAMES.split(), sp.symbols(NAMES, positive=True), strict=True))
tL, tR = sp.symbols("tau_L tau_R", real=True)
v, w, W = sp.symbols("v omega W", real=True)  # forward speed, pitch rate, yaw rate
vd, wd, Wd = sp.symbols("vdot omegadot Wdot", real=True)
cth, sth, cpsi, spsi = sp.symbols("c s c_psi s_psi", real=True)


@cache
def model() -> SimpleNamespace:
    """The robot: the body pitched by theta about the axle of the heading frame A, each wheel
    (m/2, I/2 about the axle, Iwd/2 about a diameter) at +-d along the axle, each motor +tau on
    its wheel and -tau on the body; ``substitute`` puts the admissible motion into an
    expression (sin and cos of theta and psi as the symbols s, c, s_psi, c_psi)."""
    M, m, I, Ip, l, r, g = (SYM[k] for k in "M m I Ip l r g".split())
    d, Ixx, Izz, Iwd = SYM["d"], SYM["Ixx"], SYM["Izz"], SYM["Iwd"]
    t = me.dynamicsymbols._t
    X, Y, psi, th, pL, pR = q = me.dynamicsymbols("X Y psi theta phi_L phi_R")
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [psi, N.z])  # heading
    B = A.orientnew("B", "Axis", [th, A.y])  # the body: pitch about the axle
    WL = A.orientnew("WL", "Axis", [pL, A.y])
    WR = A.orientnew("WR", "Axis", [pR, A.y])
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", X * N.x + Y * N.y + r * N.z)  # axle midpoint
    P.set_vel(N, P.pos_from(O).dt(N))
    G = P.locatenew("G", l * B.z)
    G.v2pt_theory(P, N, B)
    CL = P.locatenew("CL", d * A.y)
    CL.v2pt_theory(P, N, A)
    CR = P.locatenew("CR", -d * A.y)
    CR.v2pt_theory(P, N, A)
    body = me.RigidBody("body", G, B, M, (me.inertia(B, Ixx, Ip, Izz), G))
    left = me.RigidBody("left", CL, WL, m / 2, (me.inertia(WL, Iwd / 2, I / 2, Iwd / 2), CL))
    right = me.RigidBody("right", CR, WR, m / 2, (me.inertia(WR, Iwd / 2, I / 2, Iwd / 2), CR))
    for part, point in ((body, G), (left, CL), (right, CR)):
        part.potential_energy = part.mass * g * point.pos_from(O).dot(N.z)
    lagrangian = me.Lagrangian(N, body, left, right)
    forces = [(WL, tL * A.y), (WR, tR * A.y), (B, -(tL + tR) * A.y)]
    # the contact points do not move: rolling without slip and no side slip
    constraints = [
        (CL.vel(N) + WL.ang_vel_in(N).cross(-r * N.z)).dot(A.x),
        (CR.vel(N) + WR.ang_vel_in(N).cross(-r * N.z)).dot(A.x),
        P.vel(N).dot(A.y),
    ]
    qdot = {
        X.diff(t): v * sp.cos(psi),
        Y.diff(t): v * sp.sin(psi),
        psi.diff(t): W,
        th.diff(t): w,
        pL.diff(t): (v - d * W) / r,
        pR.diff(t): (v + d * W) / r,
    }
    qddot = {
        X.diff(t, 2): vd * sp.cos(psi) - v * W * sp.sin(psi),
        Y.diff(t, 2): vd * sp.sin(psi) + v * W * sp.cos(psi),
        psi.diff(t, 2): Wd,
        th.diff(t, 2): wd,
        pL.diff(t, 2): (vd - d * Wd) / r,
        pR.diff(t, 2): (vd + d * Wd) / r,
    }
    trig = {
        sp.cos(psi): cpsi,
        sp.sin(psi): spsi,
        sp.cos(th): cth,
        sp.sin(th): sth,
        sp.cos(pL) ** 2: 1 - sp.sin(pL) ** 2,
        sp.cos(pR) ** 2: 1 - sp.sin(pR) ** 2,
    }

    def substitute(expr):
        return me.msubs(me.msubs(me.msubs(expr, qddot), qdot), trig)

    return SimpleNamespace(**locals())
