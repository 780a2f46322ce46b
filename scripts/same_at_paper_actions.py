"""Do two model files predict the paper's actions alike? Every learned predictor, each link's
paper actions, query poses on MuJoCo shots of the test objects, the same generator: counts
the predictions whose poses and log-likelihoods are bit-identical (e.g. the shipped model
with and without its action-conditioned motion models).

    python scripts/same_at_paper_actions.py A.npz B.npz [QUERY_POSES]
"""

from __future__ import annotations

import sys

import numpy as np

from pioneer_push_predictor.evaluation.protocol import PAPER_OBJECTS
from pioneer_push_predictor.experiments.pushes import ACTION_SETS
from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.learning import PushPredictor, load_model
from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor
from pioneer_push_predictor.robot import Link
from pioneer_push_predictor.sim import World, viewing_pose

PREDICTORS = ("ro", "ro3oe", "ro5oe", "ro_paper", "ro3oe_paper", "ro5oe_paper")


def main(a: str, b: str, query_poses: int = 2) -> None:
    models = [load_model(a), load_model(b)]
    predictors = {
        name: [build_predictor(name, PredictorResources(model=m)) for m in models]
        for name in PREDICTORS
    }
    same = total = 0
    for i, obj in enumerate(PAPER_OBJECTS):
        world = World.from_object(obj)
        pose = make_pose([1.1, 0.2, world.spec.rest_height], quat_from_yaw(0.2))
        world.place(viewing_pose(pose, heading=0.15), pose, 0.25)
        features = extract_features(world.depth_cloud(i), world.camera_pose(), rng=i)
        for link in (Link.FRONT, Link.SIDE):
            poses = PushPredictor(models[0]).query_poses(features, link, query_poses)
            for j, link_pose in enumerate(poses.link_poses):
                for action in ACTION_SETS[link]:
                    query = PushQuery.make(features, link, link_pose, action)
                    for pair in predictors.values():
                        p = [x.predict(query, np.random.default_rng([i, j])) for x in pair]
                        total += 1
                        same += bool(
                            np.array_equal(p[0].object_poses, p[1].object_poses)
                            and np.array_equal(p[0].log_likelihoods, p[1].log_likelihoods)
                        )
    print(f"{same} of {total} predictions bit-identical ({a} vs {b})")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(x) for x in sys.argv[3:]))
