"""Regenerate the committed sample bags: the real ROS graph (plant, controller, reference) in lockstep, recorded.

    .venv/bin/python bags/samples/make_samples.py [--duration 2] [--out bags/samples]

One bag per controller (smc, csmc, fsmc) for the chapter's 1 mm step, ``--duration`` s of simulated time at
1 kHz, zstd chunks: ``bags/samples/step_1mm_<controller>/``. Each run: the recorder starts first (its own DDS
domain), then ``bringup --mode lockstep``; the recorder is stopped with SIGINT once bringup has finished.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def record(controller: str, duration: float, out: Path) -> None:
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(random.randint(201, 230)),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    cmd = [sys.executable, "-m", "ballscrew_ros"]
    rec = subprocess.Popen([*cmd, "recorder", "-o", str(out)], env=env, cwd=ROOT)
    time.sleep(2.0)
    bringup = [
        "bringup",
        "--mode",
        "lockstep",
        "--controller",
        controller,
        "--reference",
        "step",
        "--amplitude-mm",
        "1",
    ]
    subprocess.run([*cmd, *bringup, "--duration", str(duration)], env=env, cwd=ROOT, check=True)
    rec.send_signal(signal.SIGINT)
    if rec.wait(60) != 0:
        raise SystemExit(f"recorder failed for {controller}")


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
