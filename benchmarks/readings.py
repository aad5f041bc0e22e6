"""Every reading × friction estimate × sampling-aware × law on the 4 scenarios at one control rate (default 1 kHz).

For each configuration and scenario it prints stable or the time of divergence, RMS / max |e| (µm of travel; the
step's max after its first 0.2 s) and chatter TV(u)/s (N·m/s), then ranks the configurations that are stable on
all 4 scenarios by the geometric mean of the step's max |e| after 0.2 s and the three sines' RMS e (and shows the
geometric mean of the chatter). Chapter gains throughout.

    .venv/bin/python benchmarks/readings.py [--rate-hz 1000] [--time-scale 1] [--json out.json]

About 20-30 s at 1 kHz on an idle core (216 runs; the diverging ones stop within ms).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time

from _cases import SCENARIO_NAMES, SHORT, case, cell

from ballscrew_ros.control import CONTROLLERS, ControllerConfig
from ballscrew_ros.control.config import FRICTION_ESTIMATES, READINGS

LAWS = tuple(CONTROLLERS)
ESTIMATES = tuple(e for e in FRICTION_ESTIMATES if e != "auto")  # auto is one of them per law


def is_default(law: str, reading: str, est: str, aware: bool, rate_hz: float) -> bool:
    auto = ControllerConfig(dt=1.0 / rate_hz).friction_estimate_for(law)
    return (reading, est, aware) == ("consistent", auto, False)


def score(scenario: str, fig: dict) -> float:
    """The error figure ranked: the step's max |e| after 0.2 s (its RMS is the raw 1 mm jump), else RMS e (µm)."""
    return fig["max_um"] if scenario == "step_1mm" else fig["rms_um"]


def gmean(values: list[float]) -> float:
    return math.exp(sum(math.log(max(v, 1e-12)) for v in values) / len(values))


def print_markdown(rows: list[dict], rate_hz: float) -> None:
    """The doc table: configurations stable on all 4 scenarios, then one line per group that diverged."""
    print("\n| law | reading | f̂ | SA | step max e | 0.01 sin t RMS | 5 sin t RMS | sin 2πt RMS | gmean e "
          "| gmean TV(u) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        f = r["figures"]
        if not all(x["stable"] for x in f.values()):
            continue
        e = [score(s, x) for s, x in f.items()]
        tv = gmean([x["chatter"] for x in f.values()])
        default = " **(default)**" if is_default(r["law"], r["reading"], r["friction_estimate"],
                                                 r["sampling_aware"], rate_hz) else ""  # fmt: skip
        print(f"| {r['law']} | {r['reading']} | {r['friction_estimate']}{default} | "
              f"{'on' if r['sampling_aware'] else 'off'} | " + " | ".join(f"{v:.3g}" for v in e)
              + f" | {gmean(e):.3g} | {tv:.3g} |")  # fmt: skip
    groups: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        for x in r["figures"].values():
            if not x["stable"]:
                groups.setdefault((r["reading"], r["friction_estimate"]), []).append(x["diverged_at_s"])
    for (reading, est), times in groups.items():
        print(f"- {reading} + {est}: {len(times)} of 24 runs diverged, at t = {min(times):.3g}–{max(times):.3g} s")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rate-hz", type=float, default=1000.0)
    p.add_argument("--time-scale", type=float, default=1.0, help="shorten every run by this factor")
    p.add_argument("--json", help="also write all figures to this file")
    p.add_argument("--markdown", action="store_true", help="also print the stable rows as a Markdown table")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    rows = []
    print(f"rate {args.rate_hz:g} Hz; cells: RMS/max e µm, TV(u) N·m/s, or div@t (diverged at t)")
    head = " ".join(f"{SHORT[s]:>20s}" for s in SCENARIO_NAMES)
    print(f"{'reading':10s} {'f_hat':11s} {'SA':3s} {'law':4s} {head}")
    for reading, est, aware, law in itertools.product(READINGS, ESTIMATES, (False, True), LAWS):
        cfg = ControllerConfig.for_controller(law, reading=reading, friction_estimate=est, sampling_aware=aware)
        figs = {s: case(law, s, args.rate_hz, cfg, args.time_scale) for s in SCENARIO_NAMES}
        rows.append({"reading": reading, "friction_estimate": est, "sampling_aware": aware, "law": law,
                     "figures": figs})  # fmt: skip
        print(f"{reading:10s} {est:11s} {'on' if aware else 'off':3s} {law:4s} "
              + " ".join(f"{cell(figs[s]):>20s}" for s in SCENARIO_NAMES), flush=True)  # fmt: skip
    stable = [r for r in rows if all(f["stable"] for f in r["figures"].values())]
    print(f"\n{len(stable)} of {len(rows)} configurations stable on all 4 scenarios; ranked per law by the "
          "geometric mean of step max e (after 0.2 s) and sine RMS e (µm) [and of TV(u)]:")  # fmt: skip
    for law in LAWS:
        ranked = sorted(
            (gmean([score(s, f) for s, f in r["figures"].items()]),
             gmean([f["chatter"] for f in r["figures"].values()]),
             r["reading"], r["friction_estimate"], r["sampling_aware"]) for r in stable if r["law"] == law
        )  # fmt: skip
        for g, tv, reading, est, aware in ranked:
            default = " <- default" if is_default(law, reading, est, aware, args.rate_hz) else ""
            print(f"  {law:4s} {reading:10s} {est:11s} SA={'on' if aware else 'off':3s} "
                  f"gmean e {g:8.3g} µm  gmean TV {tv:8.3g}{default}")  # fmt: skip
    if args.markdown:
        print_markdown(rows, args.rate_hz)
    print(f"wall {time.perf_counter() - t0:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rate_hz": args.rate_hz, "time_scale": args.time_scale, "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
