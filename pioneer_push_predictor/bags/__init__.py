"""rosbag2 recording and replay, pure core (rosbags; no rclpy).

Bags written here are rosbag2 folders (``metadata.yaml`` + one ``.mcap`` or ``.db3`` file)
with message definitions and offered QoS profiles, so they open in ``ros2 bag``, Foxglove
and the ``mcap`` tools. Bags read here are whatever ``ros2 bag`` writes (metadata versions
1–9, split into several files, compressed), a folder of storage files without
``metadata.yaml``, or one ``.mcap``/``.db3`` file; truncated mcap files are recovered
(:mod:`~pioneer_push_predictor.bags.recover`, :func:`recover_bag`). Messages are kept as
serialized CDR bytes; the ROS layer (``pioneer_push_predictor.ros.recorder`` / ``.player``)
bridges them to rclpy.
"""

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.metadata import BagMetadata, TopicMetadata, read_metadata
from pioneer_push_predictor.bags.qos import (
    DEFAULT_QOS,
    INFINITE_NS,
    QUEUE_DEPTH,
    adapted_qos,
    describe_qos,
    qos_to_dict,
    time_from_ns,
    time_to_ns,
)
from pioneer_push_predictor.bags.reader import (
    BagInfo,
    BagMessage,
    BagReader,
    TopicInfo,
    find_bags,
    is_bag,
    read_info,
)
from pioneer_push_predictor.bags.repair import RecoveredBag, recover_bag
from pioneer_push_predictor.bags.synthetic import PushToWrite, write_push_bag
from pioneer_push_predictor.bags.timing import pace
from pioneer_push_predictor.bags.types import (
    INTERFACES_PACKAGE,
    ensure_type,
    interface_types,
    make_typestore,
    message_definition,
    service_types,
)
from pioneer_push_predictor.bags.writer import BAG_VERSION, BagWriter, Compression, Storage

__all__ = [
    "BAG_VERSION",
    "DEFAULT_QOS",
    "INFINITE_NS",
    "INTERFACES_PACKAGE",
    "QUEUE_DEPTH",
    "BagError",
    "BagInfo",
    "BagMessage",
    "BagMetadata",
    "BagReader",
    "BagWriter",
    "Compression",
    "PushToWrite",
    "RecoveredBag",
    "Storage",
    "TopicInfo",
    "TopicMetadata",
    "adapted_qos",
    "describe_qos",
    "ensure_type",
    "find_bags",
    "interface_types",
    "is_bag",
    "make_typestore",
    "message_definition",
    "pace",
    "qos_to_dict",
    "read_info",
    "read_metadata",
    "recover_bag",
    "service_types",
    "time_from_ns",
    "time_to_ns",
    "write_push_bag",
]
