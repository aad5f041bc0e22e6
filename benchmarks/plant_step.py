"""Benchmark of the plant integrator: µs per 1 ms plant step at ≤ 1 nm accuracy, against scipy LSODA / Radau.

For every replay fixture of ``test/data`` (1 kHz zero-order-hold torques + LSODA ground truth) it prints the
worst travel error, median and p99 wall time of ``BallScrewPlant.step`` (one 1 ms hold, Python call included),
accepted substeps per ms, and the speed-up over scipy LSODA (whole replay) and Radau (first 20 ms) at
rtol 1e-10, atol 1e-13. Then the start-up cost: import + first step with a cold numba cache (compile) and with
the cache warm, each in a fresh interpreter.

    .venv/bin/python benchmarks/plant_step.py [--tol 1e-11] [--radau-ms 20] [--skip-startup]

``--backlash-um B`` instead times the two-mass axis with a deadband of B µm (``physics/backlash.py``, default
coupling otherwise) against today's plant on the same torques, per fixture: median µs per 1 ms step of each, the
ratio, substeps and contact events per ms, and (``--truth``) the worst table-travel error against scipy LSODA
with the same contact events (slow: up to a minute per fixture).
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
    ap.add_argument("--backlash-um", type=float, default=None, help="time the two-mass axis with this deadband")
    ap.add_argument("--truth", action="store_true", help="with --backlash-um: error against LSODA too")
    args = ap.parse_args(argv)
    if args.backlash_um is not None:
        return two_mass(args.backlash_um * 1e-6, args.tol, args.truth)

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


def two_mass(backlash: float, tol: float, truth: bool) -> int:
    """Median µs per 1 ms step of the two-mass axis and of today's plant on every replay fixture (best of 3)."""
    from ballscrew_ros.physics import twomass
    from ballscrew_ros.physics.backlash import TwoMassPlant
    from ballscrew_ros.physics.ground_truth import replay_two_mass
    from ballscrew_ros.physics.params import BacklashParams

    coupling = BacklashParams(backlash=backlash)
    TwoMassPlant(coupling).step(1.0)
    print(f"two-mass axis, {coupling}, tol {tol:g} rad, numba cache={integrator.CACHE}")
    head = f"{'replay':18s} {'ms':>4s} {'rigid µs':>8s} {'2-mass µs':>9s} {'ratio':>5s} {'steps/ms':>8s} "
    head += f"{'contacts/ms':>11s}"
    print(head + (f" {'max|Δx_t| nm':>12s}" if truth else ""))
    ratios = []
    for path in sorted(DATA.glob("replay_*.npz")):
        with np.load(path) as d:
            torques, y0 = d["torques"], d["y0"]
        rigid = min(float(np.median(time_plant(torques, y0, tol)[1])) for _ in range(3))
        runs = [_time_two_mass(TwoMassPlant(coupling, state=tuple(y0), tol=tol), torques) for _ in range(3)]
        states, plant = runs[0][1], runs[0][2]
        med = min(r[0] for r in runs)
        ratios.append(med / rigid)
        n, st = len(torques), plant.stats
        line = (
            f"{path.stem.removeprefix('replay_'):18s} {n:4d} {rigid:8.1f} {med:9.1f} {med / rigid:5.2f} "
            f"{st[integrator.ACCEPTED] / n:8.1f} {st[twomass.CONTACTS] / n:11.2f}"
        )
        if truth:
            x0 = MECHANICS.l_p * y0[0] - states[0, 3]
            ref, _ = replay_two_mass(torques, coupling, y0=(*y0, MECHANICS.l_p * y0[0] - x0, states[0, 4]))
            ref_x = MECHANICS.l_p * ref[:, 0] - ref[:, 3]
            line += f" {np.max(np.abs(states[:, 3] - ref_x)) * 1e9:12.4f}"
        print(line)
    print(f"ratio to today's plant: median {np.median(ratios):.2f}, worst {max(ratios):.2f}")
    return 0


def _time_two_mass(plant, torques: np.ndarray) -> tuple[float, np.ndarray, object]:
    """(median µs per step, rows (θ, ω, z, x_t, ẋ_t) at the sample instants, plant) of one replay."""
    rows = [(*plant.state, *plant.table)]
    times = np.empty(len(torques))
    clock = time.perf_counter_ns
    for k, u in enumerate(torques.tolist()):
        t0 = clock()
        plant.step(u)
        times[k] = clock() - t0
        rows.append((*plant.state, *plant.table))
    return float(np.median(times)) * 1e-3, np.array(rows), plant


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
