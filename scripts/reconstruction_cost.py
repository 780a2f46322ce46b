"""What the physics predictor's reconstruction costs: the same pushes simulated from the
reconstructed shape and from the true footprint (validation shapes only).

For each shape and push (``experiments.shape_pushes``: contacts from the shipped model's
query density, every action once) the physics ensemble is rolled out twice with the same
hidden-physics draws: once on the prism reconstructed from the shot's features (what the
predictor has on the robot), once on the object's true footprint and height placed at its
true pose (everything else — the tracked frame, the prior, the kernel density — as the
predictor has it). The difference of the two rows is what the reconstruction costs; the
true-shape row is what the ensemble's prior spread alone leaves. Prints one line per shape
(mean d_norm over the kept predictions, of the best one, and of the members' mean — every
prediction at the ensemble's centre, the hybrid's centring 1) and writes ``<world>.md``
under ``--out``.

    PYTHONPATH=$PWD python scripts/reconstruction_cost.py --world perturbed --workers 2
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from validation_shapes import validation_shapes

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Job:
    """One push of one shape (``path``: its object file or library name)."""

    path: str
    features: object
    push: object
    seed: int
    overrides: tuple[tuple[str, float], ...] = ()


def _physics(true_shape: bool, overrides: tuple[tuple[str, float], ...] = ()):
    from pioneer_push_predictor.geometry import yaw_from_quat
    from pioneer_push_predictor.predictors.physics import PhysicsPredictor, PhysicsSettings
    from pioneer_push_predictor.reconstruction import ReconstructionSettings
    from pioneer_push_predictor.sim import load_object
    from pioneer_push_predictor.sim.objects import ObjectType

    class TrueShape(PhysicsPredictor):
        """The physics predictor with the reconstruction's footprint and height replaced
        by the true ones (``truth``: object file and true start pose, set per push)."""

        truth: tuple[str, np.ndarray] = ("", np.zeros(7))

        def reconstruct(self, query):
            rec = super().reconstruct(query)
            path, pose = self.truth
            spec = load_object(path)
            yaw = float(yaw_from_quat(pose[3:]))
            c, s = np.cos(yaw), np.sin(yaw)
            footprint = spec.outline() @ np.array([[c, s], [-s, c]]) + pose[:2]
            radius = spec.radius if spec.type is ObjectType.CYLINDER else None
            return dataclasses.replace(rec, footprint=footprint, height=spec.height,
                                       radius=radius)  # fmt: skip

    settings = PhysicsSettings(reconstruction=ReconstructionSettings(**dict(overrides)))
    return TrueShape(settings) if true_shape else PhysicsPredictor(settings)


def kept_errors(job: Job) -> dict | None:
    """Mean d_norm over the kept predictions and of the best one, from the reconstruction
    and from the true shape (the same hidden draws); None when the predictor refuses."""
    from pioneer_push_predictor.experiments import worker_cache
    from pioneer_push_predictor.geometry import compose, inverse
    from pioneer_push_predictor.metrics import pose_errors
    from pioneer_push_predictor.predictors import PredictorError, PushQuery
    from pioneer_push_predictor.predictors.physics import kept_density, kernel_density

    p = job.push
    query = PushQuery(job.features, p.link, p.link_pose, p.action, robot_pose=p.robot_start)
    out: dict = {"path": job.path}
    for name, true_shape in (("reconstruction", False), ("true shape", True)):
        physics = worker_cache(
            ("reconstruction_cost", true_shape, job.overrides),
            lambda t=true_shape: _physics(t, job.overrides),
        )
        physics.truth = (job.path, np.asarray(p.object_start))
        try:
            ens = physics.simulate(query, np.random.default_rng(job.seed))
        except PredictorError:
            return None
        finals = compose(compose(ens.finals, inverse(ens.start)), p.object_start)
        d = pose_errors(p.object_end, finals).d_norm
        density = kernel_density(
            ens.planar, physics.settings.floor_for(ens.reconstruction.completion)
        )
        order, _, _ = kept_density(density, physics.settings.keep)
        out[name] = (float(d[order].mean()), float(d[order[0]]),
                     float(pose_errors(p.object_end, _mean_pose(finals)).d_norm[0]))  # fmt: skip
        if not true_shape:
            out["completion"] = ens.reconstruction.completion.value
    return out


def _mean_pose(poses: np.ndarray) -> np.ndarray:
    """``(7,)`` the mean position and circular-mean yaw of upright poses ``(N, 7)``."""
    from pioneer_push_predictor.geometry import quat_from_yaw, yaw_from_quat

    yaw = yaw_from_quat(poses[:, 3:])
    mean_yaw = float(np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean()))
    return np.concatenate([poses[:, :3].mean(axis=0), quat_from_yaw(mean_yaw)])


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import (
        RunOptions,
        run_jobs,
        shape_pushes,
    )
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.sim import load_object

    default_shapes = validation_shapes()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", choices=("nominal", "perturbed"), default="perturbed")
    parser.add_argument("--contacts", type=int, default=2, help="contacts per link and shape")
    parser.add_argument("--shapes", help="comma-separated objects (default: validation shapes)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--reconstruction",
        nargs="*",
        default=[],
        metavar="NAME=VALUE",
        help="ReconstructionSettings fields to override (e.g. regular_residual=0)",
    )
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "reconstruction_cost")
    args = parser.parse_args()
    paths = args.shapes.split(",") if args.shapes else list(default_shapes)
    model = load_model(shipped_model_path())
    shapes = shape_pushes(model, paths, args.contacts, args.seed, RunOptions(workers=1),
                          args.world, 1)  # fmt: skip
    by_name = {load_object(p).name: p for p in paths}
    overrides = tuple((k, float(v)) for k, v in (o.split("=", 1) for o in args.reconstruction))
    jobs = [Job(by_name[sp.name], sp.shot.features, push, 1000 * i + j, overrides)
            for i, sp in enumerate(shapes) for j, push in enumerate(sp.pushes)]  # fmt: skip
    results = [r for r in run_jobs(kept_errors, jobs, RunOptions(workers=args.workers),
                                   "pushes", "push") if r is not None]  # fmt: skip
    lines = [
        "| shape | pushes | completions | kept: reconstruction | kept: true shape "
        "| best: reconstruction | best: true shape | mean: reconstruction | mean: true shape |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    groups = {p: [r for r in results if r["path"] == p] for p in paths}
    groups["total"] = results
    for path, rows in groups.items():
        if not rows:
            continue
        rec = np.array([r["reconstruction"] for r in rows])
        true = np.array([r["true shape"] for r in rows])
        kinds = sorted({r["completion"] for r in rows})
        name = path if path == "total" else load_object(path).name
        means = [m for k in range(3) for m in (rec[:, k].mean(), true[:, k].mean())]
        line = (
            f"| {name} | {len(rows)} | {', '.join(kinds)} | "
            + " | ".join(f"{m:.4f}" for m in means)
            + " |"
        )
        lines.append(line)
        print(line, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    command = "PYTHONPATH=$PWD python scripts/reconstruction_cost.py " + (
        f"--world {args.world} --contacts {args.contacts} --seed {args.seed}"
        + (f" --shapes {args.shapes}" if args.shapes else "")
        + (f" --reconstruction {' '.join(args.reconstruction)}" if args.reconstruction else "")
    )
    (args.out / f"{args.world}.md").write_text(
        f"`{command}`\n\n" + "\n".join(lines) + "\n", "utf-8"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
