"""DDS settings the node chain needs: a shared-memory segment large enough for a Kinect cloud.

Fast DDS (the default RMW of the Jazzy wheels) gives each participant a 0.5 MB shared-memory
segment. A best-effort 640×480 cloud is 4.9 MB; between processes on one machine it is then
dropped more often than not (measured here: the fake driver's reset shot never reached a
second process in 2 of 2 runs), while a 32 MB segment delivers every one. The shipped profile
``data/dds/fastdds_large_messages.xml`` adds such a transport, keeping the built-in ones.

:func:`use_large_message_profile` points Fast DDS at it — only when the user has not chosen a
profile file or another RMW. Call it before ``rclpy.init``; child processes inherit it.
"""

from __future__ import annotations

import os
from pathlib import Path

PROFILE = Path(__file__).resolve().parents[1] / "data" / "dds" / "fastdds_large_messages.xml"
_PROFILE_VARIABLES = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
_FASTDDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def use_large_message_profile(environ: dict[str, str] | None = None) -> bool:
    """Set the Fast DDS profile variable in ``environ`` (default ``os.environ``) if unset.

    Returns True when it set it; False when another RMW is selected or a profile is chosen.
    """
    env = os.environ if environ is None else environ
    if env.get("RMW_IMPLEMENTATION", "") not in _FASTDDS_RMWS:
        return False
    if any(env.get(name) for name in _PROFILE_VARIABLES):
        return False
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    return True
