"""The options every long command shares: how many workers, and on which backend."""

from __future__ import annotations

import argparse


def add_run_arguments(parser: argparse.ArgumentParser, default_workers: int = 1) -> None:
    """``--workers``, ``--backend`` and ``--address``."""
    parser.add_argument(
        "--workers",
        type=int,
        default=default_workers,
        help=f"processes (or Ray CPUs) to run the simulations on (default {default_workers})",
    )
    parser.add_argument(
        "--backend",
        choices=("processes", "ray"),
        default="processes",
        help="processes: this machine's cores (default); ray: a Ray cluster (pip install .[ray])",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="Ray cluster to join (e.g. auto or ray://head:10001); default: a local Ray",
    )


def run_options(args: argparse.Namespace, progress: bool = True):
    """The :class:`~pioneer_push_predictor.experiments.RunOptions` of parsed arguments."""
    from pioneer_push_predictor.experiments import RunOptions

    return RunOptions(
        workers=args.workers, progress=progress, backend=args.backend, address=args.address
    )
