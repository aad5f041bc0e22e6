"""How long a late joiner waits to be matched, and what a lockstep bringup costs, with and without the package's
Fast DDS profile (prints figures; both arms in one run, interleaved).

    .venv/bin/python benchmarks/discovery.py              # 5 rounds of each arm
    .venv/bin/python benchmarks/discovery.py --rounds 10 --no-bringup

*Late joiner*: a subscriber process (the older participant, as bringup's monitor or a test's node is) runs for
``--head-start`` s, then a publisher process starts; the figure is the time from the publisher's node to its first
matched subscriber, with discovery on this host only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). *Bringup*: the wall
time of ``python -m ballscrew_ros bringup --mode lockstep --duration 1``, as a user runs it. The arm ``default``
names a profile file with no settings (Fast DDS's defaults: announcements every 3 s, heartbeats every 3 s); the arm
``package`` leaves the variable unset, so every process takes :mod:`ballscrew_ros.wire.dds`'s profile itself.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ballscrew_ros.graph.domain import claim_domain  # noqa: E402
from ballscrew_ros.wire.dds import PROFILE_VARIABLES  # noqa: E402

PEER = textwrap.dedent(
    """
    import sys, time, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from ballscrew_ros.wire.dds import use_profile
    import os
    use_profile(os.environ)
    rclpy.init()
    node = rclpy.create_node("peer_" + sys.argv[1])
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    if sys.argv[1] == "pub":
        pub = node.create_publisher(String, "late_joiner", qos)
        t0 = time.monotonic()
        while pub.get_subscription_count() < 1 and time.monotonic() - t0 < 30:
            time.sleep(0.001)
        print(time.monotonic() - t0, flush=True)
    else:
        node.create_subscription(String, "late_joiner", lambda m: None, qos)
        print("up", flush=True)
        time.sleep(60)
    """
)

EMPTY_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="unused"><rtps/></participant>
</profiles>
"""
"""A profile that sets nothing for any participant or writer: Fast DDS's defaults."""


def environment(arm: str, domain: int, empty: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in PROFILE_VARIABLES}
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    if arm == "default":
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(empty)
    return env


def late_joiner(env: dict[str, str], head_start: float) -> float:
    """Seconds from the publisher's node to its first match with the older subscriber."""
    sub = subprocess.Popen([sys.executable, "-c", PEER, "sub"], stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert sub.stdout is not None
        while sub.stdout.readline().strip() != "up":  # (Fast DDS logs to stdout too)
            pass
        time.sleep(head_start)
        out = subprocess.run([sys.executable, "-c", PEER, "pub"], capture_output=True, text=True, env=env,
                             timeout=60, check=True)  # fmt: skip
        return float(out.stdout.strip().splitlines()[-1])
    finally:
        sub.kill()
        sub.wait()


def bringup(env: dict[str, str]) -> float:
    """Wall seconds of a 1 s lockstep bringup run (the process from start to exit)."""
    t0 = time.monotonic()
    argv = [sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration", "1"]
    subprocess.run(argv, capture_output=True, env=env, cwd=ROOT, timeout=120, check=True)
    return time.monotonic() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--head-start", type=float, default=2.0, help="s the subscriber runs before the publisher")
    ap.add_argument("--no-bringup", action="store_true", help="the late-joiner figure only")
    args = ap.parse_args()
    arms = ("default", "package")
    got: dict[tuple[str, str], list[float]] = {(a, f): [] for a in arms for f in ("match", "bringup")}
    load = os.getloadavg()[0]
    domain, lock = claim_domain()
    with tempfile.TemporaryDirectory() as tmp:
        empty = Path(tmp) / "empty.xml"
        empty.write_text(EMPTY_PROFILE)
        for _ in range(args.rounds):
            for arm in arms:
                env = environment(arm, domain, empty)
                got[arm, "match"].append(late_joiner(env, args.head_start))
                if not args.no_bringup:
                    got[arm, "bringup"].append(bringup(env))
    lock.close()
    print(f"load average before: {load:.2f}; {args.rounds} rounds, arms interleaved")
    for (arm, figure), values in got.items():
        if values:
            what = "late joiner matched after" if figure == "match" else "bringup --mode lockstep --duration 1"
            print(f"{arm:8s} {what:38s} min {min(values):6.3f} s  median {statistics.median(values):6.3f} s  "
                  f"max {max(values):6.3f} s")  # fmt: skip


if __name__ == "__main__":
    main()
