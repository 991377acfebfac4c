"""``twr arena``: every law through the arena's protocol on one robot and plant, a
leaderboard of robustness scores (the library is :mod:`twr.arena`, docs/arena.md)."""

from __future__ import annotations

from pathlib import Path

from twr.arena import ENTRANTS, entry_line, run_arena, sizes
from twr.arena.entrants import NOT_BY_DEFAULT, default_roster
from twr.arena.kinds import KIND_NAMES, point_label, points
from twr.arena.plugins import RUN_LIMIT_S, STEP_LIMIT_S, load_plugin
from twr.cli.common import (
    CliError,
    add_dask_options,
    add_plant_option,
    number,
    output_folder,
    print_json,
)
from twr.params import PRESETS
from twr.robot import load_robot, robot_preset
from twr.util.outputs import check_output_folder, locked
from twr.util.serialise import write_json

#: The file of --out that holds the whole result.
RESULT_FILE = "arena.json"


def register(sub) -> None:
    """Add the ``arena`` command to the subparsers ``sub``."""
    p = sub.add_parser(
        "arena",
        help="every law through the same protocol, scored for robustness",
        description="Run the built-in laws (and your own, --controller FILE.py:Class) through "
        "the arena's protocol on one robot and plant: nominal metrics, robustness scores over "
        "the grids of eight perturbation kinds, an equal tuning budget, the step's cost "
        "(docs/arena.md). With --out every finished unit is stored as it finishes; --resume "
        "computes only the missing ones.",
    )
    p.add_argument("--quick", action="store_true", help="the small grids and short runs")
    p.add_argument(
        "--robot",
        default="paper",
        metavar="paper|hobby|FILE",
        help="a preset robot or a robot file (default paper)",
    )
    add_plant_option(p, "the paper's for the presets, the robot file's for a file")
    p.add_argument(
        "--entrants",
        default=",".join(default_roster()),
        metavar="NAMES",
        help=f"built-in laws of {','.join(ENTRANTS)}, comma-separated, or 'none' (default "
        f"{','.join(default_roster())}: {', '.join(NOT_BY_DEFAULT)} only when named)",
    )
    p.add_argument(
        "--controller",
        action="append",
        default=[],
        metavar="FILE.py:Class",
        help="your own law, a class built as Class(params, plant) (repeatable)",
    )
    p.add_argument("--no-tune", action="store_true", help="skip the tuning searches")
    p.add_argument(
        "--step-limit",
        type=number(0, 3600, unit="s"),
        default=STEP_LIMIT_S,
        metavar="S",
        help=f"longest one call of a plug-in may take, s (default {STEP_LIMIT_S:g})",
    )
    p.add_argument(
        "--run-limit",
        type=number(0, 86400, unit="s"),
        default=RUN_LIMIT_S,
        metavar="S",
        help=f"longest one run may spend in a plug-in, s (default {RUN_LIMIT_S:g})",
    )
    p.add_argument("--out", metavar="DIR", default=None, help=f"store units and {RESULT_FILE}")
    p.add_argument("--resume", action="store_true", help="reuse the finished units of --out")
    add_dask_options(
        p,
        None,
        "run the units on Dask: a local cluster of processes or threads, or a scheduler "
        "address tcp://host:port (default: here, one after the other)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def _robot(args):
    if args.robot in PRESETS:
        robot = robot_preset(args.robot)
    elif Path(args.robot).is_file():
        robot = load_robot(args.robot)
    else:
        raise CliError(
            f"--robot must be one of {sorted(PRESETS)} or a robot file; got {args.robot!r}"
        )
    return robot.on(args.plant) if args.plant else robot


def _contenders(args) -> list[str]:
    names = [] if args.entrants == "none" else [n.strip() for n in args.entrants.split(",")]
    unknown = [n for n in names if n not in ENTRANTS]
    if unknown or not (names or args.controller):
        raise CliError(
            f"--entrants must be names of {list(ENTRANTS)} or 'none' (with --controller); "
            f"got {args.entrants!r}"
        )
    plugins = []
    for spec in args.controller:
        path, _, cls = spec.rpartition(":")
        plugins.append(f"{Path(path).resolve()}:{cls}" if path else spec)
    for spec in plugins:
        try:
            load_plugin(spec)  # a malformed spec or a missing file is bad input
        except ValueError as exc:
            raise CliError(str(exc)) from None
        except Exception:  # a file that fails to import is the entrant's fault, reported later
            pass
    return names + plugins


def _dask_mapper(client):
    from distributed import as_completed

    def mapper(fn, tasks):
        futures = {client.submit(fn, task, pure=False): i for i, task in enumerate(tasks)}
        for future in as_completed(futures):
            yield futures[future], future.result()

    return mapper


def _grid_lines(result) -> list[str]:
    """Each kind's grid, and the engines its runs took (over every entry)."""
    size = sizes(result["size"]["quick"])
    lines = []
    for kind in KIND_NAMES:
        labels = ", ".join(point_label(kind, p) for p in points(kind, size))
        engines = sorted(
            {e for entry in result["entries"] if not entry.get("error")
             for e in entry["grids"][kind].get("engines", [])}
        )  # fmt: skip
        lines.append(f"  {kind} [{', '.join(engines) or 'not run'}]: {labels}")
    return lines


def run(args) -> int:
    """Run the arena and print the leaderboard (or JSON)."""
    robot = _robot(args)
    contenders = _contenders(args)
    out = None if args.out is None else output_folder(args.out)
    if args.resume and out is None:
        raise CliError("--resume needs --out DIR (where the finished units are)")
    from twr.experiments import code_version

    kwargs = dict(
        resume=args.resume,
        version=code_version(),
        progress=not args.no_progress,
        tune_laws=not args.no_tune,
        step_limit_s=args.step_limit,
        run_limit_s=args.run_limit,
    )
    client = cluster = None
    if args.scheduler is not None:
        from twr.interop.sweep.run import open_client

        client, cluster = open_client(args.scheduler, int(args.workers))
        kwargs["mapper"] = _dask_mapper(client)
    try:
        if out is not None:
            check_output_folder(out, "arena", owned_if="manifest.json")
            with locked(out):
                result = run_arena(contenders, robot, sizes(args.quick), out=out, **kwargs)
                write_json(out / RESULT_FILE, result)
        else:
            result = run_arena(contenders, robot, sizes(args.quick), **kwargs)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    if args.json:
        print_json(result)
        return 0
    print(
        f"arena: {result['robot']} on the {result['plant']} plant{' (quick)' if args.quick else ''}"
    )
    print(result["success_rule"])
    print(result["score_rule"])
    print("grids [engines]:")
    print("\n".join(_grid_lines(result)))

    def rank(entry):
        score = entry.get("robustness_score")
        return -1.0 if score is None or score != score else -score  # errors and NaN last

    ranked = sorted(result["entries"], key=rank)
    for entry in ranked:
        print(entry_line(entry))
    if out is not None:
        print(f"wrote {out / RESULT_FILE}")
    return 0
