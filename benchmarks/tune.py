"""Tuning throughput: the wall time of 100 FSMC trials on the chapter's four scenarios (16 s simulated each at
1 kHz), 2 local worker processes, batches of 2, and the per-trial cost (one process, after the kernels load).

Run: ``.venv/bin/python benchmarks/tune.py [--trials N] [--workers W]``. Timings on a shared machine are noisy; the
load average is printed with them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a plain checkout without installing the package

from ballscrew_ros.studies import tune  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    problem = tune.Problem("fsmc", tune.search_space("fsmc"))
    t0 = time.perf_counter()
    problem.prepare()  # the chapter's gains, in this process (compiles / loads the kernels)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    tune.evaluate(problem.spec(problem.chapter_params()))
    per_trial = time.perf_counter() - t0
    with tune.Runner(workers=args.workers) as runner:
        study = tune.open_study(problem, 0)
        t0 = time.perf_counter()
        rows = tune.optimise(problem, study, args.trials, runner, batch=2)
        wall = time.perf_counter() - t0
    best = tune.best_trials(study, 1)[0]
    load = os.getloadavg()
    print(f"first evaluation (kernels load) {first:.2f} s; one trial (4 scenarios, 16 s sim) {per_trial:.3f} s")
    per = wall / len(rows) * 1e3
    print(f"{len(rows)} FSMC trials on {args.workers} workers: {wall:.1f} s ({per:.0f} ms/trial wall)")
    print(f"best {problem.objective} {best.value:.4g} trial {best.number}, feasible {tune.feasible(best)}")
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
