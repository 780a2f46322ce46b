"""``predictor_node``: ``/surface_features`` → ``/query_poses``, ``/predict_push``,
``/predicted_poses``. A thin adapter over :mod:`pioneer_push_predictor.push_service`.

- Subscribes ``surface_features`` (reliable, transient-local: a late predictor still gets
  the last object) and keeps the latest object. Its pose is estimated from the feature
  positions (:func:`~pioneer_push_predictor.push_service.features_from_arrays`).
- For each new object publishes ``query_poses`` (PoseArray of link poses, both links merged,
  best first) and ``query_poses/front``, ``query_poses/side`` (each link's own) — while
  any of them has a subscriber: each shot's query poses cost about as much CPU as a
  prediction, and with a shot every second they kept a loaded machine's predictor busy.
- Serves ``predict_push``: every request is checked
  (:func:`~pioneer_push_predictor.push_request.validate_request`, then no object / stale
  object / a link pose the robot cannot take); a refusal or a failure answers
  ``success: false`` with a ``status`` code and the reason. Each prediction draws from a
  generator seeded with the ``seed`` parameter: the same request on the same object gives
  the same answer. The answer names the link and predictor used, gives the object's rigid
  motion per prediction (``predicted_motions``) and a 6×6 covariance per prediction, and a
  start pose ``start_standoff`` clear of the object seen.
- Publishes the last prediction on ``predicted_poses`` (MarkerArray, :mod:`.markers`)
  while it has a subscriber (drawing the shot's points costs a loaded machine's node
  several ms per answer); an answer nobody watched is drawn when a subscriber appears.

Threads: features arrive in their own callback group, predictions run in another and
query poses in a third, on a :class:`~rclpy.executors.MultiThreadedExecutor`, so features
keep flowing during a long prediction. A request dispatched while a shot is being stored
waits for it (up to :data:`FEATURES_SETTLE_S`): a caller who publishes a shot and asks at
once is answered about that shot. Concurrent service calls are answered one after the
other; query poses give way to waiting predictions (published when none waits). Running
predictions side by side would not make them faster — the node's process gets its share of
a busy machine whatever its thread count, and the GIL — and the per-shot cache holds one
shot (docs/reliability.md).

It needs only ``/surface_features``: nothing that only the fake driver publishes.
"""

from __future__ import annotations

import array
import gc
import threading
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseArray
from pioneer_push_predictor_interfaces.srv import PredictPush
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from pioneer_push_predictor.config import shipped_model_path
from pioneer_push_predictor.features import FeaturesError, SurfaceFeatures
from pioneer_push_predictor.learning import (
    BUDGETS,
    ModelFileError,
    PushPrediction,
    PushPredictor,
    load_model,
)
from pioneer_push_predictor.push_request import (
    RequestError,
    RequestLimits,
    Status,
    validate_request,
)
from pioneer_push_predictor.push_service import (
    MAX_PHYSICS_MEMBERS,
    PREDICTORS,
    PredictionError,
    PushService,
    ServiceSettings,
    features_from_arrays,
)
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.markers import prediction_markers
from pioneer_push_predictor.ros.memory import keep_temporaries_on_heap
from pioneer_push_predictor.ros.pointcloud2 import CloudLayoutError, cloud_to_features
from pioneer_push_predictor.ros.spin import spin_node

#: Kept for clients that test for it; the message now says which model is missing.
NO_MODEL_MESSAGE = "no model loaded"
#: Fewer features than this are not an object.
MIN_FEATURES = 3
#: Longest wait (s) of a request for a features message being stored at the same moment.
FEATURES_SETTLE_S = 0.2
#: Seconds between two looks for new subscribers of ``query_poses``.
QUERY_LISTENER_CHECK_S = 1.0
LOG_THROTTLE_S = 2.0
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
_LIMITS_PREFIX = "limits."
_RELOAD = ("model_path", "budget")


def _range(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


def _irange(lo: int, hi: int) -> list[IntegerRange]:
    return [IntegerRange(from_value=lo, to_value=hi, step=1)]


#: (name, default, description, range) of every parameter but the limits.
_PARAMETERS: tuple[tuple[str, Any, str, dict], ...] = (
    ("model_path", "", "model file (.npz); '' = the shipped model", {}),
    ("budget", "default", f"predictor search budget: {' | '.join(BUDGETS)}", {}),
    ("seed", 0, "seed of every prediction (same request, same object → same answer)",
     {"integer_range": _irange(0, 2**31 - 1)}),
    ("stale_after", 10.0, "refuse objects whose source cloud is older than this (s; 0 = never)",
     {"floating_point_range": _range(0.0, 86400.0)}),
    ("max_link_distance", 0.05, "a given link_pose's face must be this close to the object (m)",
     {"floating_point_range": _range(0.001, 1.0)}),
    ("query_pose_count", 20, "query poses published per link for each new object",
     {"integer_range": _irange(1, 1000)}),
    ("default_predictor", "",
     f"predictor of requests naming none: '' (learned, request's num_env_contacts) | "
     f"{' | '.join(PREDICTORS)}", {}),
    ("start_standoff", 0.01,
     "the returned robot_pose keeps the robot this far from the object seen (m)",
     {"floating_point_range": _range(0.0, 0.2)}),
    ("max_start_backoff", 0.05, "robot_pose may be at most this far behind the contact (m)",
     {"floating_point_range": _range(0.001, 0.5)}),
    ("max_object_pose_distance", 0.3,
     "a request's own object_pose must lie this close to the object seen (m)",
     {"floating_point_range": _range(0.001, 5.0)}),
    ("odom_frame", "odom", "frame of /surface_features and of the answers; '' accepts any", {}),
    ("physics_threads", 1,
     "threads of the physics and hybrid predictors' rollouts (same answers, less wall time)",
     {"integer_range": _irange(1, 16)}),
    ("physics_members", 0,
     "ensemble size of the physics and hybrid predictors (0: their default, 16; fewer answer "
     "sooner, with a less sharp density)",
     {"integer_range": _irange(0, MAX_PHYSICS_MEMBERS)}),
    ("physics_prior", "",
     "world file whose hidden-physics ranges the physics and hybrid ensembles draw from "
     "('': the perturbed world's)", {}),
)  # fmt: skip
#: Ranges of the RequestLimits fields (floats; ints for the counts).
_LIMIT_RANGES = {
    "max_linear_speed": (0.01, 1.2),
    "max_angular_speed": (0.01, 10.0),
    "max_duration": (0.1, 600.0),
    "max_predictions": (1, 10000),
    "default_predictions": (1, 10000),
    "max_env_contacts": (0, 100),
    "link_height_tolerance": (0.001, 1.0),
    "link_tilt_tolerance": (0.0, 3.2),
}


@dataclass(frozen=True)
class NodeConfig:
    """Everything the node reads from its parameters, checked."""

    model_path: Path
    budget: str
    limits: RequestLimits
    service: ServiceSettings
    query_pose_count: int
    odom_frame: str


def config_from_parameters(values: dict[str, Any]) -> NodeConfig:
    """A :class:`NodeConfig` from parameter values; ValueError with the reason."""
    budget = str(values["budget"])
    if budget not in BUDGETS:
        msg = f"budget must be one of {', '.join(BUDGETS)}, got {budget!r}"
        raise ValueError(msg)
    limits = RequestLimits(
        **{name: values[_LIMITS_PREFIX + name] for name in RequestLimits.__dataclass_fields__}
    )
    if limits.default_predictions > limits.max_predictions:
        msg = "limits.default_predictions must not exceed limits.max_predictions"
        raise ValueError(msg)
    path = str(values["model_path"]).strip()
    return NodeConfig(
        model_path=Path(path).expanduser() if path else shipped_model_path(),
        budget=budget,
        limits=limits,
        service=ServiceSettings(
            stale_after=float(values["stale_after"]),
            max_link_distance=float(values["max_link_distance"]),
            seed=int(values["seed"]),
            default_predictor=str(values["default_predictor"]).strip().lower(),
            start_standoff=float(values["start_standoff"]),
            max_start_backoff=float(values["max_start_backoff"]),
            max_object_pose_distance=float(values["max_object_pose_distance"]),
            physics_threads=int(values["physics_threads"]),
            physics_members=int(values["physics_members"]),
            physics_prior=str(values["physics_prior"]).strip(),
        ),
        query_pose_count=int(values["query_pose_count"]),
        odom_frame=str(values["odom_frame"]),
    )


def load_predictor(path: Path, budget: str) -> PushPredictor:
    """The predictor of the model file at ``path``; ModelFileError says what is wrong."""
    if not path.is_file():
        msg = (
            f"no model at {path}; train one with `pioneer-push collect` and `pioneer-push "
            "train`, or set the predictor's model_path parameter (bringup takes a model file)"
        )
        raise ModelFileError(msg)
    return PushPredictor(load_model(path), BUDGETS[budget])


class PredictorNode(Node):
    """Predicts object motions under pushes from the latest surface features.

    ``predictor``: a ready predictor to use instead of loading ``model_path`` (tests,
    embedding in another program).
    """

    def __init__(self, predictor: PushPredictor | None = None, **kwargs: Any) -> None:
        super().__init__("predictor_node", **kwargs)
        self._declare_parameters()
        self._config = config_from_parameters(self._parameter_values())
        if predictor is None:
            try:
                predictor = load_predictor(self._config.model_path, self._config.budget)
                reason = ""
                self.get_logger().info(f"loaded model {self._config.model_path}")
            except ModelFileError as err:
                reason = str(err)
                self.get_logger().error(f"{reason}; /predict_push answers success: false")
        else:
            reason = ""
        self._core = PushService(predictor, self._config.service, reason or NO_MODEL_MESSAGE)
        self._prepare_model()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        #: Counters (diagnostics and tests).
        self.features_received = 0
        self.features_rejected = 0
        self.predictions = 0
        self._query_done = 0

        # Features being stored right now: a request dispatched together with a new shot
        # waits for it (else it was answered about the previous shot, and the caller who
        # asked right after publishing the shot had to ask again).
        self._features_busy = 0
        self._features_done = threading.Condition()
        features_group = MutuallyExclusiveCallbackGroup()
        self._work_group = MutuallyExclusiveCallbackGroup()
        self._query_pub = self.create_publisher(PoseArray, "query_poses", LATCHED_QOS)
        self._query_link_pubs = {
            name: self.create_publisher(PoseArray, f"query_poses/{name}", LATCHED_QOS)
            for name in ("front", "side")
        }
        self._marker_pub = self.create_publisher(MarkerArray, "predicted_poses", LATCHED_QOS)
        self._features_sub = self.create_subscription(
            PointCloud2, "surface_features", self._on_features, LATCHED_QOS,
            callback_group=features_group,
        )  # fmt: skip
        # Query poses run beside the service and give way to waiting predictions: in one
        # group with the service, a new object every second kept the group busy with query
        # poses and a prediction waited for a minute on a loaded machine.
        # They cost as much as a prediction's own search (each shot's query densities): they
        # are computed only while someone subscribes to them (checked on every new object
        # and every QUERY_LISTENER_CHECK_S, so a late subscriber gets the current object's).
        self._query_deferred = False
        query_group = MutuallyExclusiveCallbackGroup()
        self._query_guard = self.create_guard_condition(
            self._publish_query_poses, callback_group=query_group
        )
        self._query_timer = self.create_timer(
            QUERY_LISTENER_CHECK_S, self._check_listeners, callback_group=query_group
        )
        self._service = self.create_service(
            PredictPush, "predict_push", self._on_predict, callback_group=self._work_group
        )
        # Markers of the latest answer are drawn after the answer has gone out (drawing
        # the shot's points costs several ms that the caller need not wait for).
        self._markers_lock = threading.Lock()
        self._markers_job: tuple[PushPrediction, SurfaceFeatures, Header] | None = None
        self._markers_guard = self.create_guard_condition(
            self._publish_markers, callback_group=MutuallyExclusiveCallbackGroup()
        )

    # ------------------------------------------------------------------ parameters

    def _declare_parameters(self) -> None:
        for name, default, text, ranges in _PARAMETERS:
            self.declare_parameter(name, default, ParameterDescriptor(description=text, **ranges))
        defaults = RequestLimits()
        for name, (lo, hi) in _LIMIT_RANGES.items():
            value = getattr(defaults, name)
            if isinstance(value, int):
                desc = ParameterDescriptor(description=f"RequestLimits.{name}",
                                           integer_range=_irange(int(lo), int(hi)))  # fmt: skip
            else:
                desc = ParameterDescriptor(description=f"RequestLimits.{name}",
                                           floating_point_range=_range(lo, hi))  # fmt: skip
            self.declare_parameter(_LIMITS_PREFIX + name, value, desc)

    def _parameter_values(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        names = [p[0] for p in _PARAMETERS] + [_LIMITS_PREFIX + n for n in _LIMIT_RANGES]
        values = {n: self.get_parameter(n).value for n in names}
        values.update(overrides or {})
        return values

    def _prepare_model(self) -> None:
        """The model's one-time work now, not in the first request (PushService.prepare)."""
        try:
            spent = self._core.prepare()
        except Exception as err:  # a model that cannot prepare still answers (or refuses)
            self.get_logger().warning(f"preparing the model failed: {type(err).__name__}: {err}")
            return
        if spent > 0.05:
            self.get_logger().info(f"prepared the model in {spent:.2f} s")

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        overrides = {p.name: p.value for p in params}
        try:
            config = config_from_parameters(self._parameter_values(overrides))
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        if any(name in overrides for name in _RELOAD):
            try:
                predictor = load_predictor(config.model_path, config.budget)
            except ModelFileError as err:
                return SetParametersResult(successful=False, reason=str(err))
            except Exception as err:  # a parameter change must never take the node down
                reason = f"cannot load {config.model_path}: {type(err).__name__}: {err}"
                return SetParametersResult(successful=False, reason=reason)
            self._core.set_predictor(predictor)
            self.get_logger().info(f"loaded model {config.model_path} ({config.budget} budget)")
            self._prepare_model()
        self._core.settings = config.service
        self._config = config
        if "query_pose_count" in overrides:
            self._query_done = 0  # republish for the current object
            self._query_guard.trigger()
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ features

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_features(self, msg: PointCloud2) -> None:
        with self._features_done:
            self._features_busy += 1
        try:
            self._store_features(msg)
        finally:
            with self._features_done:
                self._features_busy -= 1
                self._features_done.notify_all()

    def _store_features(self, msg: PointCloud2) -> None:
        try:
            frame = self._config.odom_frame
            if frame and msg.header.frame_id != frame:
                reason = (
                    f"features in frame {msg.header.frame_id!r}, expected {frame!r} "
                    "(parameter odom_frame; '' accepts any)"
                )
                raise CloudLayoutError(reason)
            poses, curvatures = cloud_to_features(msg)
            if len(poses) < MIN_FEATURES:
                reason = f"only {len(poses)} features, need at least {MIN_FEATURES}"
                raise FeaturesError(reason)
            stamp = conv.time_from_msg(msg.header.stamp)
            features = features_from_arrays(poses, curvatures, stamp)
        except (CloudLayoutError, FeaturesError, ValueError) as err:
            self.features_rejected += 1
            self.get_logger().warning(
                f"surface features ignored: {err}", throttle_duration_sec=LOG_THROTTLE_S
            )
            return
        self._core.set_features(features, self._now(), tag=msg.header)
        self.features_received += 1
        self._query_guard.trigger()

    def query_listeners(self) -> int:
        """Subscriptions matched to ``query_poses`` and its per-link topics."""
        pubs = (self._query_pub, *self._query_link_pubs.values())
        return sum(p.get_subscription_count() for p in pubs)

    def _check_listeners(self) -> None:
        """Every :data:`QUERY_LISTENER_CHECK_S`: the current object's query poses and the
        last answer's markers for subscribers that appeared since."""
        if self._markers_job is not None and self._marker_pub.get_subscription_count():
            self._markers_guard.trigger()
        self._publish_query_poses()

    def _publish_query_poses(self) -> None:
        seen = self._core.latest
        if seen is None or seen.number == self._query_done or not self._core.has_model:
            return
        if not self.query_listeners():
            return  # nobody listens: not worth a prediction's worth of work per shot
        if self._core.predictions_waiting:
            self._query_deferred = True  # the service triggers again when it is done
            return
        try:
            by_link = self._core.query_poses_giving_way(seen, self._config.query_pose_count)
        except Exception as err:  # never die on an object
            self._query_done = seen.number
            self.get_logger().warning(
                f"no query poses for object {seen.number}: {err}",
                throttle_duration_sec=LOG_THROTTLE_S,
            )
            return
        if by_link is None:  # a prediction came first (query densities stay cached)
            self._query_deferred = True
            if not self._core.predictions_waiting:  # it ended meanwhile
                self._query_deferred = False
                self._query_guard.trigger()
            return
        self._query_done = seen.number
        header = self._answer_header(seen.tag)
        merged: list[tuple[float, Any]] = []
        for link, query in by_link.items():
            poses = [conv.pose_to_msg(p) for p in query.link_poses]
            self._query_link_pubs[link.value].publish(PoseArray(header=header, poses=poses))
            merged += zip(query.log_q, poses, strict=True)
        merged.sort(key=lambda item: -item[0])
        self._query_pub.publish(PoseArray(header=header, poses=[p for _, p in merged]))

    def _answer_header(self, source: Header | None) -> Header:
        header = Header()
        if source is not None:
            header.stamp = source.stamp
            header.frame_id = self._config.odom_frame or source.frame_id
        return header

    # ------------------------------------------------------------------ service

    def _on_predict(
        self, request: PredictPush.Request, response: PredictPush.Response
    ) -> PredictPush.Response:
        try:
            return self._respond(request, response)
        finally:
            if self._query_deferred and not self._core.predictions_waiting:
                self._query_deferred = False
                self._query_guard.trigger()

    def _respond(
        self, request: PredictPush.Request, response: PredictPush.Response
    ) -> PredictPush.Response:
        try:
            return self._answer(request, response)
        except (RequestError, PredictionError) as err:
            response.status = int(err.status)
            response.message = str(err)
        except Exception as err:  # the node must survive any request
            self.get_logger().error(f"predict_push failed:\n{traceback.format_exc()}")
            response.status = int(Status.FAILED)
            response.message = f"internal error ({type(err).__name__}: {err}); see the node's log"
        response.success = False
        seen = self._core.latest
        if seen is not None:  # which shot the refusal is about
            response.object_pose.header = self._answer_header(seen.tag)
        return response

    def _answer(
        self, request: PredictPush.Request, response: PredictPush.Response
    ) -> PredictPush.Response:
        a = request.action
        push = validate_request(
            link=request.link,
            linear=[a.linear.x, a.linear.y, a.linear.z],
            angular=[a.angular.x, a.angular.y, a.angular.z],
            duration=request.duration,
            num_env_contacts=request.num_env_contacts,
            num_predictions=request.num_predictions,
            use_link_pose=request.use_link_pose,
            link_pose=conv.pose_from_msg(request.link_pose) if request.use_link_pose else None,
            use_object_pose=request.use_object_pose,
            object_pose=(
                conv.pose_from_msg(request.object_pose) if request.use_object_pose else None
            ),
            predictor=request.predictor,
            limits=self._config.limits,
        )
        with self._features_done:  # a shot that arrived with the request comes first
            self._features_done.wait_for(lambda: self._features_busy == 0, FEATURES_SETTLE_S)
        answer = self._core.predict(push, self._now())
        seen, prediction = answer.seen, answer.prediction
        header = self._answer_header(seen.tag)
        frame, stamp = header.frame_id, header.stamp
        response.status = int(Status.OK)
        response.success = True
        response.link = answer.link.value
        response.predictor = answer.predictor
        response.message = (
            f"{answer.predictor}, {answer.link.value} link, {len(answer)} predictions, "
            f"object {seen.number}, start {answer.backoff * 1000:.1f} mm behind the contact"
        )
        response.object_pose = conv.pose_stamped_to_msg(answer.object_pose, frame, stamp)
        response.link_pose = conv.pose_stamped_to_msg(answer.link_pose, frame, stamp)
        response.robot_pose = conv.pose_stamped_to_msg(answer.robot_pose, frame, stamp)
        response.predicted_object_poses = PoseArray(
            header=header, poses=[conv.pose_to_msg(p) for p in answer.object_poses]
        )
        response.predicted_motions = PoseArray(
            header=header, poses=[conv.pose_to_msg(p) for p in answer.motions]
        )
        # float64[] fields as array('d'): the message takes them without checking each value.
        response.log_likelihoods = _doubles(prediction.log_likelihoods)
        response.covariances = _doubles(answer.covariances)
        response.compute_time = float(prediction.compute_time)
        self.predictions += 1
        with self._markers_lock:
            self._markers_job = (prediction, seen.features, header)
        self._markers_guard.trigger()
        return response

    def _publish_markers(self) -> None:
        """The markers of the latest answer (older ones not drawn yet are skipped), if
        anyone subscribes (else the answer waits for :meth:`_check_listeners`)."""
        if not self._marker_pub.get_subscription_count():
            return
        with self._markers_lock:
            job, self._markers_job = self._markers_job, None
        if job is None:
            return
        prediction, features, header = job
        try:
            markers = prediction_markers(prediction, features, header.frame_id, header.stamp)
            self._marker_pub.publish(markers)
        except Exception as err:  # drawing must not cost the node
            self.get_logger().warning(f"no markers for this prediction: {err}")


def _doubles(values: Any) -> array.array:
    """``values`` (any shape) as a flat ``array('d')``, the same doubles."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def _frozen_node() -> PredictorNode:
    """A :class:`PredictorNode` whose start-up objects (modules, the model) the cyclic
    garbage collector no longer walks (a full collection over them took ≈ 50 ms in the
    middle of a prediction), and whose query densities' temporaries stay on the heap
    (:func:`~pioneer_push_predictor.ros.memory.keep_temporaries_on_heap`)."""
    keep_temporaries_on_heap()
    node = PredictorNode()
    gc.collect()
    gc.freeze()
    return node


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run pioneer_push_predictor predictor_node``."""
    spin_node(_frozen_node, args, threads=4)
