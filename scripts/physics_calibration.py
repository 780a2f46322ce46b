"""Fit the physics predictor's density floor per kind of reconstruction, on validation shapes.

The physics ensemble samples the hidden physics but not the reconstruction's own error, so
its kernels get a floor ``(σ_xy, σ_xy, σ_yaw)``. That error depends on how much of the shape
the shot showed: a footprint read from a seen top face is nearly exact; one completed by a
circle fit, by symmetry or by the prior for the unseen side is not. One floor for all was
too wide on the first and too narrow on the others (cover90 1.00 on the library objects,
0.60 on the example shapes in the perturbed world). So the floor is chosen per completion
(:class:`~pioneer_push_predictor.reconstruction.Completion`).

The errors are heavy-tailed besides (a reconstruction gone wrong moves a few pushes far
from every member), so the script also fits one floor and a tail ``(weight, variance
factor)`` for all completions — the form of ``PHYSICS_TAIL`` — on the perturbed world's
pushes (a real robot's world is not the simulator's nominal one: the nominal world's exact
physics would make the fit too narrow for it), and checks it held out: fitted on every
other push, scored on the rest, both ways round, and on the nominal world
(``tail_check``).

Pushes: the validation shapes only (``pioneer_push_predictor/data/validation_objects``,
``examples/validation_objects``, the training cube and cylinder), in the nominal and the
perturbed world, contacts from the shipped model's query density, every action once. For
each push the ensemble's members are kept; the floor of each completion minimises the mean
negative log density of the truths under the predictions' mixtures (as ``evaluate`` scores
them). Writes ``summary.json`` (floors, per completion and world: pushes, cover50, cover90,
NLL before and after; the tail and its held-out check) under ``--out``. ``--cache`` keeps
the simulated members in a file, so that a refit need not simulate again.

``--worlds`` takes other worlds too (world files, ``docs/perturbed_world.md``), and
``--tail-worlds`` names the worlds whose pushes the tail is fitted on (a file by its stem);
the held-out check then scores the shipped tail beside the refitted one in every world.

    PYTHONPATH=$PWD python scripts/physics_calibration.py --workers 2
"""

from __future__ import annotations

import argparse
import json
import pickle
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from validation_shapes import validation_shapes

from pioneer_push_predictor.experiments import PushRecord
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.predictors.physics import PHYSICS_FLOOR

ROOT = Path(__file__).resolve().parent.parent
#: The kernel floor every fit starts from and is compared with, and the tail-only form
#: keeps: the physics predictor's hand-set floor (11 mm, 3°).
START_FLOOR = PHYSICS_FLOOR
#: The validation shapes: the package's (``experiments.validation_objects``) and the
#: examples' (none of them a test object).
SHAPES = validation_shapes()


@dataclass(frozen=True)
class Job:
    """One validation push: its shape's name, the shot's features, the push, a seed, and
    the physics step of the ensemble's rollouts and its size (None: the predictor's
    defaults)."""

    shape: str
    features: SurfaceFeatures
    push: PushRecord
    seed: int
    timestep: float | None = None
    members: int | None = None


def member_poses(job: Job):
    """For one push: the ensemble's members as planar ``(x, y, yaw)`` of the true object
    frame, the truth, the completion, each member's d_norm and the learned experts' log
    density at each member (the hybrid's judges: RO+3OE with their familiarity weights,
    each clipped as the hybrid clips it); None when the physics predictor refuses."""
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import worker_cache
    from pioneer_push_predictor.geometry import compose, inverse
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.metrics import planar_poses, pose_errors
    from pioneer_push_predictor.predictors import PredictorError, PredictorResources, PushQuery
    from pioneer_push_predictor.predictors.hybrid import HybridPredictor, HybridSettings

    def build():
        from pioneer_push_predictor.predictors.physics import PhysicsSettings

        model = load_model(shipped_model_path())
        given = {"timestep": job.timestep, "members": job.members}
        physics = PhysicsSettings(**{k: v for k, v in given.items() if v is not None})
        return HybridPredictor(model, PredictorResources(model=model),
                               HybridSettings(physics=physics))  # fmt: skip

    hybrid = worker_cache(("hybrid", "default", job.timestep, job.members), build)
    p = job.push
    query = PushQuery(job.features, p.link, p.link_pose, p.action, robot_pose=p.robot_start)
    rng = np.random.default_rng(job.seed)
    try:
        ens = hybrid.physics.simulate(query, rng)
    except PredictorError:
        return None
    # The members' world motions applied to the true start (as `evaluate` scores them).
    finals = compose(compose(ens.finals, inverse(ens.start)), p.object_start)
    experts = hybrid.push_experts(query, rng)
    learned = (hybrid.expert_log_density(experts, ens.start, ens.finals) if experts
               else np.zeros(len(finals)))  # fmt: skip
    return {
        "shape": job.shape,
        "planar": planar_poses(finals),
        "truth": planar_poses(p.object_end[None])[0],
        "completion": ens.reconstruction.completion.value,
        "d_norm": pose_errors(p.object_end, finals).d_norm,
        "learned": learned,
    }


def push_mixture(planar, floor, tail=(0.0, 1.0)):
    """The density of one push's members ``planar`` as the physics predictor returns it:
    kernel ``floor``, its ``keep`` likeliest members, density ``tail``."""
    from pioneer_push_predictor.metrics import PlanarMixture
    from pioneer_push_predictor.predictors.physics import (
        PhysicsSettings,
        kept_density,
        kernel_density,
    )

    density = kernel_density(planar, floor)
    order, ll, covs = kept_density(density, PhysicsSettings().keep)
    return PlanarMixture.from_predictions(density.means[order], ll, covs, tail)


def mean_nll(rows, floor, tail=(0.0, 1.0)) -> float:
    """Mean negative log density of the truths of ``rows`` (members, truth)."""
    return sum(-float(push_mixture(p, floor, tail).log_pdf(t)[0]) for p, t in rows) / len(rows)


def scores(rows, floor, tail=(0.0, 1.0)):
    """cover50, cover90, mean NLL of ``rows`` (members, truth) with kernel ``floor`` and
    density ``tail``."""
    from pioneer_push_predictor.metrics import score_density

    out = [score_density(push_mixture(planar, floor, tail), truth, rng=i)
           for i, (planar, truth) in enumerate(rows)]  # fmt: skip
    return {
        "pushes": len(rows),
        "cover50": float(np.mean([s.cover50 for s in out])),
        "cover90": float(np.mean([s.cover90 for s in out])),
        "nll": float(np.mean([s.nll for s in out])),
    }


def fit_floor(rows, start):
    """The ``(σ_xy, σ_xy, σ_yaw)`` floor minimising the mean NLL of ``rows``."""
    from scipy.optimize import minimize

    lo, hi = np.log([1e-3, np.deg2rad(0.2)]), np.log([0.1, np.deg2rad(30.0)])

    def nll(z):
        sxy, syaw = np.exp(np.clip(z, lo, hi))
        return mean_nll(rows, (sxy, sxy, syaw))

    z0 = np.log([start[0], start[2]])
    res = minimize(nll, z0, method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-4})
    sxy, syaw = map(float, np.exp(np.clip(res.x, lo, hi)))
    return (sxy, sxy, syaw)


def fit_tail(rows, start, fit_floor: bool = True):
    """A tail ``(weight, variance factor)`` and, with ``fit_floor``, one ``(σ_xy, σ_xy,
    σ_yaw)`` floor (else ``start``'s) minimising the mean NLL of ``rows``."""
    from scipy.optimize import minimize

    lo = np.log([1e-3, np.deg2rad(0.2), 1e-3, 1.5])
    hi = np.log([0.1, np.deg2rad(30.0), 0.5, 1e3])
    if not fit_floor:
        lo, hi = lo[2:], hi[2:]

    def unpack(z):
        v = list(map(float, np.exp(np.clip(z, lo, hi))))
        floor = (v[0], v[0], v[1]) if fit_floor else tuple(start)
        return floor, (v[-2], v[-1])

    z0 = np.log([0.5 * start[0], 0.5 * start[2], 0.2, 10.0] if fit_floor else [0.1, 10.0])
    res = minimize(lambda z: mean_nll(rows, *unpack(z)), z0, method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 600})  # fmt: skip
    return unpack(res.x)


#: The tail forms compared: the floor fitted with the tail, and the tail alone on the
#: hand-set floor (the shipped form, ``PHYSICS_TAIL``).
TAIL_FORMS = (("floor_and_tail", True), ("tail_only", False))


def tail_check(pairs, worlds: tuple[str, ...] = ("perturbed",)) -> dict:
    """Each of :data:`TAIL_FORMS` fitted on every push of ``worlds`` pooled (``chosen``),
    and held out: fitted on their even pushes and scored on the odd ones (and the other way
    round) and on every push of the other worlds — against the hand-set floor without a
    tail (``default``) and the shipped floor and tail (``shipped``) — in total (over the
    held-out pushes of ``worlds``), per world, and per completion and world."""
    from pioneer_push_predictor.predictors.physics import PHYSICS_TAIL

    default = START_FLOOR
    rows = [(key, r) for key, v in sorted(pairs.items()) for r in v]
    mine = [(k, r) for k, r in rows if k[1] in worlds]
    names = sorted({w for _, w in pairs})
    out: dict = {"fitted_on": list(worlds)}
    for form, fit_floor in TAIL_FORMS:
        floor, tail = fit_tail([r for _, r in mine], default, fit_floor)
        record: dict = {"chosen": {"floor": list(floor), "tail": list(tail)}, "held_out": []}
        for fit_part, score_part in ((0, 1), (1, 0)):
            part = [r for i, (_, r) in enumerate(mine) if i % 2 == fit_part]
            f, t = fit_tail(part, default, fit_floor)
            held = [(k, r) for i, (k, r) in enumerate(mine) if i % 2 == score_part]
            held += [(k, r) for k, r in rows if k[1] not in worlds]
            check: dict = {"fitted": {"floor": list(f), "tail": list(t)}}
            candidates = (("default", (default,)), ("shipped", (default, PHYSICS_TAIL)),
                          ("tail", (f, t)))  # fmt: skip
            for name, args in candidates:
                groups = {f"{c}/{w}": [r for k, r in held if k == (c, w)] for c, w in pairs}
                per = {g: scores(v, *args) for g, v in groups.items() if v}
                per_world = {f"world/{w}": scores([r for k, r in held if k[1] == w], *args)
                             for w in names}  # fmt: skip
                total = scores([r for k, r in held if k[1] in worlds], *args)
                check[name] = {"total": total, **per_world, **per}
            record["held_out"].append(check)
        out[form] = record
    return out


def world_label(world: str) -> str:
    """``nominal``/``perturbed``, or a world file's stem."""
    return world if world in ("nominal", "perturbed") else Path(world).stem


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, run_jobs, shape_pushes
    from pioneer_push_predictor.learning import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contacts", type=int, default=2, help="contacts per link and shape")
    parser.add_argument("--shots", type=int, default=1, help="shots per shape (turned)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--shapes", help="comma-separated objects (default: validation shapes)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "physics_calibration")
    parser.add_argument("--cache", type=Path, help="file of simulated members (made if absent)")
    parser.add_argument(
        "--timestep", type=float, help="physics step of the rollouts (s; default: the predictor's)"
    )
    parser.add_argument("--members", type=int, help="ensemble size (default: the predictor's)")
    parser.add_argument(
        "--worlds", default="nominal,perturbed",
        help="worlds of the pushes: nominal, perturbed, world files (comma-separated)",
    )  # fmt: skip
    parser.add_argument(
        "--tail-worlds", default="perturbed",
        help="the worlds (labels: a file's stem) whose pushes the tail is fitted on",
    )  # fmt: skip
    args = parser.parse_args()
    worlds = args.worlds.split(",")
    tail_worlds = tuple(args.tail_worlds.split(","))
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(shipped_model_path())
    objects = args.shapes.split(",") if args.shapes else list(SHAPES)
    groups: dict[tuple[str, str], list] = defaultdict(list)
    cached = args.cache is not None and args.cache.exists()
    if cached:
        with args.cache.open("rb") as f:
            groups.update(pickle.load(f))
    for w, world in enumerate(worlds):
        if cached:
            break
        shapes = shape_pushes(
            model, objects, args.contacts, args.seed + w, options, world, args.shots
        )
        jobs = [Job(sp.name, sp.shot.features, p, 1000 * i + j, args.timestep, args.members)
                for i, sp in enumerate(shapes) for j, p in enumerate(sp.pushes)]  # fmt: skip
        label = world_label(world)
        for result in run_jobs(member_poses, jobs, options, f"physics {label}", "push"):
            if result is not None:
                groups[(result["completion"], label)].append(result)
    if args.cache is not None and not cached:
        args.cache.parent.mkdir(parents=True, exist_ok=True)
        with args.cache.open("wb") as f:
            pickle.dump(dict(groups), f)
    default = START_FLOOR
    completions = sorted({c for c, _ in groups})
    floors, record = {}, {}
    pairs = {k: [(r["planar"], r["truth"]) for r in v] for k, v in groups.items()}
    for c in completions:
        rows = [r for (cc, _), v in pairs.items() if cc == c for r in v]
        floors[c] = fit_floor(rows, default)
        for world in map(world_label, worlds):
            mine = pairs.get((c, world), [])
            if mine:
                record[f"{c}/{world}"] = {"before": scores(mine, default),
                                          "after": scores(mine, floors[c])}  # fmt: skip
    every = [r for v in groups.values() for r in v]
    betas = hybrid_betas(groups)
    centrings = hybrid_centring(groups)
    betas_centred = hybrid_betas_centred(groups)
    tails = tail_check(pairs, tail_worlds)
    summary = {
        "command": "PYTHONPATH=$PWD python scripts/physics_calibration.py "
        f"--contacts {args.contacts} --shots {args.shots} --seed {args.seed} "
        f"--workers {args.workers}"
        + (f" --cache {args.cache}" if args.cache else "")
        + (f" --timestep {args.timestep:g}" if args.timestep else "")
        + (f" --members {args.members}" if args.members else "")
        + (f" --shapes {args.shapes}" if args.shapes else "")
        + (f" --worlds {args.worlds}" if args.worlds != "nominal,perturbed" else "")
        + (f" --tail-worlds {args.tail_worlds}" if args.tail_worlds != "perturbed" else ""),
        "members_from_cache": cached,
        "shapes": [Path(s).stem for s in objects],
        "default_floor": list(default),
        "floors": {c: list(f) for c, f in floors.items()},
        "groups": record,
        "hybrid_beta": betas,
        "hybrid_centring": centrings,
        "hybrid_beta_centred": betas_centred,
        "tail_check": tails,
        "pushes": len(every),
        "minutes": round((time.perf_counter() - t0) / 60.0, 1),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
    print(json.dumps({k: summary[k] for k in ("floors", "pushes", "minutes")}, indent=2))
    for key, v in record.items():
        b, a = v["before"], v["after"]
        print(
            f"{key:22s} n={b['pushes']:3d} cover50 {b['cover50']:.2f}->{a['cover50']:.2f} "
            f"cover90 {b['cover90']:.2f}->{a['cover90']:.2f} nll {b['nll']:.2f}->{a['nll']:.2f}"
        )
    for name, table in (("beta", betas), ("centring", centrings)):
        for key, v in table.items():
            print(name, key, json.dumps(v))
    for form, _ in TAIL_FORMS:
        print(f"{form}:", json.dumps(tails[form]["chosen"]))
        for check in tails[form]["held_out"]:
            d, t = check["shipped"]["total"], check["tail"]["total"]
            print(
                f"  held out: cover50 {d['cover50']:.2f}->{t['cover50']:.2f} cover90 "
                f"{d['cover90']:.2f}->{t['cover90']:.2f} nll {d['nll']:.2f}->{t['nll']:.2f}"
            )
    return 0


#: The hybrid's temper values compared (0: physics alone, the experts only break ties).
BETAS = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0)
#: The shares of the way to the product's mean the hybrid's kept predictions are moved.
CENTRINGS = (0.0, 0.25, 0.5, 0.75, 1.0)


def _world_rows(groups, world: str) -> list[tuple[str, dict]]:
    return [(c, r) for (c, w), v in sorted(groups.items()) if w == world for r in v]


def _hybrid_score(i: int, c: str, r: dict, beta: float, centring: float) -> tuple:
    """One push as ``HybridPredictor`` predicts it from its members (the ``reweight``
    variant, the shipped floor and tail): best and mean d_norm of the kept predictions,
    cover50, cover90, NLL."""
    from pioneer_push_predictor.metrics import PlanarMixture, pose_errors, score_density
    from pioneer_push_predictor.predictors.hybrid import hybrid_density
    from pioneer_push_predictor.predictors.physics import (
        PhysicsSettings,
        centred_density,
        poses_at_planar,
    )

    settings = PhysicsSettings()
    density, prior = hybrid_density(r["planar"], r["learned"], settings.floor_for(c), beta)
    centres, ll, covs = centred_density(density, settings.keep, centring, prior)
    mix = PlanarMixture.from_predictions(centres, ll, covs, settings.tail)
    sc = score_density(mix, r["truth"], rng=i)
    # The members are upright: poses on the ground at their planar (x, y, yaw).
    ground = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    truth = poses_at_planar(ground, np.asarray(r["truth"]).reshape(1, 3))[0]
    d_norm = pose_errors(truth, poses_at_planar(ground, centres)).d_norm
    return float(d_norm[0]), float(d_norm.mean()), sc.cover50, sc.cover90, sc.nll


def _hybrid_table(groups, settings: list[tuple[float, float]]) -> dict:
    """Per world, in total and split into seen-top and completed reconstructions: the
    hybrid's scores (:func:`_hybrid_score`) for each ``(beta, centring)``."""
    out: dict = {}
    for world in ("nominal", "perturbed"):
        rows = _world_rows(groups, world)
        # Each push scored once per setting; the splits average the same scores.
        scored = {
            key: np.array([_hybrid_score(i, c, r, *key) for i, (c, r) in enumerate(rows)])
            for key in settings
        }
        parts = {
            "all": np.ones(len(rows), dtype=bool),
            "top": np.array([c == "top" for c, _ in rows]),
            "completed": np.array([c != "top" for c, _ in rows]),
        }
        for part, mask in parts.items():
            if not mask.any():
                continue
            out[f"{world}/{part}"] = {
                f"{beta:g}/{centring:g}": {
                    "pushes": int(mask.sum()),
                    "best_d_norm": float(v[mask, 0].mean()),
                    "kept_d_norm": float(v[mask, 1].mean()),
                    "cover50": float(v[mask, 2].mean()),
                    "cover90": float(v[mask, 3].mean()),
                    "nll": float(v[mask, 4].mean()),
                }
                for (beta, centring), v in scored.items()
            }
    return out


def hybrid_betas(groups) -> dict:
    """The hybrid's scores for each β of :data:`BETAS`, its kept predictions the members
    themselves (keys ``"β/0"``)."""
    return _hybrid_table(groups, [(beta, 0.0) for beta in BETAS])


def hybrid_betas_centred(groups) -> dict:
    """The hybrid's scores for each β of :data:`BETAS` at the shipped centring (keys
    ``"β/centring"``): the temper with the kept predictions as the hybrid makes them."""
    from pioneer_push_predictor.predictors.hybrid import CENTRING

    return _hybrid_table(groups, [(beta, CENTRING) for beta in BETAS])


def hybrid_centring(groups) -> dict:
    """The hybrid's scores for each centring of :data:`CENTRINGS` at the shipped β (keys
    ``"β/centring"``)."""
    from pioneer_push_predictor.predictors.hybrid import BETA

    return _hybrid_table(groups, [(BETA, c) for c in CENTRINGS])


if __name__ == "__main__":
    raise SystemExit(main())
