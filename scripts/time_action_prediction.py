"""Seconds per improved RO+3OE prediction (default budget) at a trained and an untrained action,
interleaved on one MuJoCo shot of the cuboid (process time: one core).

    python scripts/time_action_prediction.py MODEL.npz ROUNDS
"""

import sys
import time

import numpy as np

from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.learning import Action, PushPredictor, load_model
from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor
from pioneer_push_predictor.sim import World, viewing_pose

model = load_model(sys.argv[1])
world = World.from_object("cuboid")
pose = make_pose([1.2, 0.0, world.spec.rest_height], quat_from_yaw(0.2))
world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
features = extract_features(world.depth_cloud(2), world.camera_pose(), rng=2)
predictor = build_predictor("ro3oe", PredictorResources(model=model))
link_pose = PushPredictor(model).query_poses(features, "front", 1).link_poses[0]
actions = {
    "trained 0.1:0:4": Action(0.1, 0.0, 4.0),
    "untrained 0.15:7:3": Action(0.15, float(np.deg2rad(7.0)), 3.0),
}
times = {k: [] for k in actions}
for i in range(int(sys.argv[2]) + 1):
    for name, a in actions.items():
        q = PushQuery.make(features, "front", link_pose, a)
        t0 = time.process_time()
        predictor.predict(q, np.random.default_rng(i))
        if i:  # the first round builds the shot's caches
            times[name].append(time.process_time() - t0)
for name, t in times.items():
    print(f"{name}: median {np.median(t):.3f} s, max {np.max(t):.3f} s over {len(t)}")
