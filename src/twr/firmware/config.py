"""The generated ``twr_config.h`` of ``twr export-c``: the robot parameters and the gains of
one law at full precision, what the export records of the board loop (control rate, torque
limit, motors), and ``twr_config_init()`` / ``twr_config_control()`` for that law; plus the
list of library files the law needs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from twr import __version__
from twr.controllers import LFBController
from twr.controllers.lfb_reaction import LFBReactionController
from twr.params import finite_real, real_values
from twr.plants import Plant, get_plant
from twr.sim.c.sources import controller_sources, source_lists

__all__ = [
    "c_literal",
    "real_literal",
    "c_comment",
    "hardware_record",
    "config_header",
    "export_sources",
    "DEFAULT_TORQUE_LIMIT",
]

#: The torque limit of example.c when the export records none, N m.
DEFAULT_TORQUE_LIMIT = 50.0


def c_literal(x: float) -> str:
    """A C literal that round-trips the double (17 significant digits)."""
    text = f"{finite_real(x, 'x'):.17g}"
    return text if any(c in text for c in ".en") else text + ".0"


#: The range of a normal float (the board's twr_real): beyond FLOAT_MAX a value becomes inf,
#: below FLOAT_MIN it loses precision and flushes to 0 on an FPU that flushes subnormals.
FLOAT_MAX = float(np.finfo(np.float32).max)
FLOAT_MIN = float(np.finfo(np.float32).tiny)


def real_literal(x: float, name: str) -> str:
    """:func:`c_literal` of a value the firmware holds as ``twr_real``, after checking that
    a float holds it.

    Raises
    ------
    ValueError
        When ``x`` (named ``name``) is not finite, beyond :data:`FLOAT_MAX` or a non-zero
        below :data:`FLOAT_MIN`.
    """
    x = float(real_values(x, name))  # a number (NaN and inf are refused below, by name)
    if not (math.isfinite(x) and (x == 0 or FLOAT_MIN <= abs(x) <= FLOAT_MAX)):
        raise ValueError(
            f"{name} = {x:g} does not fit the float firmware: a value exported as twr_real "
            f"must be 0 or of magnitude in [{FLOAT_MIN:.3g}, {FLOAT_MAX:.3g}]"
        )
    return c_literal(x)


def c_comment(text: str) -> str:
    """``text`` safe inside a C block comment: ``*/`` (which would end it and let the rest
    be compiled) and ``/*`` (a nested-comment warning) are split, and line breaks folded."""
    return " ".join(str(text).replace("*/", "* /").replace("/*", "/ *").split())


def export_sources(controller, sources_mk: Path | None = None) -> list[str]:
    """The library files an export of ``controller`` ships, as paths in the folder: the
    public headers (``twr/...``) and ``src/...`` (csrc/sources.mk's controller lists)."""
    names = ["twr/twr.h"] + [f"src/{n}" for n in controller_sources(sources_mk)]
    if isinstance(controller, LFBReactionController):
        extra = source_lists(sources_mk)["TWR_REACTION_CONTROLLER_SRCS"]
        names += ["twr/twr_reaction.h"] + [f"src/{n}" for n in extra]
    return names


def hardware_record(control_period=None, torque_limit=None, motor=None) -> list[str]:
    """The lines of ``twr_config.h`` that record the control rate, the torque limit of the
    loop and the motors (SI), when the export was given them."""
    lines = []
    for name, value in (("control_period", control_period), ("torque_limit", torque_limit)):
        if value is not None:
            finite_real(value, name, positive=True)
    if control_period is not None:
        lines += [
            "/* Control period, s: call twr_example_step() at this period. */",
            "#define TWR_CFG_CONTROL_PERIOD "
            f"((twr_real){real_literal(control_period, 'control_period')})",
        ]
    limit = DEFAULT_TORQUE_LIMIT if torque_limit is None else torque_limit
    lines += [
        "/* Symmetric limit of the total wheel torque that example.c applies, N m. */",
        f"#define TWR_CFG_TORQUE_LIMIT ((twr_real){real_literal(limit, 'torque_limit')})",
    ]
    if motor is not None:
        lines.append("/* Each wheel's DC motor and driver (SI units; twr's [motor] table). */")
        for name, value in motor.to_dict().items():
            if value is not None:
                literal = real_literal(value, f"motor {name}")
                lines.append(f"#define TWR_CFG_MOTOR_{name.upper()} ((twr_real){literal})")
    return lines + [""]


def _functions(ctype: str, init: list[str], control: str) -> list[str]:
    """``twr_config_init()`` (body ``init``) and ``twr_config_control()`` (calling
    ``control``) of a law whose struct is ``ctype``."""
    pad = " " * len("static inline twr_ctrl_status twr_config_control(")
    return [
        "",
        "/** Fill the controller of this configuration.",
        " *  @param c output @return TWR_OK or a negative twr_error. */",
        f"static inline int twr_config_init({ctype} *c) {{",
        *init,
        "}",
        "",
        "/** The law of this configuration. @param c from twr_config_init()",
        " *  @param state (m, m/s, rad, rad/s) @param speed_ref m/s @param torque N m. */",
        f"static inline twr_ctrl_status twr_config_control(const {ctype} *c,",
        f"{pad}const twr_real state[4], twr_real speed_ref,",
        f"{pad}twr_real *torque) {{",
        f"    return {control}(c, state, speed_ref, torque);",
        "}",
        f"typedef {ctype} twr_config_controller;",
    ]


def _gain_lines(g, singular_guard: float) -> list[str]:
    return [
        f"#define TWR_CFG_K1 ((twr_real){real_literal(g.k1, 'k1')})",
        f"#define TWR_CFG_KD ((twr_real){real_literal(g.kd, 'kd')})",
        f"#define TWR_CFG_KV ((twr_real){real_literal(g.kv, 'kv')})",
        f"#define TWR_CFG_KW ((twr_real){real_literal(g.kw, 'kw')})",
        "#define TWR_CFG_SINGULAR_GUARD "
        f"((twr_real){real_literal(singular_guard, 'singular_guard')})",
    ]


#: The start of twr_config_init() of both LFB laws: the robot and the gains.
_LFB_INIT = [
    "    twr_params p;",
    "    twr_lfb_gains g;",
    "    int err = twr_params_init(&p, TWR_CFG_M, TWR_CFG_M_WHEELS, TWR_CFG_I, TWR_CFG_IP,",
    "                              TWR_CFG_L, TWR_CFG_R, TWR_CFG_G);",
    "    if (err) return err;",
    "    g.k1 = TWR_CFG_K1;",
    "    g.kd = TWR_CFG_KD;",
    "    g.kv = TWR_CFG_KV;",
    "    g.kw = TWR_CFG_KW;",
]


def _law_lines(controller) -> list[str]:
    """The gains and functions of ``controller`` (LFB, the reaction plant's LFB, or linear)."""
    if isinstance(controller, LFBController):
        g = controller.gains
        return [
            f"/* LFB law ({controller.variant} variant), theta_tilde = "
            f"{math.degrees(g.theta_tilde):.6g} deg. */",
            "#define TWR_CFG_CONTROLLER_LFB 1",
            *_gain_lines(g, controller.singular_guard),
            f"#define TWR_CFG_VARIANT {0 if controller.variant == 'corrected' else 1}",
            *_functions(
                "twr_lfb",
                _LFB_INIT
                + ["    return twr_lfb_init(c, &p, &g, TWR_CFG_VARIANT, TWR_CFG_SINGULAR_GUARD);"],
                "twr_lfb_control",
            ),
        ]
    if isinstance(controller, LFBReactionController):
        return [
            "/* The reaction plant's LFB law (docs/reaction-plant.md: the body feels -T), "
            f"certified tilt {math.degrees(controller.certified_tilt):.6g} deg. */",
            "#define TWR_CFG_CONTROLLER_LFB_REACTION 1",
            *_gain_lines(controller.gains, controller.singular_guard),
            *_functions(
                "twr_lfb_reaction",
                _LFB_INIT
                + ["    return twr_lfb_reaction_init(c, &p, &g, TWR_CFG_SINGULAR_GUARD);"],
                "twr_lfb_reaction_control",
            ),
        ]
    K = list(controller.K) + [0.0] * (4 - len(controller.K))
    z = "(x, " if controller.include_position else "("
    z += "xdot - ref, theta, thetadot)"
    return [
        f"/* Linear law T = -K z, z = {z}; K in N m per unit of z. */",
        "#define TWR_CFG_CONTROLLER_LQR 1",
        *[
            f"#define TWR_CFG_K{i} ((twr_real){real_literal(k, f'K[{i}]')})"
            for i, k in enumerate(K)
        ],
        f"#define TWR_CFG_INCLUDE_POSITION {int(controller.include_position)}",
        *_functions(
            "twr_lqr",
            [
                "    const twr_real K[4] = {TWR_CFG_K0, TWR_CFG_K1, TWR_CFG_K2, TWR_CFG_K3};",
                "    return twr_lqr_init(c, K, TWR_CFG_INCLUDE_POSITION);",
            ],
            "twr_lqr_control",
        ),
    ]


def config_header(
    params,
    controller,
    command: str,
    *,
    hardware: list[str] | None = None,
    plant: str | Plant = "paper",
) -> str:
    """The text of ``twr_config.h`` for an LFB, reaction-plant LFB or linear (LQR) controller
    of ``params`` designed for ``plant``; ``command`` is the command line that regenerates
    it; ``hardware`` the lines of :func:`hardware_record` (by default the torque limit of
    example.c only)."""
    plant = get_plant(plant)
    code = plant.c_code("the C export")
    p = params
    header = "twr/twr_reaction.h" if isinstance(controller, LFBReactionController) else "twr/twr.h"
    lines = [
        "/* twr_config.h: robot parameters and controller gains for libtwr.",
        f" * Generated by: {c_comment(command)}",
        f" * (twr {__version__}). Do not edit: regenerate with the same command.",
        " * Values are the doubles of the design at full precision (17 digits); the float",
        " * build (-DTWR_USE_FLOAT) rounds them once, at compile time. */",
        "#ifndef TWR_CONFIG_H",
        "#define TWR_CONFIG_H",
        "",
        f'#include "{header}"',
        "",
        "/* Robot (SI): body mass kg, wheel mass kg, wheel inertia kg m^2, body inertia kg m^2,",
        " * centre-of-mass height m, wheel radius m, gravity m/s^2. */",
    ]
    for name in ("M", "m", "I", "Ip", "l", "r", "g"):
        lines.append(
            f"#define TWR_CFG_{name.upper() if name != 'm' else 'M_WHEELS'} "
            f"((twr_real){real_literal(getattr(p, name), name)})"
        )
    lines += [
        "",
        f"/* The plant the law was designed for: {code} {plant.name} (twr_plant_kind: 0 "
        "the paper's eqs. 1-2, 1 the reaction plant, where the body feels -T). */",
        f"#define TWR_CFG_PLANT {code}",
        "",
    ]
    lines += hardware_record() if hardware is None else hardware
    lines += _law_lines(controller)
    lines += ["", "#endif /* TWR_CONFIG_H */", ""]
    return "\n".join(lines)
