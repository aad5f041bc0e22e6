"""``python -m ballscrew_ros report``: the reproduction report of the chapter.

Runs the 3 controllers × 4 scenarios of §6 twice — near-continuous (the offline loop at ``--near-rate-hz``,
default 100 kHz, standing in for the chapter's Simulink runs) and networked at 1 kHz through the real ROS graph
(plant, controller, reference and recorder as processes, lockstep by default, ``--realtime`` for the wall clock;
one bag per run under ``OUT/bags``) — plus the §7 two-axis circular test, and writes ``OUT/report.html``
(self-contained) and ``OUT/report.md`` with ``OUT/figures``. ``--no-ros`` runs the 1 kHz column offline instead
(same code path as the lockstep graph). ``OUT/metadata.json`` has every verdict (with the reason of those not
evaluated), the settings and the git commit of the code. ``--time-scale`` < 1 shortens every run (tests): the
report then says so at its top, and the claims that need the full runs are not evaluated. The pipeline is
:mod:`ballscrew_ros.reproduction`.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from typing import Any

from ballscrew_ros.cli import checks
from ballscrew_ros.loop.sim import SCENARIO_DURATIONS
from ballscrew_ros.reproduction.jobs import CIRCLE_FREQUENCIES_HZ, Settings


def _frequencies(text: str) -> tuple[float, ...]:
    try:
        out = tuple(sorted(float(v) for v in text.split(",")))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated frequencies in Hz, got {text!r}") from None
    if not out or not all(math.isfinite(f) and 0.0 < f <= 50.0 for f in out) or len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"frequencies must be distinct, in (0, 50] Hz, got {text!r}")
    return out


def parse_args(argv: list[str] | None) -> Settings:
    p = argparse.ArgumentParser(prog="python -m ballscrew_ros report", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=checks.output_folder, default="report", help="output folder (default report/)")
    p.add_argument("--realtime", action="store_true", help="run the ROS graph on the wall clock (not lockstep)")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="scale every run's length by this, in (0, 10] (< 1: a shortened report)")  # fmt: skip
    p.add_argument("--no-ros", action="store_true", help="1 kHz column from the offline loop, no ROS processes")
    p.add_argument("--near-rate-hz", type=float, default=100_000.0, help="near-continuous control rate (Hz)")
    p.add_argument("--jobs", type=checks.positive_int, default=2, help="worker processes (default 2)")
    p.add_argument("--no-circle", action="store_true", help="leave out the §7 circular test")
    default_hz = ",".join(f"{f:g}" for f in CIRCLE_FREQUENCIES_HZ)
    p.add_argument("--circle-hz", type=_frequencies, default=CIRCLE_FREQUENCIES_HZ,
                   help=f"§7 circle frequencies, comma-separated (Hz; R = 1 mm, so 1 Hz = 377 mm/min; default "
                   f"{default_hz})")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    if not (math.isfinite(a.time_scale) and 0.0 < a.time_scale <= 10.0):
        p.error(f"--time-scale must be in (0, 10], got {a.time_scale}")
    if not (math.isfinite(a.near_rate_hz) and a.near_rate_hz >= 100_000.0):
        p.error(f"--near-rate-hz must be >= 100000 (near-continuous), got {a.near_rate_hz}")
    longest = max(SCENARIO_DURATIONS.values()) * a.time_scale
    checks.check_samples(p.error, "--near-rate-hz", longest, a.near_rate_hz, at_once=a.jobs)
    return Settings(out=a.out, realtime=a.realtime, duration_scale=a.time_scale, no_ros=a.no_ros,
                    near_rate_hz=a.near_rate_hz, jobs=a.jobs, circle=not a.no_circle, circle_hz=a.circle_hz,
                    quiet=a.quiet)  # fmt: skip


def print_verdicts(report: Any) -> None:
    """The §6 verdicts of every column and the §7 ones as plain-text tables, the reasons of those not evaluated
    under them, and the shortened-run warning first."""
    from ballscrew_ros import reporting as rp
    from ballscrew_ros.reporting.content import shortened

    banner = shortened(report.near or report.networked)
    if banner:
        print(f"NOTE: {banner}")
    columns = rp.verdict_columns(report)
    rows = [(r.claim, [r.near, r.networked, r.offline][: len(columns)]) for r in report.claim_rows()]
    print("\n".join(rp.verdict_lines(columns, rows, "§6 claim")))
    if report.circle:
        circle = [(v.statement, [v]) for v in report.circle.verdicts]
        print("\n".join(rp.verdict_lines(["§7 verdict"], circle, "§7 statement")))


def main(argv: list[str] | None = None) -> int:
    settings = parse_args(argv)
    t_start = time.monotonic()
    from ballscrew_ros import reporting as rp
    from ballscrew_ros.cli.output import to_json
    from ballscrew_ros.reproduction import driver

    revision = rp.code_revision()  # the code as the runs start
    try:
        report = driver.run(settings)
        report.revision = revision
        paths = rp.write_report(report, settings.out)
        paths["metadata"] = settings.out / "metadata.json"
        paths["metadata"].write_text(to_json(rp.metadata(report), indent=1) + "\n", encoding="utf8")
    except (RuntimeError, ValueError, OSError, subprocess.TimeoutExpired) as exc:  # OSError: a full disk
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print_verdicts(report)
    print(f"code: {rp.revision_text(revision)}")
    written = f"{paths['html']}, {paths['markdown']} and {paths['metadata']}"
    print(f"wrote {written} in {time.monotonic() - t_start:.1f} s")
    processes = f"; node processes started {report.processes}" if report.processes else ""
    print(f"time: {'; '.join(f'{k} {v:.1f} s' for k, v in report.timings.items())}{processes}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
