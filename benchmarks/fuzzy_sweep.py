"""Sweep of the FSMC scaling factors (eq 17): input scale S (s and s_c divided by S, rad/s) × output scale O (N·m).

Figs 8-10 of the chapter (MFs and scaling factors) are lost; the default S = 2 rad/s, O = 10 N·m was chosen by
a 2 s sweep. This one is seeded and full length: every (S, O) of the grid runs the 4 scenarios (lengths of
sim.SCENARIO_DURATIONS × --time-scale; sines start on the reference), once unperturbed and once per seed k with
the plant's θ(0) moved by 1e-12 rad × N(0, 1) drawn from numpy default_rng(k), k = 0..seeds−1; default reading
otherwise. Printed per setting: per scenario the median over the runs of RMS e / max e (µm; the step's max after
0.2 s); the geometric mean of (step max e, three sine RMS e), median [min, max] over the runs; the geometric mean
of TV(u)/s; the step's steady-state |e| (µm) and torque at rest (N·m); the worst reversal decay (s). "div k/n":
k of the n runs diverged.

    .venv/bin/python benchmarks/fuzzy_sweep.py [--rate-hz 1000] [--seeds 2] [--time-scale 1]
        [--s-scales 0.5 1 2 4 8] [--out-scales 5 10 20 40] [--friction-estimate none] [--json out.json]

≈ 1 min at 1 kHz with the defaults; at 100 kHz use --seeds 0 --time-scale 0.5 (≈ 10 min).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from _cases import SCENARIO_NAMES, SHORT, case, save_json  # also puts the repo root on sys.path

from ballscrew_ros.control import ControllerConfig


def gmean(values: list[float]) -> float:
    return math.exp(sum(math.log(max(v, 1e-12)) for v in values) / len(values))


def score(figs: dict) -> float:
    """gmean of the step's max |e| after 0.2 s and the sines' RMS e (µm); inf if any run diverged."""
    if not all(f["stable"] for f in figs.values()):
        return math.inf
    return gmean([f["max_um"] if s == "step_1mm" else f["rms_um"] for s, f in figs.items()])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rate-hz", type=float, default=1000.0)
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--time-scale", type=float, default=1.0)
    p.add_argument("--s-scales", type=float, nargs="+", default=[0.5, 1.0, 2.0, 4.0, 8.0])
    p.add_argument("--out-scales", type=float, nargs="+", default=[5.0, 10.0, 20.0, 40.0])
    p.add_argument("--friction-estimate", choices=("none", "feedforward"), help="f̂ (default: the config's)")
    p.add_argument("--json", help="also write all figures to this file")
    args = p.parse_args(argv)
    extra = {"friction_estimate": args.friction_estimate} if args.friction_estimate else {}
    offsets = [0.0] + [1e-12 * float(np.random.default_rng(k).standard_normal()) for k in range(args.seeds)]
    t0 = time.perf_counter()
    f_hat = args.friction_estimate or "default"
    print(f"FSMC scaling sweep at {args.rate_hz:g} Hz, f̂ {f_hat}, time scale {args.time_scale:g}, offsets "
          f"{', '.join(f'{o:.2g}' for o in offsets)} rad; cells: median RMS/max e µm")  # fmt: skip
    head = " ".join(f"{SHORT[s]:>12s}" for s in SCENARIO_NAMES)
    print(f"{'S':>5s} {'O':>5s} {head} {'gmean e [min,max]':>24s} {'gmean TV':>9s} {'ss|e|':>7s} "
          f"{'u rest':>7s} {'decay':>6s}")  # fmt: skip
    rows = []
    for S in args.s_scales:
        for O in args.out_scales:
            cfg = ControllerConfig.for_controller(
                "fsmc", fuzzy_s_scale=S, fuzzy_sc_scale=S, fuzzy_out_scale=O, **extra
            )
            runs = [{s: case("fsmc", s, args.rate_hz, cfg, args.time_scale, off) for s in SCENARIO_NAMES}
                    for off in offsets]  # fmt: skip
            scores = [score(r) for r in runs]
            cells = []
            for s in SCENARIO_NAMES:
                ok = [r[s] for r in runs if r[s]["stable"]]
                if len(ok) < len(runs):
                    cells.append(f"div {len(runs) - len(ok)}/{len(runs)}")
                else:
                    cells.append(
                        f"{np.median([f['rms_um'] for f in ok]):.3g}/{np.median([f['max_um'] for f in ok]):.3g}"
                    )
            stable = all(math.isfinite(x) for x in scores)
            if stable:
                tv = float(np.median([gmean([f["chatter"] for f in r.values()]) for r in runs]))
                ss = float(np.median([r["step_1mm"]["ss_um"] for r in runs]))
                rest = float(np.median([r["step_1mm"]["rest_torque"] for r in runs]))
                decay = max(f["decay_s"] for r in runs for s, f in r.items() if s != "step_1mm")
                tail = (f"{np.median(scores):8.3g} [{min(scores):6.3g},{max(scores):6.3g}] {tv:9.3g} {ss:7.3g} "
                        f"{rest:7.3g} {decay:6.3g}")  # fmt: skip
            else:
                tail = f"{'diverged':>24s}"
            print(f"{S:5g} {O:5g} " + " ".join(f"{c:>12s}" for c in cells) + " " + tail, flush=True)
            rows.append({"s_scale": S, "out_scale": O, "scores": scores, "runs": runs})
    best = min(rows, key=lambda r: float(np.median(r["scores"])))
    print(f"best median gmean e: S={best['s_scale']:g}, O={best['out_scale']:g} "
          f"({np.median(best['scores']):.3g} µm); wall {time.perf_counter() - t0:.0f} s")  # fmt: skip
    save_json(args.json, {"rate_hz": args.rate_hz, "offsets": offsets, "rows": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
