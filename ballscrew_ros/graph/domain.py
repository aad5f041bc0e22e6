"""DDS domains and the environment of a graph's processes.

Every graph (or, with one group per bag, every part of it) gets a ROS_DOMAIN_ID of its own — an flock per id under
:data:`LOCK_DIR`, shared by the tests and concurrent runs on one machine, so no process discovers another run's
participants — with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and (unless the caller set a Fast DDS profile file)
a profile with a :data:`HEARTBEAT_PERIOD` of 0.1 s for every writer.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

ROOT = Path(__file__).resolve().parents[2]
LOCK_DIR = Path(tempfile.gettempdir()) / "ballscrew_ros_domains"

HEARTBEAT_PERIOD = 0.1
"""Fast DDS writer heartbeat period (s) of a recorded graph's processes (the library's default is 3 s). A
reliable reader acknowledges only in answer to a heartbeat, so the plant's wait for the acknowledgement of its
last state took up to one period (its 2 s timeout ran out at every graph's end), and a lost sample is resent only
after one."""

_FASTDDS_PROFILE = f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ballscrew_ros_graph_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{round(HEARTBEAT_PERIOD * 1e9)}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""
_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def claim_domain() -> tuple[int, IO[str]]:
    """A ROS_DOMAIN_ID in 1..200 no other run or test holds (flock per id), the least recently claimed first: the
    participants of a run that was killed linger in discovery for their lease (20 s), so a domain is not reused
    while another is fresh. Keep the file open while in use."""
    LOCK_DIR.mkdir(exist_ok=True)
    ids = list(range(1, 201))
    random.shuffle(ids)  # concurrent callers start apart

    def claimed(domain: int) -> float:
        with contextlib.suppress(OSError):
            return (LOCK_DIR / f"{domain}.lock").stat().st_mtime
        return 0.0

    for domain in sorted(ids, key=claimed):
        f = open(LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held for the run; opening marks it claimed
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        return domain, f
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..200")


def graph_environment(logs: Path) -> dict[str, str]:
    """The environment of a recorded graph's processes: this one's, discovery on this host only, the package
    importable from :data:`ROOT`, and the heartbeat profile (written into ``logs``) unless one is set."""
    env = {
        **os.environ,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    env.pop("ROS_LOCALHOST_ONLY", None)
    if not any(env.get(v) for v in _PROFILE_VARIABLES):
        profile = logs / "fastdds_profile.xml"
        profile.write_text(_FASTDDS_PROFILE, encoding="utf8")
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    return env


@contextlib.contextmanager
def domains(groups: Iterable[str], base: dict[str, str]) -> Iterator[dict[str, dict[str, str]]]:
    """``base`` with a ROS_DOMAIN_ID of its own for each group, held for the block."""
    locks: list[IO[str]] = []
    try:
        envs = {}
        for group in dict.fromkeys(groups):
            domain, lock = claim_domain()
            locks.append(lock)
            envs[group] = {**base, "ROS_DOMAIN_ID": str(domain)}
        yield envs
    finally:
        for lock in locks:
            lock.close()
