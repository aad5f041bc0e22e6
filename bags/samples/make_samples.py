"""Regenerate the committed sample bags: the real ROS graph (plant, controller, reference) in lockstep, recorded.

    .venv/bin/python bags/samples/make_samples.py [--duration 2] [--out bags/samples]

One bag per controller (smc, csmc, fsmc) for the chapter's 1 mm step, ``--duration`` s of simulated time at
1 kHz, zstd chunks: ``bags/samples/step_1mm_<controller>/``. Each run is ``bringup --mode lockstep --record``
in its own DDS domain: the recorder is part of the graph, so the start gates wait for it (the plant starts only
once the recorder's readers are matched, the controller only once its ``controller_state`` has the recorder as a
listener) and every topic is recorded from k = 0. A recorder started on its own beside ``bringup`` is outside
those gates: the controller then checks its ``controller_state`` listeners before the recorder has matched and
serializes nothing for up to one 20 Hz re-check, which is how earlier samples lost their first 30-48 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from ballscrew_ros.bag.load import custom_data  # noqa: E402
from ballscrew_ros.bag.writer import RECORDER_STATS_KEY  # noqa: E402
from ballscrew_ros.graph.domain import claim_domain  # noqa: E402


def record(controller: str, duration: float, out: Path) -> None:
    domain, lock = claim_domain()
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    bringup = ["bringup", "--mode", "lockstep", "--controller", controller, "--reference", "step",
               "--amplitude-mm", "1", "--duration", str(duration), "--record", str(out)]  # fmt: skip
    try:
        subprocess.run([sys.executable, "-m", "ballscrew_ros", *bringup], env=env, cwd=ROOT, check=True)
    finally:
        lock.close()
    stats = json.loads(custom_data(out)[RECORDER_STATS_KEY])
    late = {t: s["first_stamp_ns"] for t, s in stats["topics"].items() if s.get("first_stamp_ns")}
    if stats["missing"] or late:
        raise SystemExit(f"{out}: {stats['missing']} samples missing, topics starting late: {late}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--out", type=Path, default=ROOT / "bags" / "samples")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for controller in ("smc", "csmc", "fsmc"):
        bag = args.out / f"step_1mm_{controller}"
        if bag.exists():
            print(f"{bag} exists, skipped (delete it to regenerate)")
            continue
        record(controller, args.duration, bag)
        size = sum(f.stat().st_size for f in bag.iterdir())
        print(f"{bag}: {size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
