"""The soak (``pioneer-push soak``): the whole chain under load for a while, failures counted.

:func:`run_soak` starts the chain as ``pioneer-push bringup`` does (``fake_pioneer_driver``,
``pointcloud_node``, ``predictor_node``, ``push_executor``; discovery limited to this
machine) and a bounded CPU hog (one busy loop per core by default), then for the settings'
``duration``:

- ``clients`` clients (each its own node) call ``/predict_push`` with random valid pushes
  (best link, front or side; straight, left or right; RO or RO+3OE), each starting a call
  every ``client_period`` s (staggered; a slow answer delays the next call);
- a scenario loop resets the world (a library object at a random yaw 1.2 m ahead, the
  robot where the camera sees it), waits for the new object's surface features, asks
  ``/predict_push`` for a push on it and executes that push with ``execute_push``.

The :class:`~pioneer_push_predictor.soak.report.SoakReport` holds every call's outcome
(answered, refused with which status, failed: no answer, an error status, a dead node), the
round-trip latency of ``/predict_push`` and the predictor's own compute time, how long each
phase of the scenario loop took, the CPU each process used, the drift of the driver's
simulated time against its steady clock (from its ``diagnostics``), and each node's
resident memory at the start and the end.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from pioneer_push_predictor_interfaces.action import ExecutePush
from pioneer_push_predictor_interfaces.srv import PredictPush, ResetWorld
from rclpy.action import ActionClient
from rclpy.executors import MultiThreadedExecutor
from sensor_msgs.msg import PointCloud2

from pioneer_push_predictor.config import config_files
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.client import call
from pioneer_push_predictor.ros.errors import NoAnswerError
from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS
from pioneer_push_predictor.ros.processes import Child, start_chain, stop_chain
from pioneer_push_predictor.sim import DEFAULT_FRICTION_RANGE, viewing_pose
from pioneer_push_predictor.soak import (
    CpuHog,
    SoakError,
    cpu_seconds,
    machine_cpu_ticks,
    rss_bytes,
)
from pioneer_push_predictor.soak.report import ClockSample, Counter, SoakReport
from pioneer_push_predictor.soak.settings import (
    ACTIONS,
    CALL_TIMEOUT_S,
    OBJECT_DISTANCE,
    PREDICT_DURATION_S,
    RSS_SAMPLE_S,
    SCENARIO_OBJECTS,
    SHOT_TIMEOUT_S,
    STARTUP_TIMEOUT_S,
    SoakSettings,
)

#: Seconds the CPU hog may outlive the load (start-up of the measurement, the stop).
HOG_MARGIN_S = 120.0
#: Seconds between two progress lines.
PROGRESS_S = 60.0
_R = PredictPush.Response
STATUS_NAMES = {_R.OK: "OK", _R.NO_OBJECT: "NO_OBJECT", _R.STALE_OBJECT: "STALE_OBJECT",
                _R.BAD_REQUEST: "BAD_REQUEST", _R.UNKNOWN_ACTION: "UNKNOWN_ACTION",
                _R.NO_MODEL: "NO_MODEL", _R.NO_FEASIBLE_CONTACT: "NO_FEASIBLE_CONTACT",
                _R.FAILED: "FAILED"}  # fmt: skip
#: Refusals that describe the world's state or the model's reach (a link without that
#: action's motion model): correct answers, not faults of the chain.
WORLD_REFUSALS = (_R.NO_OBJECT, _R.STALE_OBJECT, _R.NO_FEASIBLE_CONTACT, _R.UNKNOWN_ACTION)


def run_soak(
    settings: SoakSettings, model: Path, command: str, say: Callable[[str], None] = print
) -> SoakReport:
    """One soak run (see the module docstring); rclpy is initialised and shut down here.

    ``model``: the predictor's model file; ``command``: the command line, for the report;
    ``say``: progress lines. The nodes' output goes to ``settings.out / "nodes.log"``."""
    report = SoakReport(command=command, duration_s=settings.duration,
                        clients=settings.clients, hog_workers=settings.hog_workers,
                        targets=settings.targets())  # fmt: skip
    rclpy.init(args=["--ros-args"])
    soak = SoakClients(settings.clients)
    try:
        if soak.chain_running():
            report.notes.append("another chain answers on this ROS_DOMAIN_ID: not started")
            report.predict.fail("another chain is running on this ROS_DOMAIN_ID")
            return report
        log_path = settings.out / "nodes.log"
        say(f"starting the chain (model {model}); node logs in {log_path}")
        with log_path.open("w") as log:
            node_args = {"predictor_node": {"seed": str(settings.seed)}}
            children = start_chain(config_files(), model=model, node_args=node_args, output=log)
            try:
                _measure(soak, children, settings, report, say)
            finally:
                say("stopping the chain")
                stop_chain(children, grace=5.0)
    finally:
        soak.close()
        rclpy.utilities.try_shutdown()
    return report


def _measure(
    soak: SoakClients, children: list[Child], settings: SoakSettings, report: SoakReport,
    say: Callable[[str], None],
) -> None:  # fmt: skip
    """Warm-up, then the load with memory and CPU read before, during and after."""
    soak.wait_for_chain(children)
    for c in children:
        report.rss_cold[c.name] = rss_bytes(c.process.pid)
    rng = np.random.default_rng(settings.seed)
    say(f"warm-up: {settings.warm_up} scenario cycles")
    for _ in range(settings.warm_up):
        soak.scenario(rng, settings.push_duration, report, warm_up=True)
    for c in children:
        report.rss_start[c.name] = rss_bytes(c.process.pid)
    soak.children = children
    say(f"load for {settings.duration:g} s: {settings.clients} clients, scenario loop, "
        f"CPU hog of {settings.hog_workers}")  # fmt: skip
    # Each busy loop in a session of its own, as another program's would be: in the soak's
    # own session the kernel's autogroup gave the whole hog one session's share (0.36 of
    # 2 cores in a 120-s run), not a core per loop.
    hog = CpuHog(settings.hog_workers, settings.duration + HOG_MARGIN_S, own_sessions=True)
    with hog:
        cpu_before = _cpu_seconds(children)
        machine_before = machine_cpu_ticks()
        wall_before = time.monotonic()
        soak.run(settings, rng, report, say)
        report.load_wall_s = time.monotonic() - wall_before
        busy, total = (b - a for a, b in zip(machine_before, machine_cpu_ticks(), strict=True))
        report.machine_busy = busy / total if total > 0 else math.nan
        for name, seconds in _cpu_seconds(children).items():
            report.cpu_s[name] = seconds - cpu_before.get(name, 0.0)
        report.cpu_s["cpu_hog"] = hog.cpu_seconds()
    report.load_average = list(os.getloadavg())
    for c in children:
        alive = c.process.poll() is None
        report.nodes_alive_at_end[c.name] = alive
        if alive:
            try:
                report.rss_end[c.name] = rss_bytes(c.process.pid)
            except SoakError as err:
                report.notes.append(str(err))
    report.clock = soak.clock_samples()


def _cpu_seconds(children: list[Child]) -> dict[str, float]:
    """CPU seconds so far of each node alive and of this process (``soak``)."""
    out = {"soak": cpu_seconds(os.getpid())}
    for c in children:
        try:
            out[c.name] = cpu_seconds(c.process.pid)
        except SoakError:
            pass  # gone: reported at the end
    return out


class SoakClients:
    """The soak's ROS side: a scenario node and ``n`` predict_push client nodes, one executor."""

    def __init__(self, n: int) -> None:
        self._lock = threading.Condition()
        self._features_stamps: list[float] = []
        self._clock: list[ClockSample] = []
        self.node = rclpy.create_node("pioneer_push_soak")
        self.node.create_subscription(PointCloud2, "surface_features", self._on_features,
                                      LATCHED_QOS)  # fmt: skip
        self.node.create_subscription(DiagnosticArray, "diagnostics", self._on_diagnostics, 10)
        self.node.create_subscription(PoseStamped, "object/ground_truth", lambda _m: None, 10)
        self._reset = self.node.create_client(ResetWorld, "fake_pioneer/reset")
        self._predict = self.node.create_client(PredictPush, "predict_push")
        self._execute = ActionClient(self.node, ExecutePush, "execute_push")
        self.clients = [rclpy.create_node(f"pioneer_push_soak_client_{k}") for k in range(n)]
        self._client_services = [c.create_client(PredictPush, "predict_push")
                                 for c in self.clients]  # fmt: skip
        self.children: list[Child] = []
        self._executor = MultiThreadedExecutor(num_threads=n + 3)
        for node in (self.node, *self.clients):
            self._executor.add_node(node)
        self._thread = threading.Thread(target=self._executor.spin, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._execute.destroy()
        self._executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)
        for node in (self.node, *self.clients):
            node.destroy_node()

    # ------------------------------------------------------------------ topics

    def _on_features(self, msg: PointCloud2) -> None:
        with self._lock:
            self._features_stamps.append(conv.time_from_msg(msg.header.stamp))
            del self._features_stamps[:-10]
            self._lock.notify_all()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith("simulated clock"):
                v = {kv.key: kv.value for kv in status.values}
                try:
                    sample = ClockSample(float(v["sim_time"]), float(v["steady_time"]),
                                         float(v["dropped"]), float(v["max_lag"]))  # fmt: skip
                except (KeyError, ValueError):
                    continue
                with self._lock:
                    self._clock.append(sample)

    def clock_samples(self) -> list[ClockSample]:
        with self._lock:
            return list(self._clock)

    # ------------------------------------------------------------------ chain

    def chain_running(self) -> bool:
        time.sleep(1.0)  # discovery
        return bool(self._predict.service_is_ready() or self._reset.service_is_ready())

    def wait_for_chain(self, children: list[Child]) -> None:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        for ready in (lambda: self._reset.wait_for_service(timeout_sec=0.5),
                      lambda: self._predict.wait_for_service(timeout_sec=0.5),
                      lambda: self._execute.wait_for_server(timeout_sec=0.5),
                      lambda: all(c.wait_for_service(timeout_sec=0.5)
                                  for c in self._client_services)):  # fmt: skip
            while not ready():
                dead = [c.name for c in children if c.process.poll() is not None]
                if dead or time.monotonic() > deadline:
                    why = f"{', '.join(dead)} exited" if dead else "timed out"
                    msg = f"the chain did not come up: {why}"
                    raise SoakError(msg)

    @staticmethod
    def _call(client: Any, request: Any, timeout: float = CALL_TIMEOUT_S) -> tuple[Any, float]:
        """``(answer or None, seconds)``."""
        t0 = time.perf_counter()
        try:
            answer = call(client, request, timeout)
        except NoAnswerError:
            answer = None
        return answer, time.perf_counter() - t0

    def _now(self) -> float:
        return float(self.node.get_clock().now().nanoseconds * 1e-9)

    # ------------------------------------------------------------------ load

    def run(
        self, settings: SoakSettings, rng: np.random.Generator, report: SoakReport,
        say: Callable[[str], None] = print,
    ) -> None:  # fmt: skip
        """The clients and the scenario loop for ``settings.duration`` s, counted into
        ``report``."""
        duration, push_duration = settings.duration, settings.push_duration
        stop = threading.Event()
        seeds = rng.integers(2**31 - 1, size=len(self.clients))
        period, n = settings.client_period, len(self.clients)
        threads = [
            threading.Thread(
                target=self._client_loop,
                args=(service, int(seed), stop, report, period, k * period / n),
                daemon=True,
            )
            for k, (service, seed) in enumerate(zip(self._client_services, seeds, strict=True))
        ]
        for t in threads:
            t.start()
        start = time.monotonic()
        deadline = start + duration
        last_say = last_sample = -math.inf
        while time.monotonic() < deadline:
            if time.monotonic() - last_sample >= RSS_SAMPLE_S:
                last_sample = time.monotonic()
                self._sample_rss(last_sample - start, report)
            self.scenario(rng, push_duration, report)
            if time.monotonic() - last_say > PROGRESS_S:
                last_say = time.monotonic()
                say(f"{deadline - last_say:.0f} s left: predict_push {report.predict.total} "
                    f"({report.predict.failed} failed), resets {report.resets.ok}, pushes "
                    f"{report.pushes.ok}")  # fmt: skip
        stop.set()
        for t in threads:
            t.join(timeout=CALL_TIMEOUT_S + 5.0)

    def _sample_rss(self, t: float, report: SoakReport) -> None:
        for c in self.children:
            try:
                report.rss_samples.setdefault(c.name, []).append((t, rss_bytes(c.process.pid)))
            except SoakError:
                pass  # gone: reported at the end

    @staticmethod
    def _classify(
        response: Any, seconds: float, counter: Counter, what: str, report: SoakReport
    ) -> bool:
        """Count one predict_push answer; True when it answered (status OK)."""
        if response is None:
            counter.fail(f"{what}: no answer within {CALL_TIMEOUT_S:g} s")
            return False
        counter.latencies.append(seconds)
        name = STATUS_NAMES.get(response.status, f"status {response.status}")
        if response.status == _R.OK:
            counter.ok += 1
            report.compute_times.append(float(response.compute_time))
            return True
        if response.status in WORLD_REFUSALS:
            counter.refuse(name)
        else:
            counter.fail(f"{what}: {name}: {response.message}")
        return False

    @staticmethod
    def _request(
        rng: np.random.Generator, link: str | None = None, duration: float = PREDICT_DURATION_S
    ) -> PredictPush.Request:
        _, vx, wz = ACTIONS[int(rng.integers(len(ACTIONS)))]
        request = PredictPush.Request(
            link=link if link is not None else str(rng.choice(["", "front", "side"])),
            duration=duration, num_env_contacts=int(rng.choice([0, 3])), num_predictions=5,
        )  # fmt: skip
        request.action.linear.x, request.action.angular.z = vx, wz
        return request

    def _client_loop(
        self, service: Any, seed: int, stop: threading.Event, report: SoakReport,
        period: float, offset: float,
    ) -> None:  # fmt: skip
        """Start a call every ``period`` s (the first after ``offset`` s) until ``stop``."""
        rng = np.random.default_rng(seed)
        due = time.monotonic() + offset
        while not stop.wait(max(0.0, due - time.monotonic())):
            due = time.monotonic() + period
            response, seconds = self._call(service, self._request(rng))
            with self._lock:
                self._classify(response, seconds, report.predict, "predict_push", report)

    def scenario(
        self, rng: np.random.Generator, push_duration: float, report: SoakReport,
        warm_up: bool = False,
    ) -> None:  # fmt: skip
        """Reset → fresh features → predict → execute the push (one of each, counted)."""
        if warm_up:
            resets, predicts, pushes = Counter(), Counter(), Counter()
            phase: Callable[[str, float], None] = lambda _name, _seconds: None  # noqa: E731
        else:
            resets, predicts, pushes = report.resets, report.predict, report.pushes
            phase = report.phase
        name = str(rng.choice(SCENARIO_OBJECTS))
        object_pose = make_pose([OBJECT_DISTANCE, 0.0, 0.0],
                                quat_from_yaw(float(rng.uniform(-math.pi, math.pi))))  # fmt: skip
        friction = float(rng.uniform(*DEFAULT_FRICTION_RANGE))
        request = ResetWorld.Request(object=name, friction=friction,
                                     seed=int(rng.integers(2**31 - 1)))  # fmt: skip
        request.object_pose = conv.pose_to_msg(object_pose)
        request.robot_pose = conv.pose_to_msg(viewing_pose(object_pose, heading=0.0))
        before = self._now()
        answer, seconds = self._call(self._reset, request)
        with self._lock:
            if answer is None:
                resets.fail(f"reset {name}: no answer within {CALL_TIMEOUT_S:g} s")
                return
            resets.latencies.append(seconds)
            phase("reset", seconds)
            if not answer.success:
                resets.fail(f"reset {name}: refused: {answer.message}")
                return
            resets.ok += 1
            t0 = time.perf_counter()
            if not self._lock.wait_for(lambda: any(s >= before for s in self._features_stamps),
                                       SHOT_TIMEOUT_S):  # fmt: skip
                resets.fail(f"reset {name}: no surface features within {SHOT_TIMEOUT_S:g} s")
                return
            phase("features", time.perf_counter() - t0)
        ask, response, seconds, fresh = self._predict_fresh(rng, before, phase)
        with self._lock:
            what = f"scenario predict ({name})"
            if not self._classify(response, seconds, predicts, what, report):
                return
            if not fresh:
                predicts.fail(f"scenario predict ({name}): still about the previous object")
                return
        goal = ExecutePush.Goal(duration=push_duration, use_start_pose=True, settle_time=0.3)
        goal.twist = ask.action
        goal.start_pose = response.robot_pose.pose
        self._push(goal, name, pushes, phase)

    def _predict_fresh(
        self, rng: np.random.Generator, before: float, phase: Callable[[str, float], None]
    ) -> tuple[PredictPush.Request, Any, float, bool]:
        """Ask ``/predict_push`` until the answer is about a shot taken after ``before`` (the
        predictor may still hold the previous object for a moment): ``(request, answer or
        None, seconds of the last call, fresh)``."""
        ask = self._request(rng, link="")
        t0 = time.perf_counter()
        deadline = time.monotonic() + SHOT_TIMEOUT_S
        while True:
            response, seconds = self._call(self._predict, ask)
            fresh = response is not None and (
                conv.time_from_msg(response.object_pose.header.stamp) >= before
            )
            if response is None or fresh or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        with self._lock:
            phase("predict", time.perf_counter() - t0)
        return ask, response, seconds, fresh

    def _push(
        self, goal: ExecutePush.Goal, name: str, pushes: Counter,
        phase: Callable[[str, float], None],
    ) -> None:  # fmt: skip
        t0 = time.perf_counter()
        result = self._execute_goal(goal)
        with self._lock:
            phase("push", time.perf_counter() - t0)
            if result is None:
                pushes.fail(f"push ({name}): no result")
            elif result.status == ExecutePush.Result.OK:
                pushes.ok += 1
            elif result.status == ExecutePush.Result.START_FAILED:
                pushes.refuse("START_FAILED")
            else:
                pushes.fail(f"push ({name}): status {result.status}: {result.message}")

    def _execute_goal(self, goal: ExecutePush.Goal) -> Any:
        done = threading.Event()
        holder: dict[str, Any] = {}

        def on_result(future: Any) -> None:
            holder["result"] = future.result().result
            done.set()

        def on_goal(future: Any) -> None:
            handle = future.result()
            if not handle.accepted:
                done.set()
                return
            handle.get_result_async().add_done_callback(on_result)

        self._execute.send_goal_async(goal).add_done_callback(on_goal)
        done.wait(goal.duration + CALL_TIMEOUT_S)
        return holder.get("result")
