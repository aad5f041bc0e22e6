"""DDS domains and the environment of a graph's processes.

Every graph (or, with one group per bag, every part of it) gets a ROS_DOMAIN_ID of its own — an flock per id under
:data:`LOCK_DIR`, shared by the tests and concurrent runs on one machine, so no process discovers another run's
participants — with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and (unless the caller set a Fast DDS profile file)
the package's Fast DDS profile with its fast writer heartbeat (:mod:`ballscrew_ros.wire.dds`).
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

from ballscrew_ros.wire.dds import use_profile

ROOT = Path(__file__).resolve().parents[2]
LOCK_DIR = Path(tempfile.gettempdir()) / "ballscrew_ros_domains"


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


def graph_environment() -> dict[str, str]:
    """The environment of a recorded graph's processes: this one's, discovery on this host only, the package
    importable from :data:`ROOT`, and the package's Fast DDS profile with the fast writer heartbeat unless one is
    set."""
    env = {
        **os.environ,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    env.pop("ROS_LOCALHOST_ONLY", None)
    use_profile(env, heartbeat=True)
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


def hold_graph(domain: str) -> IO[str] | str:
    """The lock of "a graph runs on this host in ROS_DOMAIN_ID ``domain``" (a file under :data:`LOCK_DIR` with
    the holder's pid; keep it open while the graph runs), or who holds it (``pid P``): two bringups started at
    the same moment, before either's plant can be discovered, still find each other."""
    LOCK_DIR.mkdir(exist_ok=True)
    path = LOCK_DIR / f"graph_{domain}.lock"
    f = open(path, "a+")  # noqa: SIM115 - held for the run
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip() or "?"
        f.close()
        return f"pid {holder}"
    f.seek(0)
    f.truncate()
    f.write(str(os.getpid()))
    f.flush()
    return f
