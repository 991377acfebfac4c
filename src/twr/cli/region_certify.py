"""``twr region --controller lqr --certify sos``: the LQR's certified region by sums of squares
(:mod:`twr.analysis.sos_region`) against its empirical region of attraction."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.region import empirical_roa
from twr.analysis.sos_region import SOS_SOLVERS, certified_mask, certify_lqr, compare_with_roa
from twr.cli.common import CliError, print_json, robot_from_args
from twr.cli.controller_options import add_controller_option, lqr_from_args
from twr.cli.run_options import add_torque_limit, start_state

__all__ = ["add_certify_options", "run_certify", "DEFAULT_ROA_HORIZON_S", "ROA_GRID_POINTS"]

#: Horizon of the empirical region the certificate is compared with when --roa is not
#: given, s: the LQR baselines settle within a few seconds.
DEFAULT_ROA_HORIZON_S = 10.0
#: Points per axis of that region's (theta, thetadot) grid.
ROA_GRID_POINTS = 31
#: The Lyapunov degrees the SOS search supports (the Riccati quadratic).
DEGREES = (2,)


def add_certify_options(parser) -> None:
    """--controller, --certify, --degree and --solver of ``twr region``."""
    add_controller_option(
        parser, default="lfb", help="lfb: the analytic Omega_1 (default); lqr: needs --certify sos"
    )
    parser.add_argument(
        "--certify",
        choices=("sos",),
        default=None,
        help="sos: the largest sublevel set of the LQR's Riccati V certified by sums of squares",
    )
    parser.add_argument(
        "--degree",
        type=int,
        default=None,
        metavar="D",
        help="degree of the Lyapunov function of --certify sos (only 2, the Riccati V, for now)",
    )
    add_torque_limit(
        parser,
        "with --certify sos: the wheel-torque limit the certificate and the empirical region "
        "assume, N m (default none)",
    )
    parser.add_argument(
        "--solver",
        choices=[s.lower() for s in SOS_SOLVERS],
        default=None,
        help=f"SDP solver of --certify sos (default {SOS_SOLVERS[0].lower()})",
    )


def check_certify_options(args) -> None:
    """Refuse --certify options without --controller lqr, and the reverse."""
    if args.controller == "lfb":
        given = [
            f"--{n.replace('_', '-')}"
            for n in ("certify", "degree", "solver", "torque_limit")
            if getattr(args, n) is not None
        ]
        if given:
            raise CliError(
                f"{', '.join(given)} {'needs' if len(given) == 1 else 'need'} --controller "
                "lqr (the LFB's Omega_1 is analytic)"
            )
        return
    if args.certify is None:
        raise CliError("--controller lqr needs --certify sos (the LQR has no analytic region)")
    if args.degree is not None and args.degree not in DEGREES:
        raise CliError(
            f"--degree must be one of {list(DEGREES)} (the Riccati V); got {args.degree}"
        )


def _grid(cert):
    theta = np.linspace(-89.5, 89.5, ROA_GRID_POINTS)
    sub_inv = np.linalg.inv(cert.P[1:, 1:])
    rate = math.degrees(math.sqrt(max(cert.rho, 0.0) * sub_inv[1, 1]))
    rate_max = max(30.0, 2.0 * rate)
    return theta, np.linspace(-rate_max, rate_max, ROA_GRID_POINTS)


def run_certify(args, plot_path=None) -> int:
    """Certify the LQR of the parsed options, compare with its empirical region, print (JSON
    or text) and draw to ``plot_path`` if given."""
    try:
        import cvxpy  # noqa: F401 (the optional "sos" extra)
    except ImportError:
        raise CliError("--certify sos needs cvxpy: pip install 'twr[sos]'") from None
    if args.speed0 != args.speed_ref:
        raise CliError("--certify sos compares at zero speed error: give --speed0 = --speed-ref")
    robot = robot_from_args(args)
    params, plant = robot.params, robot.plant.name
    ctrl = lqr_from_args(robot, args)
    solver = (args.solver or SOS_SOLVERS[0].lower()).upper()
    limit = args.torque_limit
    cert = certify_lqr(params, ctrl, plant=plant, solver=solver, torque_limit=limit)
    theta, rate = _grid(cert)
    horizon = DEFAULT_ROA_HORIZON_S if args.roa is None else args.roa
    roa = empirical_roa(
        params, ctrl, theta, rate, t_final=horizon, speed=args.speed0,
        speed_ref=args.speed_ref, plant=plant, torque_limit=limit,
    )  # fmt: skip
    comparison = compare_with_roa(cert, roa)
    out = {
        "controller": "lqr",
        "plant": plant,
        **ctrl.describe(),
        "certify": "sos",
        "degree": cert.degree,
        "torque_limit_Nm": limit,
        "certified_tilt_deg": cert.certified_tilt_deg,
        "certified_fraction_of_empirical": comparison["certified_fraction_of_empirical"],
        "verified_by_sampling": cert.verified_by_sampling,
        "verified": cert.verified,
        "solver": cert.solver.lower(),
        "solve_time_s": cert.solve_time_s,
        "certificate": cert.to_dict(),
        "empirical": {
            **roa.to_dict(),
            "t_final_s": horizon,
            "pitch_deg": [float(theta[0]), float(theta[-1])],
            "pitch_rate_deg_s": [float(rate[0]), float(rate[-1])],
            "points_per_axis": ROA_GRID_POINTS,
        },
        "comparison": comparison,
    }
    if args.pitch0 is not None:
        state = start_state(args)
        out["state"] = {"pitch_deg": args.pitch0, "pitch_rate_deg_s": args.pitch_rate0}
        out["certified"] = bool(certified_mask(cert, state, args.speed_ref))
    if plot_path is not None:
        out["plot"] = _plot(cert, roa, plot_path)
    if args.json:
        print_json(out)
        return 0
    verdict = "verified" if cert.verified else "NOT verified (reported, not certified)"
    print(
        f"{plant} plant, {ctrl.name}: SOS certifies V <= {cert.rho:.6g} ({verdict}); rest tilt "
        f"{cert.certified_tilt_deg:.2f} deg; {cert.solver.lower()} {cert.solve_time_s:.1f} s "
        f"over {cert.bisection['steps']} levels"
    )
    print(
        f"empirical region ({horizon:g} s, {ROA_GRID_POINTS}x{ROA_GRID_POINTS} grid): "
        f"converged {roa.converged_fraction:.0%}; the certificate covers "
        f"{comparison['certified_fraction_of_empirical']:.1%} of it"
    )
    if "certified" in out:
        verdict = "certified" if out["certified"] else "not certified"
        print(f"state pitch {args.pitch0:g} deg: {verdict}")
    if plot_path is not None:
        print(f"wrote {plot_path}")
    return 0


def _plot(cert, roa, path) -> str:
    from twr.figures.plotting import figure_png
    from twr.figures.sos_region_plot import RegionPanel, certified_regions_figure
    from twr.util.serialise import write_atomic

    title = f"{cert.law} on the {cert.plant} plant"
    fig = certified_regions_figure([RegionPanel(title, roa, cert)])
    write_atomic(path, figure_png(fig, dpi=120, fmt=path.suffix[1:].lower()))
    return str(path)
