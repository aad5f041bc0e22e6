"""``python -m ballscrew_ros sweep``: network delay × loss × controller (× friction mismatch) grid, tabulated.

Offline 1 kHz runs (``sim.simulate`` with the impairment link, :mod:`ballscrew_ros.studies.grid`), in parallel on
``--workers`` processes or on a Dask cluster (``--scheduler tcp://host:8786``). Per controller it prints, for each
(delay, loss), the stable runs and the spread of RMS / max error of table travel (µm), and the delay at which the
controller loses stability (see :mod:`ballscrew_ros.studies.grid` for the definition).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.cli.simulate import add_config_arguments, config_overrides
from ballscrew_ros.control import CONTROLLERS


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one number")
    return values


def _names(text: str) -> list[str]:
    names = [v.strip() for v in text.split(",") if v.strip()]
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown controller(s) {unknown}; choose from {sorted(CONTROLLERS)}")
    return names


def _fmt(spread: dict[str, float]) -> str:
    if not math.isfinite(spread["max"]):
        return f"{spread['median']:>8.3g} [{spread['min']:.3g}–inf]"
    if spread["min"] == spread["max"]:
        return f"{spread['median']:>8.3g}"
    return f"{spread['median']:>8.3g} [{spread['min']:.3g}–{spread['max']:.3g}]"


def table(summary: dict[str, Any], stable_um: float) -> str:
    lines = []
    for c, s in summary.items():
        first = s["first_unstable_delay_ms"]
        limit = "stable at every delay tried" if first is None else (
            f"loses stability at {first:g} ms one-way (last stable: "
            f"{'none' if s['last_stable_delay_ms'] is None else format(s['last_stable_delay_ms'], 'g') + ' ms'})"
        )  # fmt: skip
        lines.append(f"{c}: {limit}")
        lines.append(f"  {'delay ms':>8} {'loss':>6} {'stable':>7}  {'RMS error um':<26} {'max error um':<26}")
        for cell in s["cells"].values():
            lines.append(
                f"  {cell['delay_ms']:>8g} {cell['loss']:>6g} {cell['stable']:>3}/{cell['runs']:<3}  "
                f"{_fmt(cell['rms_error_um']):<26} {_fmt(cell['max_error_um']):<26}"
            )
    lines.append(f"stable = finite, |e| < limit throughout, tail max |e| <= {stable_um:g} um; [min–max] over runs")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from ballscrew_ros.loop.trajectory import SCENARIOS
    from ballscrew_ros.studies.grid import (
        DEFAULT_DURATION,
        DEFAULT_SCENARIO,
        Sweep,
        grid,
        mismatch_draws,
        summarize,
    )

    p = argparse.ArgumentParser(prog="python -m ballscrew_ros sweep", description=__doc__)
    p.add_argument("--delay-ms", type=_floats, default=[0.0, 1.0, 2.0, 5.0], help="one-way delays (ms)")
    p.add_argument("--loss", type=_floats, default=[0.0, 0.01, 0.05], help="loss probabilities per message")
    p.add_argument("--jitter-ms", type=float, default=0.0, help="uniform extra delay in [0, jitter] (ms)")
    p.add_argument("--paths", choices=("state", "command", "both"), default="both", help="impaired direction(s)")
    p.add_argument("--controller", type=_names, default=list(CONTROLLERS), help="comma-separated laws")
    p.add_argument("--mismatch", type=int, default=0, metavar="N", help="N plant friction draws around Table 2")
    p.add_argument("--mismatch-spread", type=float, default=0.3, help="log-normal σ of the draws (default 0.3)")
    p.add_argument("--scenario", choices=sorted(SCENARIOS), default=DEFAULT_SCENARIO)
    p.add_argument("--duration", type=checks.positive, default=DEFAULT_DURATION, help="simulated s per run")
    p.add_argument("--seed", type=int, default=0, help="seed of the loss/jitter draws and the friction draws")
    p.add_argument("--command-timeout-ms", type=float, help="plant watchdog: zero torque after this silence")
    p.add_argument("--stable-um", type=float, default=50.0, help="stability threshold on the tail error (µm)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", help="Dask distributed scheduler address (tcp://host:port)")
    p.add_argument("--bags", type=checks.output_folder, metavar="DIR", help="write every run as a bag under DIR")
    p.add_argument("--json", action="store_true", help="print rows, summary and throughput as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_arguments(p)
    args = p.parse_args(argv)
    checks.check_samples(p.error, "--duration", args.duration, args.rate_hz, at_once=max(1, args.workers))
    runs = len(args.controller) * len(args.delay_ms) * len(args.loss) * max(1, args.mismatch)
    if runs > 1_000_000:  # every run is a spec built up front and a row of the result
        p.error(f"the grid has {runs:.3g} runs (controllers × delays × losses × mismatch draws); at most 1e6")
    try:
        overrides = config_overrides(args)
        overrides["dt"] = 1.0 / args.rate_hz
        frictions = mismatch_draws(args.mismatch, args.seed, args.mismatch_spread) if args.mismatch else None
        specs = grid(
            args.controller,
            [d * 1e-3 for d in args.delay_ms],
            args.loss,
            frictions,
            jitter=args.jitter_ms * 1e-3,
            paths=args.paths,
            scenario=args.scenario,
            duration=args.duration,
            seed=args.seed,
            command_timeout=None if args.command_timeout_ms is None else args.command_timeout_ms * 1e-3,
            overrides=tuple(sorted(overrides.items())),
            stable_um=args.stable_um,
            bag_dir=None if args.bags is None else str(args.bags),
        )
        from tqdm import tqdm

        bar = tqdm(total=len(specs), unit="run", file=sys.stderr, disable=args.no_progress, dynamic_ncols=True)

        def progress(row: dict[str, Any]) -> None:
            bar.set_postfix_str(f"{row['controller']} {row['delay_ms']:g} ms {row['loss']:g} {row['status'][:8]}")
            bar.update()

        sweep = Sweep(workers=args.workers, scheduler=args.scheduler, progress=progress)
        rows = sweep.run(specs)
        bar.close()
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if sweep.interrupted:  # Ctrl-C: what finished, then the shell's code for SIGINT
        print(f"interrupted: {len(rows)} of {len(specs)} runs done", file=sys.stderr)
        if not rows:
            return 130
    summary = summarize(rows)
    runs_per_minute = 60.0 * len(rows) / sweep.elapsed_s if sweep.elapsed_s > 0 else math.nan
    if args.json:
        print(to_json({"rows": rows, "summary": summary, "runs": len(rows), "elapsed_s": sweep.elapsed_s,
                          "runs_per_minute": runs_per_minute}, default=str))  # fmt: skip
    else:
        print(table(summary, args.stable_um))
        print(
            f"{len(rows)} runs of {args.duration:g} s in {sweep.elapsed_s:.1f} s ({runs_per_minute:.0f} runs/min)"
        )
    return 130 if sweep.interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
