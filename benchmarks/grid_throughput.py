"""Sweep throughput (runs per minute, 1 vs 2 worker processes, 126 runs) and the one-way delay at which each
controller loses stability, §6 gains and the sampling-aware variant, on 2 s of 5 sin t at 1 kHz.

Run: ``.venv/bin/python benchmarks/grid_throughput.py``. Stability as in :mod:`ballscrew_ros.studies.grid` (tail
max error of travel ≤ 50 µm, |e| < 1 mm throughout). Timings on a shared machine are noisy; compare the figures of
one run.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a plain checkout without installing the package

from ballscrew_ros.studies.grid import RunSpec, Sweep, grid, mismatch_draws, run_one, summarize  # noqa: E402

CONTROLLERS = ("smc", "csmc", "fsmc")
DELAYS_MS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0)


def main() -> None:
    run_one(RunSpec("fsmc", duration=0.01))  # compile / load numba kernels outside the timings
    # 126 runs: enough that the workers' start-up (numba cache load, ~1 s each) is a small part of the time
    specs = grid(CONTROLLERS, [d * 1e-3 for d in DELAYS_MS], [0.0, 0.05], mismatch_draws(3, seed=1))
    rates = {}
    for workers in (1, 2):
        sweep = Sweep(workers=workers)
        rows = sweep.run(specs)
        rates[workers] = 60.0 * len(rows) / sweep.elapsed_s
        wall = sweep.elapsed_s
        print(f"{len(rows)} runs of 2 s on {workers} worker(s): {wall:5.1f} s, {rates[workers]:5.0f} runs/min")
    print(f"speed-up of 2 workers: {rates[2] / rates[1]:.2f}x")
    for label, overrides in (("§6 gains", ()), ("sampling-aware", (("sampling_aware", True),))):
        rows = Sweep(workers=2).run(grid(CONTROLLERS, [d * 1e-3 for d in DELAYS_MS], [0.0], overrides=overrides))
        for c, s in summarize(rows).items():
            first = s["first_unstable_delay_ms"]
            errs = " ".join(f"{cell['max_error_um']['max']:6.1f}" for cell in s["cells"].values())
            where = "stable up to 5 ms" if first is None else f"unstable from {first:g} ms"
            print(f"{label:>14} {c:5s} {where:<22} max error um at {'/'.join(map(str, DELAYS_MS))} ms: {errs}")


if __name__ == "__main__":
    main()
