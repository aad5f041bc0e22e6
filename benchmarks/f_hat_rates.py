"""`none` vs `feedforward` friction estimate per law across control rates: where ``friction_estimate="auto"``
switches SMC (doc/control_design.md, "Which f̂ per law and rate").

For each rate and law it prints the step's max |e| after 0.2 s and the three sines' RMS e (µm) and their geometric
mean, for f̂ = none and f̂ = feedforward (other settings default; sines start on the reference; run lengths of
sim.SCENARIO_DURATIONS × --time-scale), and which f̂ ``auto`` picks at that rate.

    .venv/bin/python benchmarks/f_hat_rates.py [--laws smc] [--rates 500 1000 2000 5000] [--time-scale 0.5]

≈ 1–2 min for the defaults on a shared machine (the cost grows with the rate).
"""

from __future__ import annotations

import argparse
import math
import time

from _cases import SCENARIO_NAMES, case  # also puts the repo root on sys.path

from ballscrew_ros.control import ControllerConfig


def gmean(values: list[float]) -> float:
    return math.exp(sum(math.log(max(v, 1e-12)) for v in values) / len(values))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--laws", nargs="+", default=["smc"], choices=("smc", "csmc", "fsmc"))
    p.add_argument("--rates", type=float, nargs="+", default=[500.0, 800.0, 1000.0, 1500.0, 2000.0, 5000.0])
    p.add_argument("--time-scale", type=float, default=0.5)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    print(f"time scale {args.time_scale:g}; per f̂: step max e (after 0.2 s), 0.01 sin t, 5 sin t, sin 2πt RMS e, "
          "gmean (µm)")  # fmt: skip
    for rate in args.rates:
        for law in args.laws:
            cells = []
            for est in ("none", "feedforward"):
                cfg = ControllerConfig.for_controller(law, friction_estimate=est, dt=1.0 / rate)
                figs = {s: case(law, s, rate, cfg, args.time_scale) for s in SCENARIO_NAMES}
                if not all(f["stable"] for f in figs.values()):
                    cells.append(f"{est}: diverged")
                    continue
                e = [figs[s]["max_um"] if s == "step_1mm" else figs[s]["rms_um"] for s in SCENARIO_NAMES]
                cells.append(f"{est}: " + " ".join(f"{x:.3g}" for x in e) + f" gmean {gmean(e):.3g}")
            auto = ControllerConfig(dt=1.0 / rate).friction_estimate_for(law)
            print(f"{rate:7g} Hz {law:4s} " + " | ".join(cells) + f" | auto: {auto}", flush=True)
    print(f"wall {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
