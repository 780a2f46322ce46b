"""Can the robot take the start poses ``/predict_push`` returns, and do they push the object?

For every object of the library and of ``examples/objects``, ``--placements`` placements
(the object 1.2 m ahead of the robot with a seeded yaw, as the demo places it) are shot
with the MuJoCo camera, turned into surface features, and asked through
:class:`~pioneer_push_predictor.push_service.PushService` (the predictor node's core) for
pushes with the best link of both, the front link and the side link, straight and
turning. Each returned ``robot_pose`` is then

- placed in the world with the object's true pose and shape, and refused exactly when the
  fake driver's reset would refuse it (robot and object overlapping by more than the
  driver's tolerance);
- pushed (the request's twist, 4 s, friction 0.25): the push counts as making contact
  when a bumper link touches the object during it.

Answers that are refusals (``status`` not OK, e.g. no feasible contact on a shot) are
counted apart. Writes JSON:

    PYTHONPATH=$PWD python bench/bench_start_poses.py --out bench/results/start_poses.json
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import Counter
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
#: (link, angular.z in deg/s) asked per placement.
REQUESTS = (("", 0.0), ("front", 10.0), ("side", 0.0), ("front", -10.0))
FRICTION = 0.25


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--placements", type=int, default=6, help="placements per object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-push", action="store_true", help="only check the placements")
    parser.add_argument("--out", type=Path, default=Path("bench/results/start_poses.json"))
    args = parser.parse_args()

    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.features import extract_features
    from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
    from pioneer_push_predictor.learning import PushPredictor, load_model
    from pioneer_push_predictor.push_request import RequestError, Status, validate_request
    from pioneer_push_predictor.push_service import (
        PredictionError,
        PushService,
        ServiceSettings,
        features_from_arrays,
    )
    from pioneer_push_predictor.sim import World, library, load_object, viewing_pose
    from pioneer_push_predictor.sim.world import PENETRATION_TOL

    settings = ServiceSettings(stale_after=0.0)
    service = PushService(PushPredictor(load_model(shipped_model_path())), settings)
    objects = [*library().values(), *sorted((REPO / "examples" / "objects").glob("*.yaml"))]
    rng = np.random.default_rng(args.seed)
    calls, refused, contact, no_contact, overlaps = 0, 0, 0, 0, []
    statuses: Counter[str] = Counter()
    backoffs = []
    t0 = time.perf_counter()
    for path in objects:
        spec = load_object(path)
        world = World(spec)
        for _ in range(args.placements):
            pose = make_pose([1.2, 0.0, 0.0], quat_from_yaw(rng.uniform(-np.pi, np.pi)))
            seed = int(rng.integers(2**31 - 1))
            world.place(viewing_pose(pose, heading=0.0), pose, FRICTION)
            truth = world.object_pose()
            shot = extract_features(world.depth_cloud(seed), world.camera_pose(), rng=seed)
            service.set_features(features_from_arrays(shot.poses, shot.curvatures), 0.0)
            for link, wz_deg in REQUESTS:
                wz = math.radians(wz_deg)
                request = validate_request(
                    link=link, linear=[0.1, 0.0, 0.0], angular=[0.0, 0.0, wz], duration=4.0,
                    num_env_contacts=0, num_predictions=1, use_link_pose=False, link_pose=None,
                )  # fmt: skip
                calls += 1
                try:
                    answer = service.predict(request, 0.0)
                except (RequestError, PredictionError) as err:
                    statuses[Status(err.status).name] += 1
                    continue
                statuses["OK"] += 1
                backoffs.append(answer.backoff)
                world.place(answer.robot_pose, truth, FRICTION)
                depth = world.contacts()[2]
                if depth > PENETRATION_TOL:
                    refused += 1
                    overlaps.append({"object": spec.name, "link": answer.link.value,
                                     "depth_mm": 1000 * depth})  # fmt: skip
                    continue
                if args.no_push:
                    continue
                result = world.push(answer.robot_pose, truth, [0.1, wz], 4.0, FRICTION)
                touched = result.robot_contacts.any()
                contact += int(touched)
                no_contact += int(not touched)
    answered = statuses["OK"]
    report = {
        "what": "start poses of /predict_push answers placed and pushed in the MuJoCo world",
        "objects": [Path(p).stem for p in objects],
        "placements_per_object": args.placements,
        "calls": calls,
        "answers_by_status": dict(statuses),
        "refused_by_the_fake_driver": refused,
        "overlaps": overlaps,
        "pushes_with_contact": None if args.no_push else contact,
        "pushes_without_contact": None if args.no_push else no_contact,
        "backoff_m": {"median": float(np.median(backoffs)), "max": float(np.max(backoffs))}
        if backoffs else None,
        "start_standoff_m": settings.start_standoff,
        "seconds": time.perf_counter() - t0,
    }  # fmt: skip
    print(
        f"bench_start_poses: {calls} calls, {answered} answered ({dict(statuses)}); "
        f"{refused} refused by the fake driver; pushes with contact {contact}, without "
        f"{no_contact}; back-off median {report['backoff_m']['median'] * 1000:.1f} mm"
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"bench_start_poses: wrote {args.out}")


if __name__ == "__main__":
    main()
