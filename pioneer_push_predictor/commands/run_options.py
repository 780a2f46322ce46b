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


def world_argument(text: str) -> str:
    """``--world``: ``nominal``, ``perturbed`` or a world file, checked when parsed (the
    value stays the text, so reports and workers see what the user wrote)."""
    from pioneer_push_predictor.sim.errors import SimError
    from pioneer_push_predictor.sim.hidden import resolve_world

    try:
        resolve_world(text)
    except SimError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def physics_prior_argument(text: str) -> str:
    """``--physics-prior``: "" (the predictors' own prior) or a world file with hidden
    ranges, checked when parsed."""
    if not text:
        return ""
    from pioneer_push_predictor.predictors import PredictorError
    from pioneer_push_predictor.predictors.physics import prior_of

    try:
        prior_of(text)
    except PredictorError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


#: The help line every ``--world`` shares, after its command's own first words.
WORLD_HELP = (
    "nominal, perturbed (per-push mass, centre of mass, frictions, softness; noisier, "
    "quantised camera on a random mount) or a world file (.yaml, docs/perturbed_world.md)"
)


def add_world_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """``--world`` (default ``nominal``), its help starting with ``what``."""
    parser.add_argument(
        "--world", type=world_argument, default="nominal", help=f"{what}: {WORLD_HELP}"
    )


def run_options(args: argparse.Namespace, progress: bool = True):
    """The :class:`~pioneer_push_predictor.experiments.RunOptions` of parsed arguments."""
    from pioneer_push_predictor.experiments import RunOptions

    return RunOptions(
        workers=args.workers, progress=progress, backend=args.backend, address=args.address
    )
