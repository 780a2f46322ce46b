"""rosbag2 recording and replay, pure core (rosbags; no rclpy).

Bags are rosbag2 directories (``metadata.yaml`` + one ``.mcap`` or ``.db3`` file) with
message definitions and offered QoS profiles, so they open in ``ros2 bag``, Foxglove and
the ``mcap`` tools. Messages are kept as serialized CDR bytes; the ROS layer
(``pioneer_push_predictor.ros.recorder`` / ``.player``) bridges them to rclpy.
"""

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.qos import (
    DEFAULT_QOS,
    INFINITE_NS,
    QUEUE_DEPTH,
    adapted_qos,
    time_from_ns,
    time_to_ns,
)
from pioneer_push_predictor.bags.reader import (
    BagInfo,
    BagMessage,
    BagReader,
    TopicInfo,
    read_info,
)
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
    "BagReader",
    "BagWriter",
    "Compression",
    "PushToWrite",
    "Storage",
    "TopicInfo",
    "adapted_qos",
    "ensure_type",
    "interface_types",
    "make_typestore",
    "message_definition",
    "pace",
    "read_info",
    "service_types",
    "time_from_ns",
    "time_to_ns",
    "write_push_bag",
]
