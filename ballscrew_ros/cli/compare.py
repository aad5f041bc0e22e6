"""``python -m ballscrew_ros compare``: the chapter's 3 controllers × 4 scenarios table and the §6 verdicts.

``--time-scale`` < 1 shortens every run: the claims whose figures need the full runs (the error after the settle
window, the reversals) are then "not evaluated", with the reason. ``--json`` adds the git commit of the code."""

from __future__ import annotations

import argparse
import sys

from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.cli.simulate import add_axis_argument, add_config_arguments, config_overrides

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
    from ballscrew_ros.analysis.claims import count, evaluate
    from ballscrew_ros.loop.sim import SCENARIO_DURATIONS, SimulationDiverged
    from ballscrew_ros.physics.axis_file import load_axis
    from ballscrew_ros.reporting.cells import verdict_lines
    from ballscrew_ros.reporting.provenance import code_revision
    from ballscrew_ros.studies.scenarios import run_scenarios

    p = argparse.ArgumentParser(prog="python -m ballscrew_ros compare", description=__doc__)
    p.add_argument("--time-scale", type=checks.positive, default=1.0,
                   help="scale every run's length by this (< 1: shortened runs)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print table and verdicts as JSON")
    add_axis_argument(p)
    add_config_arguments(p)
    args = p.parse_args(argv)
    for which in (min, max):  # the shortest needs 2 samples, the longest must fit in memory
        duration = which(SCENARIO_DURATIONS.values()) * args.time_scale
        checks.check_samples(p.error, "a scenario", duration, args.rate_hz)
    try:
        axis = None if args.axis is None else load_axis(args.axis)
        table = run_scenarios(rate_hz=args.rate_hz, time_scale=args.time_scale, axis=axis,
                              **config_overrides(args))  # fmt: skip
    except (ValueError, SimulationDiverged) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    verdicts = evaluate(table)
    if args.json:
        print(to_json({"rate_hz": args.rate_hz, "time_scale": args.time_scale, "overrides": config_overrides(args),
                       "axis": None if axis is None else {"file": str(args.axis), **axis.as_dict()},
                       "code": code_revision(), "table": table, "verdicts": [v._asdict() for v in verdicts],
                       "counts": count([v.verdict for v in verdicts])}, indent=2))  # fmt: skip
        return 0
    print(f"rate {args.rate_hz:g} Hz, time scale {args.time_scale:g}, overrides "
          f"{config_overrides(args) or 'none (defaults)'}" + (f", axis {args.axis}" if axis else ""))  # fmt: skip
    if args.time_scale < 1.0:
        print(f"NOTE: shortened runs (×{args.time_scale:g} the full length): claims whose figures need the full "
              "runs are not evaluated")  # fmt: skip
    print(f"{'controller':10s} {'scenario':13s} " + " ".join(f"{h:>11s}" for _, h in COLUMNS))
    for c, rows in table.items():
        for s, f in rows.items():
            print(f"{c:10s} {s:13s} " + " ".join(f"{f.get(k, float('nan')):11.4g}" for k, _ in COLUMNS))
    print("* max |e| after the first 0.2 s")
    print()
    print("\n".join(verdict_lines([f"verdict at {args.rate_hz:g} Hz"], [(v.claim, [v]) for v in verdicts])))
    print(f"{len(verdicts)} claims: {count([v.verdict for v in verdicts])}")
    return 0
