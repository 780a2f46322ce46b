"""Record the sample bags in ``bags/`` from the simulated world, through ``pioneer-push record``.

    PYTHONPATH=$PWD .venv/bin/python scripts/record_sample_bags.py            # every bag
    PYTHONPATH=$PWD .venv/bin/python scripts/record_sample_bags.py cuboid_front_push --out /tmp/b

Per bag, three processes talk over DDS as on a robot: the fake driver (child process, the
world already in its start state), ``pioneer-push record`` (child process) and this script's
node, which publishes the object's description, resets the world (the driver answers with
the "before" shot), holds ``cmd_vel`` at 10 Hz for the push, stops, and resets the world to
its state after the push (the "after" shot; camera rate 0 keeps the bag to two shots). Then
it stops the recorder with SIGINT. Seeds, friction and placements are fixed, so the bags'
content is reproducible; only message counts of the periodic topics vary by a message or
two (wall-clock timing).

Topics: ``/camera/depth/points``, ``/cmd_vel``, ``/odom``, ``/object/ground_truth`` and
``/object/description`` (``std_msgs/String``, transient-local, like ``/robot_description``:
the object file's YAML, with the friction used, so that ``replay --with-driver`` can rebuild
the world without being told the object).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DESCRIPTION_TOPIC = "/object/description"
TOPICS = (
    "/camera/depth/points",
    "/cmd_vel",
    "/odom",
    "/object/ground_truth",
    DESCRIPTION_TOPIC,
)
#: cmd_vel rate while a push is held (at least 10 Hz, as a driver expects).
CMD_RATE_HZ = 10.0
#: Seconds after the stop command before the "after" reset (the base decelerates in 0.33 s).
SETTLE_S = 1.0
TIMEOUT_S = 30.0
#: Gap (m) between link face and object face at the start: contact within 0.05 s.
START_GAP = 0.002


@dataclass(frozen=True)
class SamplePush:
    """One sample bag: object, link, which contact face, the command and the world's seed."""

    name: str
    object: str
    link: str
    face_normal: tuple[float, float]  # object frame; the face whose normal is closest
    twist: tuple[float, float]  # (vx m/s, wz rad/s)
    duration: float  # s
    friction: float
    seed: int
    readme: str
    #: The robot starts this far (m) behind the contact pose along its heading, so that
    #: the camera sees the object whole (at contact a side-link object is out of view).
    approach: float = 0.0


SAMPLES = (
    SamplePush(
        "cuboid_front_push",
        "cuboid",
        "front",
        (-1.0, 0.0),
        (0.1, 0.0),
        4.0,
        0.25,
        1,
        "cuboid 0.2 × 0.2 × 0.3 m pushed by the front link, 0.1 m/s for 4 s, friction 0.25",
    ),
    SamplePush(
        "cylinder_side_push",
        "cylinder",
        "side",
        (-0.7071, -0.7071),
        (0.1, 0.0),
        6.0,
        0.25,
        2,
        "cylinder r 0.1 m h 0.2 m: the robot drives 0.35 m to it and pushes it with the "
        "left side link, 0.1 m/s for 6 s in all, friction 0.25",
        approach=0.35,
    ),
)


def start_state(sample: SamplePush) -> tuple[np.ndarray, str]:
    """Object pose ``[x, y, yaw]`` in odom with the robot at the origin, and the object YAML."""
    from pioneer_push_predictor.features import FeatureParams, FeaturesError, segment_object
    from pioneer_push_predictor.geometry import compose, inverse, make_pose, yaw_from_quat
    from pioneer_push_predictor.sim import World, contact_faces, load_object
    from pioneer_push_predictor.sim.placement import robot_pose_for_contact

    spec = load_object(sample.object)
    faces = contact_faces(spec)
    face = max(faces, key=lambda f: float(f.normal @ np.asarray(sample.face_normal)))
    object_pose = make_pose([0.0, 0.0, 0.0])
    robot = robot_pose_for_contact(object_pose, face, sample.link, gap=START_GAP)
    robot = compose(robot, make_pose([-sample.approach, 0.0, 0.0]))
    relative = compose(inverse(robot), object_pose)
    pose = np.array([relative[0], relative[1], float(yaw_from_quat(relative[3:]))])
    text = f"{spec.text.rstrip()}\n# recorded with this friction (pioneer-push sample bag)\n"
    text += f"friction: {sample.friction}\n"
    world = World(spec)
    world.place(make_pose([0.0, 0.0, 0.0]), make_pose([pose[0], pose[1], 0.0]), sample.friction)
    try:  # the shot before must show the object to the features' segmentation
        camera = compose(world.robot_pose(), world.mount.base_T_optical)
        segment_object(world.depth_cloud(sample.seed), camera, FeatureParams(), sample.seed)
    except FeaturesError as err:
        msg = f"{sample.name}: the camera does not see the object from the start pose: {err}"
        raise RuntimeError(msg) from err
    return pose, text


def _python(*args: str) -> list[str]:
    return [sys.executable, *args]


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH", "")
    return dict(os.environ, PYTHONPATH=f"{REPO}{os.pathsep}{path}" if path else str(REPO))


def _driver_command(params_file: Path) -> list[str]:
    from pioneer_push_predictor.config import config_files
    from pioneer_push_predictor.ros.processes import node_command

    return node_command(
        "pioneer_push_predictor.ros.fake_pioneer_driver", [*config_files(), params_file], []
    )


def _driver_params(object_file: Path, pose: np.ndarray, seed: int) -> str:
    """A parameter file for the driver, read after the shipped ones.

    (A ``-p`` on the command line does not override a node's own section of a
    ``--params-file``; a later file's section does.)
    """
    return (
        "fake_pioneer_driver:\n"
        "  ros__parameters:\n"
        "    camera_rate: 0.0\n"
        "    odom_rate: 20.0\n"
        "    real_time_factor: 1.0\n"
        f"    object: '{object_file}'\n"
        f"    object_pose: [{pose[0]!r}, {pose[1]!r}, {pose[2]!r}]\n"
        f"    seed: {seed}\n"
    )


class Pusher:
    """This script's side: the package's chain client (reset, hold a twist on cmd_vel,
    odometry, ground truth and camera shots) and the object's description."""

    def __init__(self, context) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from std_msgs.msg import String

        from pioneer_push_predictor.ros.client import ChainClient, Stream

        self.client = ChainClient(
            context, name="sample_bag_pusher", cmd_vel=True, timeout=TIMEOUT_S,
            streams=(Stream.ODOM, Stream.GROUND_TRUTH, Stream.CLOUD),
        )  # fmt: skip
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.description = self.client.node.create_publisher(String, DESCRIPTION_TOPIC, latched)
        self._string = String

    def recorder_listens(self) -> bool:
        """Whether the recorder subscribed to every topic (ours and the driver's)."""
        for topic in TOPICS:
            infos = self.client.node.get_subscriptions_info_by_topic(topic)
            if not any(i.node_name == "bag_recorder" for i in infos):
                return False
        return True

    def publish_description(self, text: str) -> None:
        self.description.publish(self._string(data=text))

    def close(self) -> None:
        self.client.close()


def wait_until(predicate, what: str, timeout: float = TIMEOUT_S) -> None:
    from pioneer_push_predictor.ros.client import wait_until as wait

    wait(predicate, timeout, what)


def _stop(proc: subprocess.Popen, sig: int = signal.SIGINT) -> tuple[int, str]:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out or ""


def record(sample: SamplePush, out: Path) -> Path:
    """Record one sample bag into ``out / sample.name``; returns the bag's path."""
    import rclpy

    from pioneer_push_predictor.geometry import make_pose
    from pioneer_push_predictor.ros import conversions as conv
    from pioneer_push_predictor.ros.client import Stream

    bag = out / sample.name
    if bag.exists():
        raise RuntimeError(f"{bag} exists; remove it first to record it again")
    pose, text = start_state(sample)
    with tempfile.TemporaryDirectory() as tmp:
        object_file = Path(tmp) / f"{sample.object}.yaml"
        object_file.write_text(text, encoding="utf-8")
        params_file = Path(tmp) / "driver.yaml"
        params_file.write_text(_driver_params(object_file, pose, sample.seed), encoding="utf-8")
        driver = subprocess.Popen(
            _driver_command(params_file),
            env=_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        recorder = None
        context = rclpy.Context()
        rclpy.init(context=context)
        pusher = Pusher(context)
        try:
            client = pusher.client
            pusher.publish_description(text)
            wait_until(lambda: client.count(Stream.ODOM) > 0, "the driver's /odom")
            recorder = subprocess.Popen(
                _python("-m", "pioneer_push_predictor.cli", "record", "--out", str(bag),
                        "--topics", *TOPICS, "--compression", "zstd"),
                env=_env(),
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )  # fmt: skip
            wait_until(pusher.recorder_listens, "the recorder to subscribe to every topic")
            time.sleep(0.5)  # a few /odom before anything happens: the start state
            robot_start = make_pose([0.0, 0.0, 0.0])
            object_start = make_pose([pose[0], pose[1], 0.0], _yaw_quat(pose[2]))
            shots = client.count(Stream.CLOUD)
            client.reset(str(object_file), object_start, robot_start, friction=sample.friction,
                         seed=sample.seed)  # fmt: skip
            client.wait_count(Stream.CLOUD, shots, what="the 'before' shot")
            client.hold(sample.twist, sample.duration, CMD_RATE_HZ)
            time.sleep(SETTLE_S)
            robot_end = conv.pose_from_msg(client.latest(Stream.ODOM).pose.pose)
            object_end = conv.pose_from_msg(client.latest(Stream.GROUND_TRUTH).pose)
            shots = client.count(Stream.CLOUD)
            client.reset(str(object_file), object_end, robot_end, friction=sample.friction,
                         seed=sample.seed + 1)  # fmt: skip
            client.wait_count(Stream.CLOUD, shots, what="the 'after' shot")
            time.sleep(0.5)
        finally:
            code, log = _stop(recorder) if recorder is not None else (1, "")
            _stop(driver)
            pusher.close()
            rclpy.try_shutdown(context=context)
    if code != 0:
        raise RuntimeError(f"pioneer-push record failed ({code}):\n{log}")
    print(log.strip())
    return bag


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([0.0, 0.0, np.sin(yaw / 2.0), np.cos(yaw / 2.0)])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="bags to record (default: all)")
    parser.add_argument("--out", type=Path, default=REPO / "bags", help="folder (default bags/)")
    args = parser.parse_args(argv)
    known = {s.name: s for s in SAMPLES}
    unknown = [n for n in args.names if n not in known]
    if unknown:
        print(f"unknown sample {unknown}; choose from {', '.join(known)}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    from pioneer_push_predictor.ros.dds import use_large_message_profile

    use_large_message_profile()  # ours and the children's
    for name in args.names or list(known):
        bag = record(known[name], args.out)
        size = sum(f.stat().st_size for f in bag.iterdir())
        print(f"{bag}: {size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
