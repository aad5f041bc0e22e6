"""Benchmark of the identification path a user runs: ``experiment friction --mode lockstep --axis A.yaml`` then
``identify`` on its bags, on a made-up axis (encoder 1 nm of travel), without and with a white torque disturbance
of 1 % of F_C in the plant (``--torque-noise``); prints the wall time of each and their sum against the issue's
3 min, and the estimates' errors and intervals.

    .venv/bin/python benchmarks/identification.py [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ballscrew_ros.physics.axis_file import AxisDescription, Encoder, dump_axis
from ballscrew_ros.physics.params import FrictionParams, MechanicalParams

L_P = 8.0e-4
AXIS = AxisDescription(
    MechanicalParams(J_rot=3.0e-4, m=40.0, l_p=L_P),
    FrictionParams(sigma0=5.0e4, sigma1=1.5 * math.sqrt(5.0e4), sigma2=0.6, Fc=4.0, Fs=5.5, vs=0.002),
    encoder=Encoder(2.0 * math.pi * L_P / 1e-9),
)


def timed(argv: list[str]) -> tuple[float, str]:
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "ballscrew_ros", *argv], capture_output=True, text=True)
    if run.returncode:
        raise SystemExit(f"{' '.join(argv[:2])} failed:\n{run.stdout}{run.stderr}")
    return time.perf_counter() - start, run.stdout


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="keep the bags here (default: a temporary folder)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        dump_axis(AXIS, folder / "a.yaml")
        for noise in (0.0, 0.01 * AXIS.friction.Fc):
            bags = folder / f"bags_{noise:g}"
            load = os.getloadavg()[0]
            t_exp, _ = timed(["experiment", "friction", "--out", str(bags), "--mode", "lockstep", "--axis",
                              str(folder / "a.yaml"), "--torque-noise", repr(noise)])  # fmt: skip
            t_id, out = timed(["identify", *(str(bags / p) for p in ("plateaus", "breakaway", "presliding")),
                               "--json"])  # fmt: skip
            info = json.loads(out)
            print(
                f"identification benchmark, torque disturbance {noise:g} N·m RMS, 2 cores, load {load:.2f} before"
            )
            print(f"  experiment friction --mode lockstep   {t_exp:6.1f} s")
            print(f"  identify (3 bags)                     {t_id:6.1f} s")
            print(f"  together                              {t_exp + t_id:6.1f} s  (target <= 180 s: "
                  f"{'met' if t_exp + t_id <= 180 else 'NOT met'})")  # fmt: skip
            unexplained = info["residuals"].get("sliding samples", {}).get("unexplained_torque_rms_N_m")
            if unexplained is not None:
                print(f"  unexplained torque (sliding samples)  {unexplained:.4g} N·m RMS")
            for name, e in info["estimates"].items():
                inside = e["ci95"][0] <= e["true"] <= e["ci95"][1]
                print(f"  {name:<7} {100 * (e['value'] / e['true'] - 1):+8.3f} %   {e['step']:<22} "
                      f"determined: {e['determined']!s:<5}  interval holds the truth: {inside}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
