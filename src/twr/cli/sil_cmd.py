"""``twr sil``: the folder ``twr export-c`` wrote, compiled in float for this host, runs in
the simulated loop, against the Python law of the same design in the same loop."""

from __future__ import annotations

import math
from dataclasses import replace

from twr.cli.common import CliError, add_plant_option, number, print_json
from twr.cli.hardware_options import ESTIMATORS, add_estimator_option, add_sensors_option
from twr.cli.run_options import add_control_period, add_t_final
from twr.firmware.sil import CompilerMissing, FirmwareFault, TimeLimits, sil_simulate
from twr.hardware.instruments import INSTRUMENT_PRESETS
from twr.sim.loop import SimStatus

__all__ = ["register"]

#: --estimator of the folder's own C filter.
FIRMWARE = "firmware"


def register(sub) -> None:
    """Add the ``sil`` command to the subparsers ``sub``."""
    p = sub.add_parser(
        "sil",
        help="run an export-c folder (float, on this host) in the simulated loop",
        description="Compile the folder of twr export-c in float for this host, call its "
        "example.c control step at the control period with the simulated readings, and "
        "compare the pitch with the Python sampled loop of the same design.",
    )
    p.add_argument("folder", metavar="FOLDER", help="a folder written by twr export-c")
    p.add_argument("--pitch0", type=number(-90, 90, unit="deg"), required=True, metavar="DEG")
    add_t_final(p, 5.0)
    p.add_argument(
        "--dt", type=number(0, 0.1, unit="s"), default=1e-3, metavar="S", help="RK4 step, s"
    )
    add_control_period(p, "s, a multiple of --dt (default: the one twr_config.h records)")
    add_plant_option(p, "the one twr_config.h records the law was designed for")
    add_sensors_option(p, "the instruments read at each control instant", own=False)
    add_estimator_option(
        p,
        "the filter of the --sensors readings; firmware: the folder's own C filter "
        "(export-c --estimator complementary|kalman) against the Python one it mirrors",
        extra=(FIRMWARE,),
    )
    p.add_argument(
        "--seed", type=number(0, 2**63, low_open=False, integer=True), default=0, metavar="N"
    )
    limits = TimeLimits()
    p.add_argument(
        "--init-limit",
        type=number(0, 86400, unit="s", high_open=False),
        default=limits.init,
        metavar="S",
        help=f"longest wait for the firmware's twr_example_init(), s (default {limits.init:g})",
    )
    p.add_argument(
        "--step-limit",
        type=number(0, 86400, unit="s", high_open=False),
        default=limits.step,
        metavar="S",
        help=f"longest wait for one control step of the firmware, s (default {limits.step:g})",
    )
    p.add_argument(
        "--run-limit",
        type=number(0, 86400, unit="s", high_open=False),
        default=limits.run,
        metavar="S",
        help="longest time inside the firmware over the run, s (default "
        f"{limits.run:g}); a crash, an exit or a hang of the firmware is reported, exit code 2",
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def _name(status) -> str:
    return SimStatus(int(status)).name.lower()


def run(args) -> int:
    if (args.sensors is None) != (args.estimator is None):
        raise CliError("--sensors and --estimator go together: give both (or neither)")
    feedback = {}
    if args.sensors is not None:
        feedback["instruments"] = replace(INSTRUMENT_PRESETS[args.sensors], seed=args.seed)
        if args.estimator == FIRMWARE:
            feedback["firmware_estimator"] = True
        else:
            feedback["estimator"] = ESTIMATORS[args.estimator]()
    try:
        result = sil_simulate(
            args.folder,
            initial_state=[0.0, 0.0, math.radians(args.pitch0), 0.0],
            t_final=args.t_final,
            dt=args.dt,
            control_period=args.control_period,
            plant=args.plant,
            limits=TimeLimits(init=args.init_limit, step=args.step_limit, run=args.run_limit),
            **feedback,
        )
    except FirmwareFault as exc:  # the firmware's failure, not twr's: a status for scripts
        if args.json:
            print_json({"status": f"firmware_{exc.kind}", "message": str(exc)})
            return 2
        raise CliError(str(exc)) from None
    except (CompilerMissing, RuntimeError) as exc:
        raise CliError(str(exc)) from None
    report = {
        "status": _name(result.firmware.status),
        "python_status": _name(result.python.status),
        "max_pitch_difference_deg": math.degrees(result.max_pitch_difference),
        "controller": result.firmware.meta["controller"],
        "control_period": result.firmware.meta["control_period"],
        "plant": result.python.meta["plant"],
    }
    if args.json:
        print_json(report)
        return 0
    print(
        f"firmware: {report['status']}; Python sampled loop: {report['python_status']}; "
        f"largest pitch difference {report['max_pitch_difference_deg']:.3g} deg "
        f"({report['controller']}, control period {report['control_period']:g} s)"
    )
    return 0
