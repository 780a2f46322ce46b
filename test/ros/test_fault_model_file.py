"""A model file replaced by a corrupt one while ``predictor_node`` runs: refused, old model kept.

The node serves predictions from a model file; the file is then overwritten with a
damaged one (empty, truncated, garbage, a valid archive with NaN inside) and the node is
asked over DDS to reload it (setting ``model_path``, through the parameter service as
``ros2 param set`` does). Each reload is refused with a reason that names the file, and
the node goes on answering ``/predict_push`` with the old model, the same answer as before.
A good file is then accepted again.
"""

from __future__ import annotations

import io
import shutil

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from pioneer_push_predictor_interfaces.srv import PredictPush  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from pioneer_push_predictor.features import extract_features  # noqa: E402
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw  # noqa: E402
from pioneer_push_predictor.ros import conversions as conv  # noqa: E402
from pioneer_push_predictor.ros.pointcloud2 import features_to_cloud  # noqa: E402
from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS, PredictorNode  # noqa: E402
from pioneer_push_predictor.sim import World, viewing_pose  # noqa: E402

TIMEOUT_S = 30.0


def _wait(future, timeout: float = TIMEOUT_S):
    import threading

    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout), "no answer over DDS"
    return future.result()


def _corruptions(good: bytes) -> dict[str, bytes]:
    with np.load(io.BytesIO(good), allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    name = next(k for k, a in arrays.items() if k != "meta" and a.dtype.kind == "f")
    arrays[name] = arrays[name].copy()
    arrays[name].flat[0] = np.nan
    with_nan = io.BytesIO()
    np.savez_compressed(with_nan, **arrays)
    return {
        "empty": b"",
        "truncated": good[: len(good) // 2],
        "garbage": np.random.default_rng(0).bytes(4096),
        "nan inside": with_nan.getvalue(),
    }


def test_corrupt_model_file_is_refused_and_the_old_model_kept(ros, small_model_file, tmp_path):
    model = tmp_path / "model.npz"
    shutil.copy(small_model_file, model)
    overrides = [Parameter("model_path", value=str(model)), Parameter("stale_after", value=0.0)]
    predictor = ros.add(PredictorNode(context=ros.context, parameter_overrides=overrides))
    client_node = ros.add(rclpy.create_node("model_fault_client", context=ros.context))
    features_pub = client_node.create_publisher(PointCloud2, "surface_features", LATCHED_QOS)
    predict = client_node.create_client(PredictPush, "predict_push")
    params = AsyncParameterClient(client_node, "predictor_node")
    assert predict.wait_for_service(timeout_sec=TIMEOUT_S)
    assert params.wait_for_services(timeout_sec=TIMEOUT_S)

    world = World.from_object("cylinder")
    pose = make_pose([1.2, 0.1, world.spec.rest_height], quat_from_yaw(0.3))
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    features = extract_features(world.depth_cloud(1), world.camera_pose(), rng=1)
    stamp = client_node.get_clock().now().to_msg()
    features_pub.publish(features_to_cloud(features, "odom", stamp))

    request = PredictPush.Request(duration=4.0, num_env_contacts=0, num_predictions=3)
    request.action.linear.x = 0.1

    def answer() -> np.ndarray:
        for _ in range(int(TIMEOUT_S / 0.1)):
            response = _wait(predict.call_async(request))
            if response.status != PredictPush.Response.NO_OBJECT:
                break
        assert response.success, response.message
        return np.array([conv.pose_from_msg(p) for p in response.predicted_object_poses.poses])

    before = answer()
    good = model.read_bytes()
    for kind, data in _corruptions(good).items():
        model.write_bytes(data)  # replaced under the running node
        result = _wait(params.set_parameters([Parameter("model_path", value=str(model))]))
        (outcome,) = result.results
        assert not outcome.successful, f"{kind}: a corrupt model was accepted"
        assert str(model) in outcome.reason and "\n" not in outcome.reason, outcome.reason
        np.testing.assert_allclose(answer(), before, err_msg=f"{kind}: the old model changed")
    model.write_bytes(good)
    (outcome,) = _wait(params.set_parameters([Parameter("model_path", value=str(model))])).results
    assert outcome.successful, outcome.reason
    np.testing.assert_allclose(answer(), before)
    assert predictor.predictions >= 6
