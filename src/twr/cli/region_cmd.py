"""``twr region``: the certified stability region of the LFB law (theta_tilde, Omega_0/1)."""

from __future__ import annotations

from twr.analysis.margins import controller_margins
from twr.analysis.region import levels
from twr.cli.common import (
    CliError,
    add_plant_option,
    add_robot_options,
    number,
    output_file,
    print_json,
    robot_from_args,
)
from twr.cli.controller_options import (
    add_lfb_options,
    add_lqr_options,
    check_controller_options,
    lfb_from_args,
)
from twr.cli.region_certify import add_certify_options, check_certify_options, run_certify
from twr.cli.run_options import add_start_options, start_state
from twr.design import lfb_law


def register(sub) -> None:
    p = sub.add_parser(
        "region",
        help="certified stability region of the LFB law (or of the LQR, by SOS)",
        description="theta_tilde, the Omega_0 and Omega_1 levels (corrected and "
        "as printed) and whether an initial state is certified (in Omega_1); with "
        "--controller lqr --certify sos the LQR's region certified by sums of squares "
        "against its empirical region.",
    )
    add_robot_options(p)
    add_plant_option(p)
    add_certify_options(p)
    add_lfb_options(p)
    add_lqr_options(p)
    add_start_options(p, pitch_required=False, pitch_help="initial pitch to test, degrees")
    p.add_argument("--plot", metavar="OUT.png", default=None, help="draw the region to this file")
    p.add_argument(
        "--roa",
        type=number(0, 1e3, unit="s", high_open=False),
        default=None,
        metavar="S",
        help="with --plot: simulate a 31x31 grid for S seconds and draw the outcomes",
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    if args.plot is not None:
        args.plot = _plot_path(args.plot)
    check_certify_options(args)
    check_controller_options(args, lqr_only=("q", "r"))
    if args.controller == "lqr":
        return run_certify(args, args.plot)
    robot = robot_from_args(args)
    params = robot.params
    ctrl = lfb_from_args(robot, args)
    g = ctrl.gains
    plant = robot.plant.name
    law = lfb_law(plant)
    out = {
        **ctrl.describe(),
        "plant": plant,
        **levels(params, ctrl),
        **controller_margins(params, ctrl, plant),
    }
    if args.pitch0 is not None:
        state = start_state(args)
        out["state"] = {
            "pitch_deg": args.pitch0,
            "pitch_rate_deg_s": args.pitch_rate0,
            "speed_m_s": args.speed0,
            "speed_ref_m_s": args.speed_ref,
        }
        out["V1"] = float(ctrl.lyapunov(state, args.speed_ref))
        out["certified"] = bool(ctrl.in_region(state, args.speed_ref))
        if law.printed_constants:
            printed = ctrl.in_region(state, args.speed_ref, "printed")
            out["certified_printed_constants"] = bool(printed)
    if args.roa is not None and not args.plot:
        raise CliError("--roa draws on the plot: give --plot OUT.png too")
    if args.plot:
        out["plot"] = _plot(params, ctrl, args, plant)
    if args.json:
        print_json(out)
        return 0
    print(f"k1 = {g.k1:.6g}, kd = {g.kd:.6g}, kv = {g.kv:.6g}, kw = {g.kw:.6g}")
    tt = out["theta_tilde_deg"]
    print(f"{plant} plant: theta_tilde = {tt:.4f} deg ({law.tilt_limit})")
    print(
        f"certified tilt {out['certified_tilt_deg']:.4f} deg (where the singularity guard "
        "stops the law)"
    )
    for k in ("0", "1"):
        level, printed = out[f"omega{k}_level"], out.get(f"omega{k}_level_printed")
        extra = f"   (printed constant: {printed:.6g})" if printed is not None else ""
        print(f"Omega_{k}: V{k} < {level:.6g}{extra}")
    if args.pitch0 is not None:
        verdict = "certified (in Omega_1)" if out["certified"] else "not certified"
        print(
            f"state pitch {args.pitch0:g} deg, rate {args.pitch_rate0:g} deg/s, speed "
            f"{args.speed0:g} m/s: V1 = {out['V1']:.6g}, {verdict}"
        )
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _plot(params, ctrl, args, plant: str) -> str:
    from twr.analysis.region import empirical_roa
    from twr.figures.plotting import figure_png
    from twr.figures.region_plot import plane_grid, region_figure
    from twr.util.serialise import write_atomic

    theta, rate = plane_grid(ctrl)
    roa = None
    if args.roa is not None:
        roa = empirical_roa(
            params, ctrl, theta[::8], rate[::8], t_final=args.roa, speed=args.speed0,
            speed_ref=args.speed_ref, plant=plant,
        )  # fmt: skip
    fig = region_figure(ctrl, speed=args.speed0, speed_ref=args.speed_ref, roa=roa)
    write_atomic(args.plot, figure_png(fig, dpi=120, fmt=args.plot.suffix[1:].lower()))
    return str(args.plot)


def _plot_path(text: str):
    """--plot checked before any computation: a writable file whose suffix names a format."""
    from matplotlib.figure import Figure

    path = output_file(text, "--plot")
    kinds = sorted(Figure().canvas.get_supported_filetypes())
    if path.suffix[1:].lower() not in kinds:
        raise CliError(f"--plot must end in one of .{', .'.join(kinds)}; got {path.name!r}")
    return path
