"""The Fast DDS profile of the package's processes: prompt discovery of a late joiner, and (optionally) a fast
writer heartbeat.

Fast DDS reads its default profile file (``FASTRTPS_DEFAULT_PROFILES_FILE``) once per process, when its first
participant is made, so :func:`use_profile` must run before the first ``rclpy.init``. A profile file the user
names is always kept; with another RMW the variable is ignored.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Mapping, MutableMapping
from pathlib import Path

ANNOUNCEMENT_PERIOD = 0.25
"""Fast DDS participant announcement period (s; the library's default is 3 s). With discovery on this host only
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) a participant made after another one is matched with it only once the
older one announces itself again: a median 1.4 s at the default, 0.35 s with this period
(``benchmarks/discovery.py``). Every start gate of a graph waits for that match, so a graph whose monitor or test
node is older than its nodes started 2.5 s late."""

HEARTBEAT_PERIOD = 0.1
"""Fast DDS writer heartbeat period (s) of a recorded or lockstep graph's processes (the library's default is
3 s). A reliable reader acknowledges only in answer to a heartbeat, so the plant's wait for the acknowledgement of
its last state took up to one period, and a lost sample is resent only after one. Realtime graphs that are not
recorded keep the default: each heartbeat is answered by every reader's ACKNACK, which costs a deep-history 1 kHz
writer a stall (doc/measurements.md, "Writer history")."""

PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
"""The environment variables by which Fast DDS finds a default profile file (old and new name)."""


def profile(heartbeat: bool) -> str:
    """The profile's XML: participants announce every :data:`ANNOUNCEMENT_PERIOD`; with ``heartbeat`` every
    writer heartbeats every :data:`HEARTBEAT_PERIOD`."""
    writer = f"""
  <data_writer profile_name="ballscrew_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{round(HEARTBEAT_PERIOD * 1e9)}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>"""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ballscrew_ros_participant" is_default_profile="true">
    <rtps><builtin><discovery_config>
      <leaseAnnouncement><sec>0</sec><nanosec>{round(ANNOUNCEMENT_PERIOD * 1e9)}</nanosec></leaseAnnouncement>
    </discovery_config></builtin></rtps>
  </participant>{writer if heartbeat else ""}
</profiles>
"""


def profile_file(heartbeat: bool) -> Path:
    """The profile written once to a file named by its content under the temporary directory (atomically, so
    concurrent processes never read half a file)."""
    text = profile(heartbeat)
    folder = Path(tempfile.gettempdir()) / f"ballscrew_ros_dds_{os.getuid()}"
    path = folder / f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.xml"
    if not path.is_file():
        folder.mkdir(mode=0o700, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf8") as f:
                f.write(text)
            os.replace(tmp, path)
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
    return path


def has_profile(env: Mapping[str, str]) -> bool:
    """Whether ``env`` names a Fast DDS profile file already."""
    return any(env.get(v) for v in PROFILE_VARIABLES)


def use_profile(env: MutableMapping[str, str], heartbeat: bool = False) -> MutableMapping[str, str]:
    """``env`` (``os.environ`` or a child's environment) with the package's profile, unless it names one; the
    same mapping, changed in place."""
    if not has_profile(env):
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile_file(heartbeat))
    return env
