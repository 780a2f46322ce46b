"""Run many independent jobs — rollouts, predictions — in order, with a progress bar.

:func:`run_jobs` maps a module-level function over typed job records on a backend:

- ``processes`` (default): this machine's cores through :class:`ProcessPoolExecutor`
  (``workers`` = 1 runs in this process);
- ``ray``: a Ray cluster (``pip install .[ray]``; ``address`` None starts a local
  instance with ``workers`` CPUs, ``"auto"`` or ``"ray://host:10001"`` joins a running
  one).

Every job carries its own seed, so results depend neither on ``workers`` nor on the
backend. Workers keep expensive objects (compiled MuJoCo worlds, loaded models) in
:func:`worker_cache`; the cache lives as long as the worker process and, in this process,
is cleared when :func:`run_jobs` returns.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any, TypeVar

from pioneer_push_predictor.experiments.errors import ExperimentError

J = TypeVar("J")
R = TypeVar("R")
T = TypeVar("T")


class Backend(Enum):
    """Where jobs run."""

    PROCESSES = "processes"
    RAY = "ray"


@dataclass(frozen=True)
class RunOptions:
    """How to run a batch of jobs: ``workers`` processes (or Ray CPUs), a progress bar,
    the backend and (Ray only) the cluster ``address``."""

    workers: int = 1
    progress: bool = False
    backend: Backend = Backend.PROCESSES
    address: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.workers, int) or self.workers < 1:
            msg = f"workers must be an integer of at least 1, got {self.workers!r}"
            raise ExperimentError(msg)
        object.__setattr__(self, "backend", Backend(self.backend))
        if self.address is not None and self.backend is not Backend.RAY:
            msg = "a cluster address needs the ray backend"
            raise ExperimentError(msg)


_CACHE: dict[Hashable, Any] = {}


def worker_cache(key: Hashable, make: Callable[[], T]) -> T:
    """The value cached under ``key`` in this process, made by ``make()`` the first time."""
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def clear_worker_cache() -> None:
    """Forget everything :func:`worker_cache` holds in this process."""
    _CACHE.clear()


def run_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    options: RunOptions | None = None,
    desc: str = "jobs",
    unit: str = "job",
    chunksize: int | None = None,
) -> list[R]:
    """``[fn(job) for job in jobs]``, on ``options``' backend, in the order of ``jobs``.

    ``fn`` must be a module-level function (it is pickled for the workers).
    ``chunksize``: jobs handed to a process at once (default: about 8 chunks per worker).
    """
    from tqdm import tqdm

    options = options or RunOptions()
    jobs = list(jobs)
    bar = tqdm(total=len(jobs), desc=desc, unit=unit, disable=not options.progress, leave=False)
    try:
        if options.backend is Backend.RAY:
            return _run_ray(fn, jobs, options, bar)
        if options.workers == 1 or len(jobs) < 2:
            out = []
            for job in jobs:
                out.append(fn(job))
                bar.update()
            return out
        chunk = chunksize or max(1, len(jobs) // (8 * options.workers))
        with ProcessPoolExecutor(max_workers=options.workers) as pool:
            out = []
            for result in pool.map(fn, jobs, chunksize=chunk):
                out.append(result)
                bar.update()
            return out
    finally:
        bar.close()
        clear_worker_cache()


#: Results collected per ``ray.wait`` round (at most), and the round's timeout (s).
RAY_BATCH = 64
RAY_WAIT_S = 1.0


def _run_ray(fn: Callable[[J], R], jobs: list[J], options: RunOptions, bar) -> list[R]:
    """The jobs as Ray tasks, one each; results in the order of ``jobs``.

    Without ``address`` a local Ray instance with ``workers`` CPUs is started (once per
    process; Ray stops it when the process exits). With one, this process joins that
    cluster and ships this package's source to it (``runtime_env`` ``py_modules``), so the
    nodes need only the same third-party packages. An exception raised by a job is raised
    here as itself (not wrapped in Ray's task error).
    """
    try:
        import ray
    except ImportError as err:
        msg = "the ray backend needs Ray: pip install '.[ray]' (or make setup-ray)"
        raise ExperimentError(msg) from err
    if not ray.is_initialized():
        _init_ray(ray, options)
    remote = ray.remote(fn)
    refs = [remote.remote(job) for job in jobs]
    index = {ref: i for i, ref in enumerate(refs)}
    out: list[Any] = [None] * len(refs)
    pending = list(refs)
    try:
        while pending:
            n = min(len(pending), RAY_BATCH)
            done, pending = ray.wait(pending, num_returns=n, timeout=RAY_WAIT_S)
            for ref, result in zip(done, ray.get(done), strict=True):
                out[index[ref]] = result
                bar.update()
    except ray.exceptions.RayTaskError as err:
        for ref in pending:
            ray.cancel(ref)
        cause = err.cause
        if isinstance(cause, Exception):
            raise cause from None
        raise
    return out


def _init_ray(ray: Any, options: RunOptions) -> None:
    import pioneer_push_predictor

    # No usage reports to Ray's servers unless the user asks for them.
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

    if options.address is None:
        ray.init(
            address="local",  # a new instance, even where a cluster runs on this machine
            num_cpus=options.workers,
            include_dashboard=False,
            log_to_driver=False,
            configure_logging=False,
        )
        return
    package = Path(pioneer_push_predictor.__file__).resolve().parent
    try:
        ray.init(
            address=options.address,
            log_to_driver=False,
            configure_logging=False,
            runtime_env={"py_modules": [str(package)]},
        )
    except (ConnectionError, RuntimeError, ValueError) as err:
        msg = f"cannot join the Ray cluster at {options.address!r}: {err}"
        raise ExperimentError(msg) from err
