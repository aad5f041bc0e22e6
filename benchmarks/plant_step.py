"""Benchmark of the plant integrator: µs per 1 ms plant step at ≤ 1 nm accuracy, against scipy LSODA / Radau.

For every replay fixture of ``test/data`` (1 kHz zero-order-hold torques + LSODA ground truth) it prints the
worst travel error, median and p99 wall time of ``BallScrewPlant.step`` (one 1 ms hold, Python call included),
accepted substeps per ms, and the speed-up over scipy LSODA (whole replay) and Radau (first 20 ms) at
rtol 1e-10, atol 1e-13. Then the start-up cost: import + first step with a cold numba cache (compile) and with
the cache warm, each in a fresh interpreter.

    .venv/bin/python benchmarks/plant_step.py [--tol 1e-11] [--radau-ms 20] [--skip-startup]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a plain checkout without installing the package

from ballscrew_ros.physics import integrator  # noqa: E402
from ballscrew_ros.physics.axis import BallScrewPlant  # noqa: E402
from ballscrew_ros.physics.ground_truth import replay as scipy_replay  # noqa: E402
from ballscrew_ros.physics.params import MECHANICS  # noqa: E402

DATA = ROOT / "test" / "data"


def time_plant(torques: np.ndarray, y0: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, BallScrewPlant]:
    plant = BallScrewPlant(state=tuple(y0), tol=tol)
    states = np.empty((len(torques) + 1, 3))
    states[0] = y0
    times = np.empty(len(torques))
    clock = time.perf_counter_ns
    for k, u in enumerate(torques.tolist()):
        t0 = clock()
        states[k + 1] = plant.step(u)
        times[k] = clock() - t0
    return states, times * 1e-3, plant


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tol", type=float, default=integrator.DEFAULT_TOL, help="integrator tolerance on θ (rad)")
    ap.add_argument("--radau-ms", type=int, default=20, help="length of the Radau comparison (samples)")
    ap.add_argument("--skip-startup", action="store_true")
    args = ap.parse_args(argv)

    BallScrewPlant().step(1.0)  # compile / load outside the timings
    print(f"plant integrator: Radau IIA-5 + v=0 events, tol {args.tol:g} rad, numba cache={integrator.CACHE}")
    head = (
        f"{'replay':18s} {'ms':>4s} {'max|Δx| nm':>10s} {'median µs':>9s} {'p99 µs':>7s} {'steps/ms':>8s} "
        f"{'events/ms':>9s} {'LSODA µs':>9s} {'×LSODA':>7s} {'Radau µs':>9s} {'×Radau':>7s}"
    )
    print(head)
    print("-" * len(head))
    all_times, worst = [], 0.0
    for path in sorted(DATA.glob("replay_*.npz")):
        with np.load(path) as d:
            torques, y0, truth = d["torques"], d["y0"], d["states"]
        n = len(torques)
        states, times, plant = time_plant(torques, y0, args.tol)
        err = float(np.max(np.abs(states[:, 0] - truth[:, 0])) * MECHANICS.l_p * 1e9)
        worst = max(worst, err)
        all_times.append(times)
        t0 = time.perf_counter()
        scipy_replay(torques, 1e-3, tuple(y0), method="LSODA")
        lsoda = (time.perf_counter() - t0) / n * 1e6
        m = min(args.radau_ms, n)
        t0 = time.perf_counter()
        scipy_replay(torques[:m], 1e-3, tuple(y0), method="Radau")
        radau = (time.perf_counter() - t0) / m * 1e6
        med, p99 = float(np.median(times)), float(np.percentile(times, 99))
        st = plant.stats
        print(
            f"{path.stem.removeprefix('replay_'):18s} {n:4d} {err:10.4f} {med:9.1f} {p99:7.1f} "
            f"{st[integrator.ACCEPTED] / n:8.1f} {st[integrator.EVENTS] / n:9.2f} {lsoda:9.0f} {lsoda / med:7.0f} "
            f"{radau:9.0f} {radau / med:7.0f}"
        )
    t = np.concatenate(all_times)
    print(f"{'all':18s} {len(t):4d} {worst:10.4f} {np.median(t):9.1f} {np.percentile(t, 99):7.1f}")

    if not args.skip_startup:
        print(f"start-up (fresh interpreter, import + first step): cold {_startup_pair()}")
    return 0


def _startup_pair() -> str:
    """Import + first step in fresh interpreters on a read-only copy of the package: cold, then cached."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "src"
        src.mkdir()
        subprocess.run(["cp", "-r", str(ROOT / "ballscrew_ros"), str(src)], check=True)
        for cache in src.rglob("__pycache__"):
            subprocess.run(["rm", "-rf", str(cache)], check=True)
        subprocess.run(["chmod", "-R", "a-w", str(src)], check=True)  # read-only package: numba falls back
        cache_dir = Path(tmp) / "numba_cache"
        code = (
            "import time; t0 = time.perf_counter(); from ballscrew_ros.physics.axis import BallScrewPlant; "
            "BallScrewPlant().step(1.0); print(time.perf_counter() - t0)"
        )
        env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), "PYTHONPATH": str(src)}
        runs = []
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            runs.append(float(out.stdout.strip().splitlines()[-1]))
        subprocess.run(["chmod", "-R", "u+w", str(src)], check=True)
        n_files = sum(1 for _ in cache_dir.rglob("*.nbi")) if cache_dir.exists() else 0
        return f"{runs[0]:.2f} s (compile), cached {runs[1]:.2f} s ({n_files} cached kernels, read-only package)"


if __name__ == "__main__":
    sys.exit(main())
