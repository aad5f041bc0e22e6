"""``python -m ballscrew_ros compare``: the chapter's 3 controllers × 4 scenarios table and the §6 verdicts."""

from __future__ import annotations

import argparse
import sys

from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.cli.simulate import add_config_arguments, config_overrides

COLUMNS = (
    ("rms_error_um", "RMS e µm"),
    ("settled_max_error_um", "max e µm*"),
    ("steady_state_abs_error_um", "ss |e| µm"),
    ("max_torque", "max|u| N·m"),
    ("rest_torque_mean", "u tail N·m"),
    ("chatter", "TV(u)/s"),
    ("reversal_peak_um", "rev.peak µm"),
    ("reversal_decay_s", "rev.decay s"),
)


def main(argv: list[str] | None = None) -> int:
    from ballscrew_ros.analysis.claims import evaluate
    from ballscrew_ros.loop.sim import SCENARIO_DURATIONS, SimulationDiverged
    from ballscrew_ros.studies.scenarios import run_scenarios

    p = argparse.ArgumentParser(prog="python -m ballscrew_ros compare", description=__doc__)
    p.add_argument("--time-scale", type=checks.positive, default=1.0, help="scale every run's length by this")
    p.add_argument("--json", action="store_true", help="print table and verdicts as JSON")
    add_config_arguments(p)
    args = p.parse_args(argv)
    for which in (min, max):  # the shortest needs 2 samples, the longest must fit in memory
        duration = which(SCENARIO_DURATIONS.values()) * args.time_scale
        checks.check_samples(p.error, "a scenario", duration, args.rate_hz)
    try:
        table = run_scenarios(rate_hz=args.rate_hz, time_scale=args.time_scale, **config_overrides(args))
    except (ValueError, SimulationDiverged) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    verdicts = evaluate(table)
    if args.json:
        print(to_json({"rate_hz": args.rate_hz, "overrides": config_overrides(args), "table": table,
                          "verdicts": [v._asdict() for v in verdicts]}, indent=2))  # fmt: skip
        return 0
    print(f"rate {args.rate_hz:g} Hz, overrides {config_overrides(args) or 'none (defaults)'}")
    print(f"{'controller':10s} {'scenario':13s} " + " ".join(f"{h:>11s}" for _, h in COLUMNS))
    for c, rows in table.items():
        for s, f in rows.items():
            print(f"{c:10s} {s:13s} " + " ".join(f"{f.get(k, float('nan')):11.4g}" for k, _ in COLUMNS))
    print("* max |e| after the first 0.2 s")
    for v in verdicts:
        print(f"{v.verdict:9s} {v.key:24s} {v.claim}")
    return 0
