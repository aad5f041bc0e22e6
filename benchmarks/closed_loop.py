"""The offline closed loop's cost over its own physics, per law at 1 kHz and 100 kHz; fuzzy µs/call vs
scikit-fuzzy.

For each law: µs per step of the compiled closed loop (``loop.sim.simulate``, reference → reading → law → plant →
recording), of the same plant kernel fed the torque sequence that run recorded, open loop
(``physics.integrator.replay``), and of the Python loop (``simulate(..., compiled=False)``) for context. The
overhead is (closed loop − replay) / replay: what the loop costs beyond the physics it integrates. Best of
``--repeat`` runs each, interleaved.

Run: ``.venv/bin/python benchmarks/closed_loop.py [--repeat 3]``. Compare the figures of one run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a plain checkout without installing the package

from ballscrew_ros.control import ControllerConfig, make_controller  # noqa: E402
from ballscrew_ros.control.config import DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF  # noqa: E402
from ballscrew_ros.control.fuzzy import FuzzyInference  # noqa: E402
from ballscrew_ros.loop.sim import initial_state, simulate  # noqa: E402
from ballscrew_ros.loop.trajectory import SCENARIOS  # noqa: E402
from ballscrew_ros.physics import integrator  # noqa: E402
from ballscrew_ros.physics.axis import BallScrewPlant  # noqa: E402

CASES = ((1000.0, 10.0), (100_000.0, 2.0))  # (rate, simulated seconds) of 5 sin t, started on the reference


def _closed(name: str, rate: float, duration: float, compiled: bool = True):
    law = make_controller(name, ControllerConfig.for_controller(name, dt=1.0 / rate))
    t0 = time.perf_counter()
    run = simulate(law, SCENARIOS["sine_5mm"], duration, rate, start_on_reference=True, compiled=compiled)
    return time.perf_counter() - t0, run


def _replay(torques: np.ndarray, rate: float) -> float:
    plant = BallScrewPlant()
    s0 = initial_state(SCENARIOS["sine_5mm"])
    y0 = np.array([s0.theta, s0.omega, s0.z])
    t0 = time.perf_counter()
    integrator.replay(torques, 1.0 / rate, y0, plant.coefficients[0], plant.tol, integrator.DEFAULT_V_WEIGHT,
                      integrator.H_JUMP_FACTOR)  # fmt: skip
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each figure; the best is printed (default 3)")
    args = ap.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for name in ("smc", "csmc", "fsmc"):  # compile every kernel outside the timings
        _closed(name, 1000.0, 0.01)
        _replay(np.zeros(10), 1000.0)
    print(f"law   rate     closed loop  plant replay  overhead  Python loop  (µs/step, best of {args.repeat})")
    worst = 0.0
    for rate, duration in CASES:
        n = round(rate * duration)
        for name in ("smc", "csmc", "fsmc"):
            closed, replay = [], []
            for _ in range(args.repeat):
                wall, run = _closed(name, rate, duration)
                closed.append(wall)
                replay.append(_replay(run.torque, rate))
            short = min(duration, 0.5)  # the Python loop, on a shorter run
            p = _closed(name, rate, short, compiled=False)[0] / round(rate * short) * 1e6
            c, r = min(closed) / n * 1e6, min(replay) / n * 1e6
            worst = max(worst, c / r - 1.0)
            print(f"{name:5s} {rate / 1000:5g} kHz  {c:8.2f}     {r:8.2f}     {100 * (c / r - 1):6.1f} %  {p:9.2f}"
                  f"   ({duration:g} s: {duration / min(closed):.1f}x real time)")  # fmt: skip
    print(f"worst overhead of the loop over its physics: {100 * worst:.1f} %")
    f = FuzzyInference(DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF, 1.0, 1.0, 1.0)
    m = 20000
    t0 = time.perf_counter()
    for k in range(m):
        f.normalized(0.37 - k * 1e-5, -0.21)
    ours = (time.perf_counter() - t0) / m * 1e6
    sys.path.insert(0, str(ROOT / "test"))
    from test_fuzzy import skfuzzy_system

    warnings.simplefilter("ignore", DeprecationWarning)
    fuzzy = skfuzzy_system(DEFAULT_INPUT_MF, DEFAULT_OUTPUT_MF)
    k_max = 100
    t0 = time.perf_counter()
    for k in range(k_max):
        fuzzy.input["s"], fuzzy.input["s_c"] = 0.37 - k * 1e-3, -0.21
        fuzzy.compute()
    theirs = (time.perf_counter() - t0) / k_max * 1e6
    print(f"fuzzy K_f: exact Mamdani {ours:.2f} us/call, scikit-fuzzy (4001-pt universe) {theirs:.0f} us/call, "
          f"ratio {theirs / ours:.0f}x")  # fmt: skip


if __name__ == "__main__":
    main()
