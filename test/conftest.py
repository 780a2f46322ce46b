"""Test-wide set-up: isolate DDS traffic of this test run from everything else.

ROS_DOMAIN_ID is derived from the process id, so parallel runs on one machine do not see
each other, and discovery is limited to this host.
"""

import os

os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")
