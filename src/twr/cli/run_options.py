"""Command-line options of a closed-loop run: start state, horizon, step, torque limit,
sampling, feedback path (noise, delay), integration method, and the disturbances (a push, a
slope)."""

from __future__ import annotations

import argparse
import math

from twr.cli.common import CliError, number
from twr.hardware.sensing import MAX_DELAY_PERIODS, SensorModel
from twr.plants.impulse import MAX_HEIGHT, MAX_IMPULSE, Push
from twr.plants.slope import MAX_SLOPE_DEG
from twr.util.provenance import provenance

__all__ = [
    "add_start_options",
    "add_run_options",
    "add_t_final",
    "sensor_from_args",
    "run_kwargs",
    "start_state",
    "run_inputs",
    "add_disturbance_options",
    "disturbance_kwargs",
    "parse_push",
]


def add_start_options(p: argparse.ArgumentParser, *, pitch_required: bool, pitch_help: str):
    """The initial state and speed reference: --pitch0, --pitch-rate0 (degrees), --speed0
    and --speed-ref (m/s), with the same ranges in every command."""
    p.add_argument(
        "--pitch0",
        type=number(-90, 90, unit="deg"),
        required=pitch_required,
        default=None,
        metavar="DEG",
        help=pitch_help,
    )
    p.add_argument(
        "--pitch-rate0",
        type=number(unit="deg/s"),
        default=0.0,
        metavar="DEG/S",
        help="initial pitch rate, deg/s (default 0)",
    )
    p.add_argument(
        "--speed0",
        type=number(-50, 50, unit="m/s"),
        default=0.0,
        metavar="M/S",
        help="initial speed, m/s (default 0)",
    )
    p.add_argument(
        "--speed-ref",
        type=number(-50, 50, unit="m/s"),
        default=0.0,
        metavar="M/S",
        help="speed reference, m/s (default 0)",
    )


def add_run_options(p, *, pitch_required: bool = True) -> None:
    """The start, horizon, step, limit, sampling, feedback-path and method options (a command
    that does without --pitch0 in some of its modes checks it itself)."""
    add_start_options(
        p, pitch_required=pitch_required, pitch_help="initial pitch from the upright, degrees"
    )
    p.add_argument(
        "--x0",
        type=number(-1e6, 1e6, unit="m"),
        default=0.0,
        metavar="M",
        help="initial wheel travel, m (default 0; only a position-feedback LQR reads it)",
    )
    p.add_argument(
        "--record-every",
        type=number(0, 1e9, unit="steps", integer=True),
        default=1,
        metavar="N",
        help="keep every N-th integration step in the trajectory (default 1)",
    )
    add_t_final(p, 20.0)
    p.add_argument(
        "--dt",
        type=number(0, 0.1, unit="s", high_open=False),
        default=1e-3,
        metavar="S",
        help="integration step, s (default 0.001)",
    )
    add_torque_limit(p, "symmetric wheel-torque limit, N m (default none)")
    add_control_period(
        p, "sampled control with zero-order hold, a multiple of --dt (default: continuous)"
    )
    g = p.add_argument_group("feedback path of a sampled controller (needs --control-period)")
    g.add_argument(
        "--noise",
        type=_noise,
        default=None,
        metavar="V,P,R",
        help="std of white measurement noise on speed (m/s), pitch (deg), pitch rate (deg/s)",
    )
    g.add_argument(
        "--delay",
        type=number(
            0,
            MAX_DELAY_PERIODS,
            unit="control periods",
            low_open=False,
            high_open=False,
            integer=True,
        ),
        default=0,
        metavar="N",
        help="transport delay from measurement to torque, in control periods (default 0)",
    )
    g.add_argument(
        "--seed",
        type=number(0, 2**63, low_open=False, integer=True),
        default=0,
        help="seed of the noise, an integer >= 0 (default 0)",
    )
    p.add_argument(
        "--method",
        choices=("rk4", "reference"),
        default="rk4",
        help="fixed-step RK4 (default) or the adaptive DOP853 reference",
    )


def add_t_final(p, default: float | None, text: str | None = None) -> None:
    """Add --t-final (the horizon, s, in (0, 1e4]) with the command's ``default`` (None: the
    command computes one, which ``text`` says) to ``p``."""
    p.add_argument(
        "--t-final",
        type=number(0, 1e4, unit="s", high_open=False),
        default=default,
        metavar="S",
        help=text or f"horizon, s (default {default:g})",
    )


def add_torque_limit(p, text: str) -> None:
    """Add --torque-limit (N m, > 0, default None) with the help ``text`` to ``p``."""
    p.add_argument(
        "--torque-limit",
        type=number(0, math.inf, unit="N m"),
        default=None,
        metavar="NM",
        help=text,
    )


def add_control_period(p, text: str) -> None:
    """Add --control-period (s, in (0, 1], default None) with the help ``text`` to ``p``."""
    period = number(0, 1, unit="s", high_open=False)
    p.add_argument("--control-period", type=period, default=None, metavar="S", help=text)


def _noise(text: str):
    try:
        v, p, r = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be three numbers V,P,R >= 0 (m/s, deg, deg/s); got {text!r}"
        ) from None
    if not all(math.isfinite(x) and x >= 0 for x in (v, p, r)):
        raise argparse.ArgumentTypeError(
            f"must be three numbers V,P,R >= 0 (m/s, deg, deg/s); got {text!r}"
        )
    return (0.0, v, math.radians(p), math.radians(r))


def sensor_from_args(args):
    """The SensorModel of --noise/--delay/--seed, or None for an ideal feedback path."""
    if args.noise is None and args.delay == 0:
        return None
    if args.control_period is None:
        raise CliError("--noise and --delay need a sampled controller: give --control-period")
    return SensorModel(noise_std=args.noise or (0.0,) * 4, delay_periods=args.delay, seed=args.seed)


def run_kwargs(args, robot) -> dict:
    """The :func:`twr.simulate` keywords of the options of :func:`add_run_options`, on the
    plant of ``robot``."""
    return dict(
        plant=robot.plant,
        t_final=args.t_final,
        dt=args.dt,
        speed_ref=args.speed_ref,
        torque_limit=args.torque_limit,
        control_period=args.control_period,
        sensor=sensor_from_args(args),
        method=args.method,
        record_every=args.record_every,
    )


def start_state(args) -> list[float]:
    """The physical initial state (x m, xdot m/s, theta rad, thetadot rad/s) of the options."""
    return [
        getattr(args, "x0", 0.0),
        args.speed0,
        math.radians(args.pitch0),
        math.radians(args.pitch_rate0),
    ]


def run_inputs(args, robot, controllers) -> dict:
    """Everything a run's metrics depend on, for its metrics.json: the robot, each controller
    with its gains, the start, the run options, the command line, version and commit."""
    return provenance(
        getattr(args, "argv", None),
        robot=robot.params.to_dict(),
        controllers={c.name: c.describe() for c in controllers},
        initial_state={
            "x_m": getattr(args, "x0", 0.0),
            "speed_m_s": args.speed0,
            "pitch_deg": args.pitch0,
            "pitch_rate_deg_s": args.pitch_rate0,
        },
        run={
            "plant": robot.plant.name,
            "t_final_s": args.t_final,
            "dt_s": args.dt,
            "record_every": args.record_every,
            "speed_ref_m_s": args.speed_ref,
            "torque_limit_Nm": args.torque_limit,
            "control_period_s": args.control_period,
            "noise_std": _typed_noise(args.noise),
            "delay_periods": args.delay,
            "seed": args.seed,
            "method": args.method,
        },
    )


def _typed_noise(noise):
    """The --noise standard deviations in the units they are typed in."""
    if noise is None:
        return None
    _, v, p, r = noise
    return {"speed_m_s": v, "pitch_deg": math.degrees(p), "pitch_rate_deg_s": math.degrees(r)}


_PUSH_FORM = (
    f"J[@T[,H]]: impulse J in [-{MAX_IMPULSE:g}, {MAX_IMPULSE:g}] N s, time T >= 0 s "
    f"(default 0), height H in [0, {MAX_HEIGHT:g}] m above the axle (default: the centre of mass)"
)


def parse_push(text: str) -> Push:
    """A :class:`~twr.plants.impulse.Push` from ``J[@T[,H]]`` (see :data:`_PUSH_FORM`)."""
    impulse, _, rest = text.partition("@")
    time, _, height = rest.partition(",")
    try:
        values = [float(impulse), float(time) if time else 0.0, float(height) if height else None]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {_PUSH_FORM}; got {text!r}") from None
    try:
        return Push(*values)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc} ({text!r})") from None


def add_disturbance_options(p) -> None:
    """--push J[@T[,H]] and --slope DEG."""
    g = p.add_argument_group("disturbances (the numpy and DOP853 engines)")
    g.add_argument(
        "--push",
        type=parse_push,
        default=None,
        metavar="J[@T[,H]]",
        help=f"a horizontal push on the body: {_PUSH_FORM}; T a multiple of --dt",
    )
    g.add_argument(
        "--slope",
        type=number(-MAX_SLOPE_DEG, MAX_SLOPE_DEG, unit="deg", low_open=False, high_open=False),
        default=0.0,
        metavar="DEG",
        help="the floor inclined by DEG degrees, + rising forward (default 0); the pitch is "
        "still measured from the vertical",
    )


def disturbance_kwargs(args) -> dict:
    """The :func:`twr.simulate` keywords of :func:`add_disturbance_options`."""
    return {"push": args.push, "slope": math.radians(args.slope)}
