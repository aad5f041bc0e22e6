"""Real-time factor of a 10 s closed loop at 1 kHz per controller, and fuzzy µs/call vs scikit-fuzzy.

Run: ``.venv/bin/python benchmarks/closed_loop.py``. Goal ≥ 10× real time (stretch 50×). Timings on a shared
machine are noisy; compare the figures of one run.
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a plain checkout without installing the package

from ballscrew_ros.control.config import DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF  # noqa: E402
from ballscrew_ros.control.fuzzy import FuzzyInference  # noqa: E402
from ballscrew_ros.loop.sim import run  # noqa: E402
from ballscrew_ros.loop.trajectory import SCENARIOS  # noqa: E402


def main() -> None:
    run("fsmc", SCENARIOS["sine_5mm"], 0.01)  # compile numba kernels outside the timings
    for name in ("smc", "csmc", "fsmc"):
        t0 = time.perf_counter()
        run(name, SCENARIOS["sine_5mm"], 10.0, 1000.0, start_on_reference=True)
        wall = time.perf_counter() - t0
        print(f"{name:5s} 10 s of 5 sin t at 1 kHz: {wall:6.3f} s wall, real-time factor {10.0 / wall:6.1f}x")
    f = FuzzyInference(DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF, 1.0, 1.0, 1.0)
    n = 20000
    t0 = time.perf_counter()
    for k in range(n):
        f.normalized(0.37 - k * 1e-5, -0.21)
    ours = (time.perf_counter() - t0) / n * 1e6
    sys.path.insert(0, str(ROOT / "test"))
    from test_fuzzy import skfuzzy_system

    warnings.simplefilter("ignore", DeprecationWarning)
    sim = skfuzzy_system(DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF)
    m = 100
    t0 = time.perf_counter()
    for k in range(m):
        sim.input["s"], sim.input["s_c"] = 0.37 - k * 1e-3, -0.21
        sim.compute()
    theirs = (time.perf_counter() - t0) / m * 1e6
    print(f"fuzzy K_f: exact Mamdani {ours:.2f} us/call, scikit-fuzzy (4001-pt universe) {theirs:.0f} us/call, "
          f"ratio {theirs / ours:.0f}x")  # fmt: skip


if __name__ == "__main__":
    main()
