"""The argument array of the page's WebAssembly glue, declared once.

``web/wasm/twr_web.c`` and ``web/src/js/engine.js`` exchange numbers through one static array
of reals (``web_io()``). Its layout is this table; ``gen_web_vectors.py`` writes it as C macros
(``web/wasm/twr_web_io.h``) and as a JavaScript module (``web/src/js/generated.js``), and its
``--check`` fails when either has drifted.
"""

from __future__ import annotations

#: (name, first index, length, meaning with unit) of web_setup()'s arguments.
SETUP = [
    ("M", 0, 1, "body mass, kg"),
    ("m", 1, 1, "mass of both wheels, kg"),
    ("I", 2, 1, "inertia of both wheels about the axle, kg m^2"),
    ("Ip", 3, 1, "body inertia about its centre of mass, kg m^2"),
    ("l", 4, 1, "centre-of-mass height above the axle, m"),
    ("r", 5, 1, "wheel radius, m"),
    ("g", 6, 1, "gravitational acceleration, m/s^2"),
    ("KIND", 7, 1, "controller kind: 0 LFB of eqs. 1-2, 1 LQR, 2 LFB of the reaction plant"),
    ("K1", 8, 1, "LFB k1, 1"),
    ("KD", 9, 1, "LFB kd, 1"),
    ("KV", 10, 1, "LFB kv, 1"),
    ("KW", 11, 1, "LFB kw, 1"),
    ("GUARD", 12, 1, "LFB singular guard, 1"),
    ("K3", 13, 3, "LQR gain on (xdot - xdot_ref, theta, thetadot): N s, N m/rad, N m s/rad"),
    ("DT", 16, 1, "RK4 step, s"),
    ("TORQUE_LIMIT", 17, 1, "symmetric limit on the total wheel torque, N m (0: none)"),
    ("HOLD_STEPS", 18, 1, "RK4 steps the torque is held (0: law at every stage)"),
    ("FALL_ANGLE", 19, 1, "|theta| at which the robot has fallen, rad"),
    ("SPEED_REF", 20, 1, "speed reference, m/s"),
    ("VARIANT", 21, 1, "LFB variant (a twr_lfb_variant, 0 corrected)"),
    ("POSITION", 22, 1, "LQR on the position too: 0 uses K3, 1 uses K4"),
    ("K4", 23, 4, "LQR gain on (x, xdot, theta, thetadot)"),
    ("PLANT", 27, 1, "plant integrated: 0 paper (eqs. 1-2), 1 reaction (the body feels -T)"),
]

#: Where web_set_state() reads and web_get_state(), web_dynamics(), web_rk4_step() write the
#: state (m, m/s, rad, rad/s), and web_control() the torque (N m).
STATE = ("STATE", 0, 4, "state x, xdot, theta, thetadot (m, m/s, rad, rad/s)")
TORQUE = ("TORQUE", 0, 1, "torque of web_control(), N m")

#: Length of the array, reals.
SIZE = 32


def entries() -> list[tuple[str, int, int, str]]:
    """Every named slot of the array, checked to fit and (for the setup block) not to overlap."""
    used = set()
    for name, start, n, _ in SETUP:
        span = set(range(start, start + n))
        if used & span or start + n > SIZE:
            raise ValueError(f"web io slot {name} overlaps another or exceeds {SIZE}")
        used |= span
    for name, start, n, _ in (STATE, TORQUE):
        if start + n > SIZE:
            raise ValueError(f"web io slot {name} exceeds {SIZE}")
    return [*SETUP, STATE, TORQUE]


def c_header() -> str:
    """The layout as C macros (WEB_IO_<name>, WEB_IO_SIZE; robot fields keep their case)."""
    lines = [
        "/* The argument array of the page's glue (web_io()): index of each slot. Written by",
        " * web/tools/gen_web_vectors.py from web/tools/web_abi.py; do not edit. */",
        "#ifndef TWR_WEB_IO_H",
        "#define TWR_WEB_IO_H",
        "",
    ]
    for name, start, n, doc in entries():
        size = f" ({n} reals)" if n > 1 else ""
        lines.append(f"/** {doc}{size} */")
        lines.append(f"#define WEB_IO_{name} {start}")
    lines += ["/** Length of the array, reals. */", f"#define WEB_IO_SIZE {SIZE}", "", "#endif", ""]
    return "\n".join(lines)


def js_layout() -> dict:
    """The layout for JavaScript: {NAME: first index} plus SIZE."""
    return {**{name: start for name, start, _, _ in entries()}, "SIZE": SIZE}
