"""The §6 SMC and its sampling-aware variant on the 1 mm step at 1 kHz, offline, with a dead time d inside each
period (the command of sample k applied from t_k + d, the previous one held before): the settled error band the
realtime tests allow for (prints figures).

    .venv/bin/python benchmarks/dead_time.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ballscrew_ros.control import ControllerConfig, make_controller
from ballscrew_ros.loop.trajectory import Step
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.params import MECHANICS

T, DURATION, SETTLED = 1e-3, 1.5, 0.5  # s
DEAD_TIMES_MS = (0.0, 0.1, 0.25, 0.5, 0.8)


def settled_band(sampling_aware: bool, dead: float) -> float:
    """max |e| (m of travel) over [SETTLED, DURATION] with dead time ``dead`` (s) in every period."""
    law = make_controller("smc", ControllerConfig.for_controller("smc", sampling_aware=sampling_aware))
    ref, plant, held, errors = Step(amplitude_mm=1.0), BallScrewPlant(), 0.0, []
    for k in range(round(DURATION / T)):
        theta, omega, _ = plant.state
        r = ref.sample(k * T)
        errors.append((theta - r.theta) * MECHANICS.l_p)
        u = law.compute(k * T, theta, omega, r).torque
        if dead > 0.0:
            plant.step(held, dead)
        plant.step(u, T - dead)
        held = u
    return float(np.abs(errors[round(SETTLED / T) :]).max())


def main() -> int:
    print("SMC on the 1 mm step at 1 kHz, offline; settled max |e| (µm) over [0.5, 1.5] s by dead time")
    print("dead time (ms)   " + "  ".join(f"{d:6.2f}" for d in DEAD_TIMES_MS))
    for sa in (False, True):
        row = [settled_band(sa, d * 1e-3) * 1e6 for d in DEAD_TIMES_MS]
        print(f"{'sampling-aware' if sa else '§6 (default)':<16} " + "  ".join(f"{v:6.3f}" for v in row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
