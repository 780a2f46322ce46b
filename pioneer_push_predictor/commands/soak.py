"""``pioneer-push soak``: the whole chain under load for a while, with failures counted.

Starts the chain as ``pioneer-push bringup`` does (``fake_pioneer_driver``,
``pointcloud_node``, ``predictor_node``, ``push_executor``; discovery limited to this
machine) and a bounded CPU hog (one busy loop per core by default), then for
``--duration`` seconds:

- ``--clients`` clients (each its own node) call ``/predict_push`` with random valid pushes
  (best link, front or side; straight, left or right; RO or RO+3OE), pausing 0.2–2 s;
- a scenario loop resets the world (a library object at a random yaw 1.2 m ahead, the
  robot where the camera sees it), waits for the new object's surface features, asks
  ``/predict_push`` for a push on it and executes that push with ``execute_push``.

It reports every call's outcome (answered, refused with which status, failed: no answer,
an error status, a dead node), the round-trip latency of ``/predict_push`` (p50/p90/p99),
the drift of the driver's simulated time against its steady clock (from its
``diagnostics``), and each node's resident memory at the start and the end; writes
``soak.json``, ``soak.md`` and the nodes' log into ``--out``; exits 1 when a target is missed
(0 failed calls, ≥ 300 calls, ≥ 60 resets, ≥ 60 pushes, RSS growth ≤ 50 MB per node,
drift < 1 %; the counts scale with ``--duration`` below 600 s, or are set with
``--min-calls``, ``--min-resets``, ``--min-pushes``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from pathlib import Path

#: Actions the clients ask for: (name, linear.x m/s, angular.z rad/s).
ACTIONS = (("straight", 0.1, 0.0), ("left", 0.1, math.radians(10.0)),
           ("right", 0.1, -math.radians(10.0)))  # fmt: skip
OBJECT_DISTANCE = 1.2
#: Longest wait for one answer, for the chain to come up, for a fresh shot (s).
CALL_TIMEOUT_S = 30.0
STARTUP_TIMEOUT_S = 120.0
SHOT_TIMEOUT_S = 15.0
#: Scenario cycles (reset, shot, prediction, push) before the memory is first measured: the
#: first shots and pushes allocate buffers that stay (DDS histories, shared memory, caches).
WARM_UP_CYCLES = 3
#: Seconds between two memory samples during the run.
RSS_SAMPLE_S = 15.0
#: Seconds the soak's full targets are written for (shorter runs scale the counts).
FULL_DURATION_S = 600.0
#: Seconds of the pushes asked for (the shipped model's are 4 s pushes); the executed push
#: may be shorter (``--push-duration``): the soak checks that pushes run, not how well
#: they were predicted (the demo and the evaluation do that).
PREDICT_DURATION_S = 4.0
#: Objects the scenario loop uses (small enough to see whole from the viewing pose).
SCENARIO_OBJECTS = ("test_cube", "cuboid", "triangular_prism", "rounded_triangular_prism",
                    "cylinder", "training_cube")  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=float, default=FULL_DURATION_S,
                        help="seconds of load (default 600)")  # fmt: skip
    parser.add_argument("--clients", type=int, default=4, help="predict_push clients (4)")
    parser.add_argument("--hog-workers", type=int, default=os.cpu_count() or 2,
                        help="busy loops of the CPU hog (default: one per core)")  # fmt: skip
    parser.add_argument("--push-duration", type=float, default=2.0,
                        help="seconds each executed push holds its twist (default 2)")  # fmt: skip
    parser.add_argument("--model", type=Path, help="model file (default: the shipped model)")
    parser.add_argument("--seed", type=int, default=0, help="seed of objects, poses, requests")
    parser.add_argument("--out", type=Path, default=Path("soak_out"), help="output folder")
    parser.add_argument("--warm-up", type=int, default=WARM_UP_CYCLES,
                        help=f"scenario cycles before memory is first measured "
                             f"({WARM_UP_CYCLES})")  # fmt: skip
    parser.add_argument("--min-calls", type=int,
                        help="predict_push calls to reach (default: 300, scaled down for "
                             "runs shorter than 600 s)")  # fmt: skip
    parser.add_argument("--min-resets", type=int, help="resets to reach (default: 60, scaled)")
    parser.add_argument("--min-pushes", type=int,
                        help="executed pushes to reach (default: 60, scaled)")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.push_service import shipped_model_path
    from pioneer_push_predictor.soak.report import SoakTargets

    least = (args.min_calls, args.min_resets, args.min_pushes)
    if not (args.duration > 0 and args.clients >= 1 and args.hog_workers >= 0
            and args.push_duration > 0 and args.warm_up >= 0
            and all(n is None or n >= 0 for n in least)):  # fmt: skip
        print("soak: --duration, --clients, --push-duration must be > 0; --hog-workers, "
              "--warm-up, --min-calls, --min-resets, --min-pushes >= 0",
              file=sys.stderr)  # fmt: skip
        return 2
    model = args.model if args.model is not None else shipped_model_path()
    if not model.is_file():
        print(f"soak: no model at {model} (pass --model FILE)", file=sys.stderr)
        return 2
    scale = min(1.0, args.duration / FULL_DURATION_S)
    full = SoakTargets()
    scaled = (math.ceil(full.min_predict_calls * scale), math.ceil(full.min_resets * scale),
              math.ceil(full.min_pushes * scale))  # fmt: skip
    calls, resets, pushes = (v if n is None else n for n, v in zip(least, scaled, strict=True))
    targets = SoakTargets(min_predict_calls=calls, min_resets=resets, min_pushes=pushes)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # loopback only, children too
    args.out.mkdir(parents=True, exist_ok=True)
    report = _soak(args, model, targets)
    (args.out / "soak.json").write_text(json.dumps(report.to_dict(), indent=2) + "\n")
    (args.out / "soak.md").write_text(report.markdown())
    print(report.markdown())
    print(f"soak: wrote {args.out / 'soak.json'} and {args.out / 'soak.md'}")
    return 0 if not report.misses() else 1


def _say(text: str) -> None:
    print(f"soak: {text}", flush=True)


def _soak(args: argparse.Namespace, model: Path, targets):
    import numpy as np
    import rclpy

    from pioneer_push_predictor.config import config_files
    from pioneer_push_predictor.ros.processes import start_chain, stop_chain
    from pioneer_push_predictor.soak import CpuHog, SoakError, rss_bytes
    from pioneer_push_predictor.soak.report import SoakReport

    command = "pioneer-push soak " + " ".join(sys.argv[2:] if len(sys.argv) > 2 else [])
    report = SoakReport(command=command.strip(), duration_s=args.duration,
                        clients=args.clients, hog_workers=args.hog_workers,
                        targets=targets)  # fmt: skip
    rclpy.init(args=["--ros-args"])
    client = _SoakClients(args.clients)
    try:
        if client.chain_running():
            report.notes.append("another chain answers on this ROS_DOMAIN_ID: not started")
            report.predict.fail("another chain is running on this ROS_DOMAIN_ID")
            return report
        log_path = args.out / "nodes.log"
        _say(f"starting the chain (model {model}); node logs in {log_path}")
        with log_path.open("w") as log:
            node_args = {"predictor_node": {"seed": str(args.seed)}}
            children = start_chain(config_files(), model=model, node_args=node_args, output=log)
            try:
                client.wait_for_chain(children)
                for c in children:
                    report.rss_cold[c.name] = rss_bytes(c.process.pid)
                rng = np.random.default_rng(args.seed)
                _say(f"warm-up: {args.warm_up} scenario cycles")
                for _ in range(args.warm_up):
                    client.scenario(rng, args.push_duration, report, warm_up=True)
                for c in children:
                    report.rss_start[c.name] = rss_bytes(c.process.pid)
                client.children = children
                _say(f"load for {args.duration:g} s: {args.clients} clients, scenario loop, "
                     f"CPU hog of {args.hog_workers}")  # fmt: skip
                with CpuHog(args.hog_workers, args.duration + 120.0):
                    client.run(args.duration, rng, args.push_duration, report)
                report.load_average = list(os.getloadavg())
                for c in children:
                    alive = c.process.poll() is None
                    report.nodes_alive_at_end[c.name] = alive
                    if alive:
                        try:
                            report.rss_end[c.name] = rss_bytes(c.process.pid)
                        except SoakError as err:
                            report.notes.append(str(err))
                report.clock = client.clock_samples()
            finally:
                _say("stopping the chain")
                stop_chain(children, grace=5.0)
    finally:
        client.close()
        rclpy.utilities.try_shutdown()
    return report


class _SoakClients:
    """The soak's ROS side: a scenario node and ``n`` predict_push client nodes, one executor."""

    def __init__(self, n: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from pioneer_push_predictor_interfaces.action import ExecutePush
        from pioneer_push_predictor_interfaces.srv import PredictPush, ResetWorld
        from rclpy.action import ActionClient
        from rclpy.executors import MultiThreadedExecutor
        from sensor_msgs.msg import PointCloud2

        from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS

        self._lock = threading.Condition()
        self._features_stamps: list[float] = []
        self._clock: list = []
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
        self.children: list = []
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

    def _on_features(self, msg) -> None:
        from pioneer_push_predictor.ros import conversions as conv

        with self._lock:
            self._features_stamps.append(conv.time_from_msg(msg.header.stamp))
            del self._features_stamps[:-10]
            self._lock.notify_all()

    def _on_diagnostics(self, msg) -> None:
        from pioneer_push_predictor.soak.report import ClockSample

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

    def clock_samples(self) -> list:
        with self._lock:
            return list(self._clock)

    # ------------------------------------------------------------------ chain

    def chain_running(self) -> bool:
        time.sleep(1.0)  # discovery
        return self._predict.service_is_ready() or self._reset.service_is_ready()

    def wait_for_chain(self, children) -> None:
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
                    raise RuntimeError(f"the chain did not come up: {why}")

    @staticmethod
    def _call(client, request, timeout: float = CALL_TIMEOUT_S):
        """``(answer or None, seconds)``."""
        done = threading.Event()
        t0 = time.perf_counter()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            return None, time.perf_counter() - t0
        return future.result(), time.perf_counter() - t0

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------------ load

    def run(self, duration: float, rng, push_duration: float, report) -> None:
        stop = threading.Event()
        seeds = rng.integers(2**31 - 1, size=len(self.clients))
        threads = [
            threading.Thread(
                target=self._client_loop, args=(service, int(seed), stop, report), daemon=True
            )
            for service, seed in zip(self._client_services, seeds, strict=True)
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
            if time.monotonic() - last_say > 60.0:
                last_say = time.monotonic()
                _say(f"{deadline - last_say:.0f} s left: predict_push {report.predict.total} "
                     f"({report.predict.failed} failed), resets {report.resets.ok}, pushes "
                     f"{report.pushes.ok}")  # fmt: skip
        stop.set()
        for t in threads:
            t.join(timeout=CALL_TIMEOUT_S + 5.0)

    def _sample_rss(self, t: float, report) -> None:
        from pioneer_push_predictor.soak import SoakError, rss_bytes

        for c in self.children:
            try:
                report.rss_samples.setdefault(c.name, []).append((t, rss_bytes(c.process.pid)))
            except SoakError:
                pass  # gone: reported at the end

    def _classify(self, response, seconds: float, counter, what: str) -> bool:
        """Count one predict_push answer; True when it answered (status OK)."""
        from pioneer_push_predictor_interfaces.srv import PredictPush

        r = PredictPush.Response
        names = {r.OK: "OK", r.NO_OBJECT: "NO_OBJECT", r.STALE_OBJECT: "STALE_OBJECT",
                 r.BAD_REQUEST: "BAD_REQUEST", r.UNKNOWN_ACTION: "UNKNOWN_ACTION",
                 r.NO_MODEL: "NO_MODEL", r.NO_FEASIBLE_CONTACT: "NO_FEASIBLE_CONTACT",
                 r.FAILED: "FAILED"}  # fmt: skip
        if response is None:
            counter.fail(f"{what}: no answer within {CALL_TIMEOUT_S:g} s")
            return False
        counter.latencies.append(seconds)
        name = names.get(response.status, f"status {response.status}")
        if response.status == r.OK:
            counter.ok += 1
            return True
        if response.status in (r.NO_OBJECT, r.STALE_OBJECT, r.NO_FEASIBLE_CONTACT,
                               r.UNKNOWN_ACTION):  # fmt: skip
            # The world's state or the model's reach (a link without that action's motion
            # model): a correct answer, not a fault of the chain.
            counter.refuse(name)
        else:
            counter.fail(f"{what}: {name}: {response.message}")
        return False

    def _request(self, rng, link: str | None = None, duration: float = 4.0):
        from pioneer_push_predictor_interfaces.srv import PredictPush

        _, vx, wz = ACTIONS[int(rng.integers(len(ACTIONS)))]
        request = PredictPush.Request(
            link=link if link is not None else str(rng.choice(["", "front", "side"])),
            duration=duration, num_env_contacts=int(rng.choice([0, 3])), num_predictions=5,
        )  # fmt: skip
        request.action.linear.x, request.action.angular.z = vx, wz
        return request

    def _client_loop(self, service, seed: int, stop: threading.Event, report) -> None:
        import numpy as np

        rng = np.random.default_rng(seed)
        while not stop.is_set():
            response, seconds = self._call(service, self._request(rng))
            with self._lock:
                self._classify(response, seconds, report.predict, "predict_push")
            stop.wait(float(rng.uniform(0.2, 2.0)))

    def scenario(self, rng, push_duration: float, report, warm_up: bool = False) -> None:
        """Reset → fresh features → predict → execute the push (one of each, counted)."""
        from pioneer_push_predictor_interfaces.action import ExecutePush
        from pioneer_push_predictor_interfaces.srv import ResetWorld

        from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
        from pioneer_push_predictor.ros import conversions as conv
        from pioneer_push_predictor.sim import viewing_pose
        from pioneer_push_predictor.soak.report import Counter

        counters = (Counter(), Counter(), Counter()) if warm_up else (
            report.resets, report.predict, report.pushes)  # fmt: skip
        resets, predicts, pushes = counters
        name = str(rng.choice(SCENARIO_OBJECTS))
        object_pose = make_pose([OBJECT_DISTANCE, 0.0, 0.0],
                                quat_from_yaw(float(rng.uniform(-math.pi, math.pi))))  # fmt: skip
        request = ResetWorld.Request(object=name, friction=float(rng.uniform(0.15, 0.35)),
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
            if not answer.success:
                resets.fail(f"reset {name}: refused: {answer.message}")
                return
            resets.ok += 1
            if not self._lock.wait_for(lambda: any(s >= before for s in self._features_stamps),
                                       SHOT_TIMEOUT_S):  # fmt: skip
                resets.fail(f"reset {name}: no surface features within {SHOT_TIMEOUT_S:g} s")
                return
        # The predictor may still hold the previous object for a moment: ask until the answer
        # is about the shot taken after the reset.
        ask = self._request(rng, link="", duration=PREDICT_DURATION_S)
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
            if not self._classify(response, seconds, predicts, f"scenario predict ({name})"):
                return
            if not fresh:
                predicts.fail(f"scenario predict ({name}): still about the previous object")
                return
        goal = ExecutePush.Goal(duration=push_duration, use_start_pose=True, settle_time=0.3)
        goal.twist = ask.action
        goal.start_pose = response.robot_pose.pose
        result = self._execute_goal(goal)
        with self._lock:
            if result is None:
                pushes.fail(f"push ({name}): no result")
            elif result.status == ExecutePush.Result.OK:
                pushes.ok += 1
            elif result.status == ExecutePush.Result.START_FAILED:
                pushes.refuse("START_FAILED")
            else:
                pushes.fail(f"push ({name}): status {result.status}: {result.message}")

    def _execute_goal(self, goal):
        done = threading.Event()
        holder: dict = {}

        def on_result(future) -> None:
            holder["result"] = future.result().result
            done.set()

        def on_goal(future) -> None:
            handle = future.result()
            if not handle.accepted:
                done.set()
                return
            handle.get_result_async().add_done_callback(on_result)

        self._execute.send_goal_async(goal).add_done_callback(on_goal)
        done.wait(goal.duration + CALL_TIMEOUT_S)
        return holder.get("result")
