"""``predictor_node`` over real DDS: answers as the core, refusals, staleness, threading."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseArray  # noqa: E402
from pioneer_push_predictor_interfaces.srv import PredictPush  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from pioneer_push_predictor.features import extract_features  # noqa: E402
from pioneer_push_predictor.geometry import compose, make_pose, quat_from_yaw, relative  # noqa: E402
from pioneer_push_predictor.learning import (  # noqa: E402
    DEFAULT_BUDGET,
    PushPredictor,
    QuerySettings,
    collides_with_object,
    load_model,
)
from pioneer_push_predictor.predictors import PushQuery  # noqa: E402
from pioneer_push_predictor.predictors.learned import improved, improved_predictors  # noqa: E402
from pioneer_push_predictor.push_service import features_from_arrays  # noqa: E402
from pioneer_push_predictor.robot import LINK_Z_CENTRE, Link, link_pose_from_base  # noqa: E402
from pioneer_push_predictor.ros import conversions as conv  # noqa: E402
from pioneer_push_predictor.ros.client import wait_future, wait_until  # noqa: E402
from pioneer_push_predictor.ros.pointcloud2 import (  # noqa: E402
    cloud_to_features,
    features_to_cloud,
    xyz_to_cloud,
)
from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS, PredictorNode  # noqa: E402
from pioneer_push_predictor.sim import World, viewing_pose  # noqa: E402

CALL_TIMEOUT_S = 30.0
SEED = 3


@pytest.fixture(scope="module")
def cylinder_features():
    """A MuJoCo shot of the cylinder (not the training object): SurfaceFeatures in odom."""
    world = World.from_object("cylinder")
    pose = make_pose([1.2, 0.1, world.spec.rest_height], quat_from_yaw(0.0))
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    return extract_features(world.depth_cloud(1), world.camera_pose(), rng=1)


def _node(ros, model_file, predictor=None, **params) -> PredictorNode:
    overrides = [Parameter("model_path", value=str(model_file)), Parameter("seed", value=SEED)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(
        PredictorNode(predictor=predictor, context=ros.context, parameter_overrides=overrides)
    )


class Client:
    """A test node: publishes features, calls the service, records the outputs."""

    def __init__(self, ros, name: str = "test_client") -> None:
        self.node = ros.add(rclpy.create_node(name, context=ros.context))
        self.features_pub = self.node.create_publisher(PointCloud2, "surface_features",
                                                       LATCHED_QOS)  # fmt: skip
        self.client = self.node.create_client(PredictPush, "predict_push")
        self.query_poses: list[PoseArray] = []
        self.markers: list[MarkerArray] = []
        self.node.create_subscription(PoseArray, "query_poses", self.query_poses.append,
                                      LATCHED_QOS)  # fmt: skip
        self.node.create_subscription(MarkerArray, "predicted_poses", self.markers.append,
                                      LATCHED_QOS)  # fmt: skip
        assert self.client.wait_for_service(timeout_sec=CALL_TIMEOUT_S), "no /predict_push"

    def now(self):
        return self.node.get_clock().now().to_msg()

    def publish(self, features, age: float = 0.0) -> PointCloud2:
        stamp = conv.time_to_msg(conv.time_from_msg(self.now()) - age)
        msg = features_to_cloud(features, "odom", stamp)
        self.features_pub.publish(msg)
        return msg

    def call_async(self, **fields):
        return self.client.call_async(request(**fields))

    def call(self, **fields) -> PredictPush.Response:
        return wait(self.call_async(**fields))


def request(
    link="", vx=0.1, wz=0.0, duration=4.0, env=0, n=0, link_pose=None, object_pose=None,
    predictor="", **twist,
) -> PredictPush.Request:  # fmt: skip
    req = PredictPush.Request(link=link, duration=duration, num_env_contacts=env,
                              num_predictions=n, predictor=predictor)  # fmt: skip
    if object_pose is not None:
        req.use_object_pose = True
        req.object_pose = conv.pose_to_msg(object_pose)
    req.action.linear.x, req.action.angular.z = vx, wz
    for key, value in twist.items():  # e.g. linear_y=0.1
        part, axis = key.split("_")
        setattr(getattr(req.action, part), axis, value)
    if link_pose is not None:
        req.use_link_pose = True
        req.link_pose = conv.pose_to_msg(link_pose)
    return req


def wait(future, timeout: float = CALL_TIMEOUT_S):
    return wait_future(future, timeout, "/predict_push over DDS")


def wait_for(condition, timeout: float = CALL_TIMEOUT_S, what: str = "condition") -> None:
    wait_until(condition, timeout, what)


def _poses(pose_array) -> np.ndarray:
    return np.array([conv.pose_from_msg(p) for p in pose_array.poses])


def test_service_answers_what_the_core_predicts(ros, small_model_file, cylinder_features):
    node = _node(ros, small_model_file)
    client = Client(ros)
    msg = client.publish(cylinder_features)
    wait_for(lambda: node.features_received == 1, what="features at the node")

    response = client.call(env=3, n=5, wz=math.radians(10.0))

    assert response.success, response.message
    # The same features (as on the wire) and seed through the pure predictor.
    poses, curvatures = cloud_to_features(msg)
    features = features_from_arrays(poses, curvatures, conv.time_from_msg(msg.header.stamp))
    # The default is the improved RO+3OE, from the best query pose over both links.
    model = load_model(small_model_file)
    action = (0.1, math.radians(10.0), 4.0)
    contact = PushPredictor(model).predict(features, action, rng=np.random.default_rng(SEED))
    query = PushQuery(features, contact.link, contact.link_pose, action, num_predictions=5)
    expected = improved(improved_predictors(model, DEFAULT_BUDGET), 3).predict(
        query, np.random.default_rng(SEED)
    )
    np.testing.assert_allclose(_poses(response.predicted_object_poses), expected.object_poses)
    np.testing.assert_allclose(response.log_likelihoods, expected.log_likelihoods)
    for got, want in (
        (response.object_pose, expected.initial_object_pose),
        (response.link_pose, expected.link_pose),
    ):
        np.testing.assert_allclose(conv.pose_from_msg(got.pose), want)
        assert got.header.frame_id == "odom"
        assert got.header.stamp == msg.header.stamp
    assert response.status == PredictPush.Response.OK
    assert response.link == expected.link.value and response.predictor == "ro3oe"
    assert response.predictor in response.message
    # The start pose: the contact's base pose moved straight back, clear of the object.
    start = conv.pose_from_msg(response.robot_pose.pose)
    back = relative(expected.robot_pose, start)
    assert -0.05 <= back[0] < 0.0
    np.testing.assert_allclose(back[1:], [0, 0, 0, 0, 0, 1], atol=1e-9)
    grown = QuerySettings(collision_tolerance=-0.01, max_collision_points=10**6)
    link_start = link_pose_from_base(start, expected.link)
    assert not collides_with_object(link_start, expected.link, features.positions, grown)[0]
    # Motions: final = W ∘ initial; covariances: 36 per prediction (none: all zero).
    motions = _poses(response.predicted_motions)
    moved = compose(motions, expected.initial_object_pose)
    np.testing.assert_allclose(moved, expected.object_poses, atol=1e-9)
    assert len(response.covariances) == 36 * 5
    assert response.predicted_object_poses.header.stamp == msg.header.stamp
    assert len(response.log_likelihoods) == 5
    assert np.all(np.diff(response.log_likelihoods) <= 0.0), "best first"
    assert 0.0 < response.compute_time < CALL_TIMEOUT_S

    # Query poses of the object (both links, best first) and the markers of the answer.
    wait_for(lambda: client.query_poses and client.markers, what="query poses and markers")
    query = client.query_poses[-1]
    assert query.header.frame_id == "odom" and len(query.poses) == 2 * 20
    np.testing.assert_allclose(_poses(query)[:, 2], LINK_Z_CENTRE, atol=1e-9)
    markers = client.markers[-1].markers
    assert markers[0].action == Marker.DELETEALL
    namespaces = {m.ns for m in markers[1:]}
    assert namespaces == {"object", "features", "predictions", "link", "robot"}
    assert sum(m.ns == "predictions" for m in markers) == 5


def test_every_bad_request_is_refused_with_a_reason(ros, small_model_file, cylinder_features):
    node = _node(ros, small_model_file)
    client = Client(ros)
    refused = client.call()
    assert not refused.success and refused.status == PredictPush.Response.NO_OBJECT
    client.publish(cylinder_features)
    wait_for(lambda: node.features_received == 1, what="features at the node")
    ok = client.call(n=1)
    assert ok.success, ok.message
    link_pose = conv.pose_from_msg(ok.link_pose.pose)
    link = Link(ok.link)
    centre = cylinder_features.object_pose.copy()
    centre[2] = LINK_Z_CENTRE
    tilted = compose(link_pose, make_pose([0, 0, 0], [math.sin(0.3), 0, 0, math.cos(0.3)]))
    away = compose(link_pose, make_pose([-0.5, 0.0, 0.0]))
    high = link_pose.copy()
    high[2] = 0.5
    no_rotation = link_pose.copy()
    no_rotation[3:] = 0.0
    B, NFC = PredictPush.Response.BAD_REQUEST, PredictPush.Response.NO_FEASIBLE_CONTACT
    far = cylinder_features.object_pose.copy()
    far[0] += 2.0
    cases = [
        ({"link": "back"}, B, "unknown link 'back'"),
        ({"vx": math.nan}, B, "non-finite"),
        ({"wz": math.inf}, B, "non-finite"),
        ({"vx": -0.1}, B, "use a value > 0"),
        ({"vx": 5.0}, B, "exceeds the Pioneer's"),
        ({"wz": 3.0}, B, "angular.z"),
        ({"linear_y": 0.1}, B, "differential-drive"),
        ({"duration": 0.0}, B, "duration is 0"),
        ({"duration": 1e6}, B, "exceeds the cap"),
        ({"n": 1000}, B, "num_predictions 1000"),
        ({"env": 50}, B, "num_env_contacts 50"),
        ({"link_pose": link_pose}, B, "needs link 'front' or 'side'"),
        ({"link": link.value, "link_pose": high}, B, "cannot put its bumper there"),
        ({"link": link.value, "link_pose": tilted}, B, "tilted"),
        ({"link": link.value, "link_pose": no_rotation}, B, "not a unit quaternion"),
        ({"link": link.value, "link_pose": centre}, NFC, "overlaps the object"),
        ({"link": link.value, "link_pose": away}, NFC, "from the object"),
        ({"predictor": "nope"}, B, "this node serves ro, ro3oe, ro5oe, ro_paper"),
        ({"predictor": "ro3oe", "env": 5}, B, "contradicts predictor 'ro3oe'"),
        ({"object_pose": far}, B, "from the centre of the object seen"),
        ({"vx": 0.2}, PredictPush.Response.UNKNOWN_ACTION, "no motion model"),
    ]
    for fields, status, reason in cases:
        response = client.call(**fields)
        assert not response.success, fields
        assert response.status == status, (fields, response.status, response.message)
        assert reason in response.message, (fields, response.message)
    # The node is still there and answers a good request; a given link pose works too.
    again = client.call(link=link.value, link_pose=link_pose, n=2)
    assert again.success, again.message
    np.testing.assert_allclose(conv.pose_from_msg(again.link_pose.pose), link_pose, atol=1e-12)


def test_stale_object_and_missing_model(ros, small_model_file, cylinder_features, tmp_path):
    # stale_after is long enough for the calls below on a loaded machine (2 s was not: the
    # good object went stale before the third call).
    node = _node(ros, small_model_file, stale_after=20.0)
    client = Client(ros)
    client.publish(cylinder_features, age=50.0)
    wait_for(lambda: node.features_received == 1, what="features at the node")
    response = client.call()
    assert not response.success and response.status == PredictPush.Response.STALE_OBJECT
    assert "the latest object was seen 50." in response.message
    assert "stale_after = 20 s" in response.message
    client.publish(cylinder_features)
    wait_for(lambda: node.features_received == 2, what="fresh features")
    assert client.call().success

    # Bad features are ignored, the node keeps the last good object.
    bad = xyz_to_cloud(np.zeros((10, 3)), "odom", client.now())
    client.features_pub.publish(bad)
    wait_for(lambda: node.features_rejected == 1, what="the bad features to be rejected")
    assert client.call().success

    # A model file that is not there: refused with a reason, the old model stays.
    missing = tmp_path / "nope.npz"
    result = node.set_parameters([Parameter("model_path", value=str(missing))])[0]
    assert not result.successful and f"no model at {missing}" in result.reason
    assert client.call().success


def test_without_a_model_the_node_runs_and_says_why(ros, tmp_path, cylinder_features):
    missing = tmp_path / "missing.npz"
    node = _node(ros, missing)
    client = Client(ros)
    client.publish(cylinder_features)
    wait_for(lambda: node.features_received == 1, what="features at the node")
    response = client.call()
    assert not response.success and response.status == PredictPush.Response.NO_MODEL
    assert (
        f"no model at {missing}" in response.message and "pioneer-push train" in response.message
    )


def test_own_object_frame_and_named_predictors(ros, small_model_file, cylinder_features):
    node = _node(ros, small_model_file)
    client = Client(ros)
    client.publish(cylinder_features)
    wait_for(lambda: node.features_received == 1, what="features at the node")
    by_count = client.call(env=3, n=4)
    by_name = client.call(predictor="ro3oe", n=4)
    assert by_count.success and by_name.success, (by_count.message, by_name.message)
    np.testing.assert_array_equal(_poses(by_name.predicted_object_poses),
                                  _poses(by_count.predicted_object_poses))  # fmt: skip
    # The caller's own frame (5 cm off the estimate, turned 30°): its final poses are the
    # same rigid motions applied to it; the motions themselves do not change.
    estimate = conv.pose_from_msg(by_name.object_pose.pose)
    own = compose(estimate, make_pose([0.05, 0.0, 0.0], quat_from_yaw(math.radians(30.0))))
    mine = client.call(predictor="ro3oe", n=4, object_pose=own)
    assert mine.status == PredictPush.Response.OK, mine.message
    np.testing.assert_allclose(conv.pose_from_msg(mine.object_pose.pose), own, atol=1e-12)
    motions = _poses(mine.predicted_motions)
    np.testing.assert_allclose(motions, _poses(by_name.predicted_motions), atol=1e-12)
    np.testing.assert_allclose(_poses(mine.predicted_object_poses), compose(motions, own),
                               atol=1e-9)  # fmt: skip
    # The baseline serves any twist (here one no motion model knows), one prediction.
    base = client.call(predictor="baseline", vx=0.2)
    assert base.status == PredictPush.Response.OK and base.predictor == "baseline", base.message
    assert len(base.predicted_object_poses.poses) == 1
    assert base.covariances.tolist() == [0.0] * 36, "no covariance: all zero (unknown)"


class SlowPredictor(PushPredictor):
    """A predictor that takes its time (a long annealing run, without the CPU cost)."""

    delay = 1.5

    def predict(self, *args, **kwargs):
        time.sleep(self.delay)
        return super().predict(*args, **kwargs)


def test_features_keep_flowing_during_a_long_prediction(ros, small_model_file,
                                                        cylinder_features):  # fmt: skip
    node = _node(ros, small_model_file, predictor=SlowPredictor(load_model(small_model_file)))
    client = Client(ros)
    client.publish(cylinder_features)
    wait_for(lambda: node.features_received == 1, what="features at the node")
    stop = threading.Event()

    def stream():
        while not stop.is_set():
            client.publish(cylinder_features)
            time.sleep(0.1)

    streamer = threading.Thread(target=stream)
    # The paper's RO: the node's own (slow) predictor answers it; the improved ones run on
    # variants of it (PushPredictor.variant), which do not sleep.
    future = client.call_async(predictor="ro_paper")
    time.sleep(0.2)
    before = node.features_received
    streamer.start()
    try:
        time.sleep(0.8)
        assert not future.done(), "the prediction should still be running"
        during = node.features_received - before
    finally:
        stop.set()
        streamer.join()
    assert during >= 4, f"only {during} features arrived during the prediction"
    assert wait(future).success


def test_four_concurrent_clients_get_the_same_answer(ros, small_model_file, cylinder_features):
    node = _node(ros, small_model_file)
    clients = [Client(ros, f"client_{i}") for i in range(4)]
    clients[0].publish(cylinder_features)
    wait_for(lambda: node.features_received == 1, what="features at the node")
    assert clients[0].call(n=3).success
    futures = [c.call_async(env=3, n=3) for c in clients]
    answers = [wait(f) for f in futures]
    assert all(a.success for a in answers), [a.message for a in answers]
    first = _poses(answers[0].predicted_object_poses)
    for a in answers[1:]:
        np.testing.assert_array_equal(_poses(a.predicted_object_poses), first)


def test_a_request_sent_with_a_new_shot_is_answered_about_it(ros, small_model_file,
                                                              cylinder_features):  # fmt: skip
    """A caller who publishes a shot and asks at once gets an answer about that shot: a
    request dispatched while the shot is being stored waits for it."""
    node = _node(ros, small_model_file)
    client = Client(ros)
    client.publish(cylinder_features)
    wait_for(lambda: node.features_received == 1, what="features at the node")
    assert client.call().success
    about_it = 0
    for k in range(6):
        msg = client.publish(cylinder_features)
        answer = client.call(link="front" if k % 2 else "side")
        assert answer.success, answer.message
        about_it += answer.object_pose.header.stamp == msg.header.stamp
    assert about_it >= 5, f"only {about_it} of 6 answers were about the shot just published"
