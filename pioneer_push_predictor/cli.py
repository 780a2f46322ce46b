"""``pioneer-push``: the project's command line (docs/interfaces.md).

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


_PKG = "pioneer_push_predictor.commands"

#: The subcommands, in the order ``--help`` lists them (one line each, to merge easily).
COMMANDS: tuple[Command, ...] = (
    Command("objects", f"{_PKG}.objects", "list the object library"),
    Command("collect", f"{_PKG}.collect", "simulate pushes into a dataset file"),
    Command("train", f"{_PKG}.train", "train a model file from a training set"),
    Command("evaluate", f"{_PKG}.evaluate", "evaluate predictors on test objects (Table I)"),
    Command("demo", f"{_PKG}.demo", "the main job: the node chain on novel objects, pictures"),
    Command("bringup", f"{_PKG}.bringup", "run the node chain until Ctrl-C"),
    Command("predict", f"{_PKG}.predict", "call /predict_push and print the answer"),
    Command("record", f"{_PKG}.record", "record topics into a bag"),
    Command("replay", f"{_PKG}.replay", "replay a bag"),
    Command("bag-info", f"{_PKG}.bag_info", "what a bag holds: topics, types, counts, QoS"),
    Command(
        "bag-recover", f"{_PKG}.bag_recover", "a truncated bag's complete messages -> new bag"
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
