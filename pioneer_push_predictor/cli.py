"""``pioneer-push``: the project's command line (SPEC §5).

Each subcommand lives in its own module, listed in :data:`COMMANDS`; those modules keep
their top-level imports light (heavy libraries are imported inside ``run``), so that
building the parser and ``pioneer-push --help`` stay fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence
from typing import NamedTuple

from pioneer_push_predictor import __version__


class Command(NamedTuple):
    """A subcommand: ``module`` defines ``add_arguments(parser)`` and ``run(args) -> int``."""

    name: str
    module: str
    help: str


#: The subcommands, in the order ``--help`` lists them.
COMMANDS: tuple[Command, ...] = (
    Command("objects", "pioneer_push_predictor.commands.objects", "list the object library"),
    Command(
        "collect",
        "pioneer_push_predictor.commands.collect",
        "simulated pushes -> dataset file (.npz)",
    ),
)


def build_parser(commands: Sequence[Command] = COMMANDS) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pioneer-push",
        description="Feature-based push prediction for a Pioneer 3-DX with a bumper.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in commands:
        module = importlib.import_module(command.module)
        p = sub.add_parser(command.name, help=command.help, description=command.help)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    run: Callable[[argparse.Namespace], int] | None = getattr(args, "_run", None)
    if run is None:
        parser.print_help()
        return 0
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
