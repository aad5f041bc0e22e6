"""How robust the figures and the §6 verdicts are: the 3 × 4 table re-run under tiny initial perturbations.

Each seed k draws δ_k = 1e-12 rad × N(0, 1) (numpy default_rng(k)) and adds it to the plant's initial θ of every
run (``sim.simulate(initial_offset=δ_k)``); seed 0 is also run unperturbed as the reference. Chattering loops are
chaotic, so a 1e-12 rad change (1.6e-9 µm of travel) is enough to move their figures. Printed: per law × scenario
the median [min, max] over the runs of RMS e and max e (µm; the step's max after 0.2 s) and TV(u)/s, and per
claim how many runs gave each verdict (``claims.evaluate``).

    .venv/bin/python benchmarks/spread.py [--rate-hz 1000] [--seeds 5] [--time-scale 1]
        [--friction-estimate auto] [--reading consistent] [--sampling-aware] [--json out.json]

About 20 s at 1 kHz for 6 runs of the table; ≈ 6 min at 100 kHz with --time-scale 0.5.
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np
from _cases import SCENARIO_NAMES, SHORT, save_json  # also puts the repo root on sys.path

from ballscrew_ros.analysis.claims import evaluate
from ballscrew_ros.analysis.metrics import scenario_figures
from ballscrew_ros.control import CONTROLLERS, ControllerConfig
from ballscrew_ros.control.config import FRICTION_ESTIMATES, READINGS
from ballscrew_ros.loop.sim import SCENARIO_DURATIONS, SimulationDiverged, run
from ballscrew_ros.loop.trajectory import SCENARIOS

LAWS = tuple(CONTROLLERS)
FIGS = (("rms_error_um", "RMS e"), ("max", "max e"), ("chatter", "TV(u)/s"), ("reversal_decay_s", "rev.decay s"))


def table(rate_hz: float, overrides: dict, offset: float, time_scale: float) -> dict:
    """``table[law][scenario]`` = scenario_figures, or {"diverged": message}."""
    out: dict = {}
    for law in LAWS:
        cfg = ControllerConfig.for_controller(law, **overrides)
        out[law] = {}
        for s in SCENARIO_NAMES:
            ref = SCENARIOS[s]
            try:
                res = run(law, ref, SCENARIO_DURATIONS[s] * time_scale, rate_hz, cfg,
                          start_on_reference=ref.kind == "sine", initial_offset=offset)  # fmt: skip
            except SimulationDiverged as exc:
                out[law][s] = {"diverged": str(exc)}
                continue
            f = scenario_figures(res)
            f["max"] = f["settled_max_error_um"] if s == "step_1mm" else f["max_error_um"]
            out[law][s] = f
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rate-hz", type=float, default=1000.0)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--time-scale", type=float, default=1.0)
    p.add_argument("--reading", choices=READINGS, default="consistent")
    p.add_argument("--friction-estimate", choices=FRICTION_ESTIMATES, default="auto")
    p.add_argument("--sampling-aware", action="store_true")
    p.add_argument("--json", help="also write every run's table and verdicts to this file")
    args = p.parse_args(argv)
    overrides = {"reading": args.reading, "friction_estimate": args.friction_estimate,
                 "sampling_aware": args.sampling_aware}  # fmt: skip
    offsets = [0.0] + [1e-12 * float(np.random.default_rng(k).standard_normal()) for k in range(args.seeds)]
    t0 = time.perf_counter()
    runs = []
    for off in offsets:
        tab = table(args.rate_hz, overrides, off, args.time_scale)
        ok = all("diverged" not in f for rows in tab.values() for f in rows.values())
        verdicts = {v.key: v.verdict for v in evaluate(tab)} if ok else {}
        runs.append({"offset_rad": off, "table": tab, "verdicts": verdicts})
    print(f"rate {args.rate_hz:g} Hz, {overrides}, time scale {args.time_scale:g}; {len(offsets)} runs: "
          f"offsets {', '.join(f'{o:.2g}' for o in offsets)} rad")  # fmt: skip
    print("median [min, max] over the runs")
    print(f"{'law':4s} {'scenario':8s} " + " ".join(f"{h:>26s}" for _, h in FIGS))
    for law in LAWS:
        for s in SCENARIO_NAMES:
            cells = [r["table"][law][s] for r in runs]
            div = sum("diverged" in c for c in cells)
            row = []
            for key, _ in FIGS:
                vals = np.array([c[key] for c in cells if "diverged" not in c and key in c], dtype=float)
                vals = vals[np.isfinite(vals)]
                row.append(f"{np.median(vals):8.3g} [{vals.min():7.3g},{vals.max():7.3g}]" if len(vals) else "-")
            print(
                f"{law:4s} {SHORT[s]:8s} "
                + " ".join(f"{c:>26s}" for c in row)
                + (f"  diverged {div}" if div else "")
            )
    print("verdicts over the runs:")
    keys = list(runs[0]["verdicts"]) or sorted({k for r in runs for k in r["verdicts"]})
    for key in keys:
        counts = collections.Counter(r["verdicts"].get(key, "n/a") for r in runs)
        print(f"  {key:24s} " + ", ".join(f"{v} {n}" for v, n in sorted(counts.items())))
    print(f"wall {time.perf_counter() - t0:.0f} s")
    save_json(args.json, {"rate_hz": args.rate_hz, "overrides": overrides, "runs": runs})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
