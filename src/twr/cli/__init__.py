"""The ``twr`` command line. Each command lives in its own module with a ``register``
function; add new ones to :data:`COMMANDS`."""

from __future__ import annotations

import importlib
import os
import re
import sys

from twr.cli.common import CliError, OneLineParser

__all__ = ["main", "COMMANDS"]

#: Modules of this package that define a command (``register(subparsers)``), in help order.
COMMANDS = (
    "params_cmd",
    "simulate_cmd",
    "region_cmd",
    "experiment_cmd",
    "reproduce_cmd",
    "web_cmd",
    "export_cmd",
    "sil_cmd",
    "bench_cmd",
    "sweep_cmd",
    "arena_cmd",
    "animate_cmd",
    "compare_cmd",
    "contact_cmd",
    "drive_cmd",
    "mujoco_cmd",
)


def build_parser() -> OneLineParser:
    parser = OneLineParser(
        prog="twr",
        description="Design, verify and simulate controllers for two-wheeled self-balancing "
        "robots (LFB and LQR).",
    )
    from twr import __version__

    parser.add_argument("--version", action="version", version=f"twr {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    parser.commands = sub.choices
    return parser


#: Option names without an underscore that the library's messages use as they are.
TYPED_AS_OPTION = ("dt", "k1", "kd", "kv", "kw", "seed")


def as_typed(message: str, command_parser) -> str:
    """A library message in the words of the command line, on one line: the keyword names
    of the library (``t_final``, ``record_every``, ``dt``...) become the options of the
    command that set them (``--t-final``, ``--record-every``, ``--dt``). Only names with an
    underscore and those of :data:`TYPED_AS_OPTION` are rewritten: one-letter names such as
    ``r`` are also robot-file keys, where the library's word is the user's."""
    for action in command_parser._actions:
        dest, options = action.dest, [o for o in action.option_strings if o.startswith("--")]
        if options and ("_" in dest or dest in TYPED_AS_OPTION):
            message = re.sub(rf"(?<![\w.-]){re.escape(dest)}(?![\w-])", options[0], message)
    return " ".join(message.split())


#: Options whose value is a comma-separated list of numbers that may start with a minus sign.
NUMBER_LIST_OPTIONS = ("--K", "--q", "--noise", "--push")


def join_number_lists(argv: list[str]) -> list[str]:
    """``--K -10,-400,-60`` as ``--K=-10,-400,-60``: argparse takes a value that starts with
    "-" and is not a plain number for an option, so the documented form would fail."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if tok in NUMBER_LIST_OPTIONS and nxt is not None and nxt[:2] != "--" and nxt[:1] == "-":
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: sys.argv); return the exit code."""
    parser = build_parser()
    argv = join_number_lists(list(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    args.argv = argv  # recorded in the metrics files (twr.util.provenance)
    try:
        return int(args.run(args) or 0)
    except CliError as exc:
        print(f"twr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # validation errors of the library name the field and range
        message = as_typed(str(exc), parser.commands[args.command])
        print(f"twr {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: long C rollouts run in chunks, so this comes soon
        print(f"twr {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (twr ... | head): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
