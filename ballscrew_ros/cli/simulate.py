"""``python -m ballscrew_ros simulate``: one offline closed-loop run, figures printed (or JSON), arrays saved."""

from __future__ import annotations

import argparse
import math
import sys
from functools import partial
from typing import TYPE_CHECKING, Any

from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.control import CONTROLLERS, ControllerConfig
from ballscrew_ros.control.config import options, overrides_from
from ballscrew_ros.physics.encoder import resolution

if TYPE_CHECKING:
    from ballscrew_ros.loop.trajectory import Reference


def add_config_arguments(p: argparse.ArgumentParser) -> None:
    """Options shared by ``simulate``, ``compare`` and ``sweep``: ``--rate-hz`` and one per ControllerConfig
    field with an :class:`~ballscrew_ros.control.config.Option` (not given: the config's default)."""
    p.add_argument("--rate-hz", type=checks.positive, default=1000.0, help="control sample rate (default 1000)")
    for opt in options():
        flag = "--" + opt.name.replace("_", "-")
        shown = "" if opt.unset is None else f" (default {opt.default!r})"  # None: the help says it
        if opt.kind is bool:
            p.add_argument(flag, action="store_true", default=None, help=opt.text)
        elif opt.choices:
            p.add_argument(flag, choices=opt.choices, help=f"{opt.text} (default {opt.default})")
        else:
            p.add_argument(flag, type=checks.within(opt.lo, opt.hi, opt.lo_open), help=opt.text + shown)


AXIS_HELP = (
    "axis description YAML (doc/axis.md; or a shipped one: true, nominal, bound) of the simulated plant: "
    "mechanics, friction, backlash, encoder, torque limit (default: Table 1, true friction)"
)


def add_axis_argument(p: argparse.ArgumentParser) -> None:
    """``--axis FILE`` of ``simulate``, ``compare`` and ``bringup``: the plant's axis file, checked at parsing."""
    p.add_argument("--axis", type=checks.axis_file, metavar="FILE", help=AXIS_HELP)


def config_overrides(args: argparse.Namespace) -> dict[str, object]:
    """The ControllerConfig overrides the options given on the command line set."""
    return overrides_from(vars(args))


def default_duration(ref: Reference) -> tuple[float, str]:
    """The run length (s) of ``ref``'s chapter scenario and where it comes from.

    The scenario of the same shape and frequency (the nearest amplitude if several) runs its
    :data:`~ballscrew_ros.loop.sim.SCENARIO_DURATIONS`; a sine at another frequency as many periods as the sine
    scenario nearest in frequency; another shape the longest scenario of its kind (of all, if none)."""
    from ballscrew_ros.loop.sim import SCENARIO_DURATIONS
    from ballscrew_ros.loop.trajectory import SCENARIOS

    same = {name: sc for name, sc in SCENARIOS.items() if sc.kind == ref.kind}
    f = getattr(ref, "frequency_hz", None)
    if f is None:
        name = max(same or SCENARIOS, key=lambda n: SCENARIO_DURATIONS[n])
        return SCENARIO_DURATIONS[name], f"scenario {name}"
    amplitude = getattr(ref, "amplitude_mm", 0.0)

    def distance(n: str) -> tuple[float, float]:  # the nearest frequency, then (a tie) the nearest amplitude
        sc: Any = same[n]
        return round(abs(math.log(sc.frequency_hz / f)), 9), abs(sc.amplitude_mm - amplitude)

    name = min(same, key=distance)
    f_s = same[name].frequency_hz  # type: ignore[attr-defined]
    if math.isclose(f_s, f, rel_tol=1e-9):
        return SCENARIO_DURATIONS[name], f"scenario {name}"
    periods = SCENARIO_DURATIONS[name] * f_s
    return periods / f, f"{periods:.3g} periods, as scenario {name}"


def _duration_help() -> str:
    from ballscrew_ros.loop.sim import SCENARIO_DURATIONS

    shown = ", ".join(f"{name} {d:g} s" for name, d in SCENARIO_DURATIONS.items())
    return (f"simulated seconds (default: the chapter scenario's own length, {shown}; the amplitude aside; a "
            "sine at another frequency runs as many periods as the nearest sine scenario)")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    from ballscrew_ros.analysis.metrics import scenario_figures
    from ballscrew_ros.loop.sim import SimulationDiverged, axis_arguments, run
    from ballscrew_ros.loop.trajectory import make_reference
    from ballscrew_ros.physics.axis_file import load_axis

    p = argparse.ArgumentParser(prog="python -m ballscrew_ros simulate", description=__doc__)
    p.add_argument("--controller", choices=sorted(CONTROLLERS), default="smc")
    p.add_argument("--reference", choices=("step", "sine"), default="step")
    p.add_argument("--amplitude-mm", type=checks.travel_mm, default=1.0, help="of table travel (default 1)")
    p.add_argument("--frequency-hz", type=checks.positive, default=1.0 / (2.0 * math.pi),
                   help="sine only (default 1/2π)")  # fmt: skip
    p.add_argument("--duration", type=checks.positive, default=None, help=_duration_help())
    p.add_argument("--from-rest", action="store_true", help="sine: start at rest, not on the reference")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--out", type=partial(checks.output_file, suffix=".npz"), help="save all arrays to this .npz")
    p.add_argument(
        "--encoder-counts", type=checks.positive, help="quantize the measured θ to 2π/counts rad (default ideal)"
    )
    add_axis_argument(p)
    add_config_arguments(p)
    args = p.parse_args(argv)
    if args.axis is not None and args.encoder_counts is not None:
        p.error("--encoder-counts: the axis file sets the encoder (encoder.counts_per_rev); give one of them")
    if args.reference == "sine":
        checks.check_sine(p.error, args.amplitude_mm, args.frequency_hz, args.rate_hz)
    params: dict[str, float] = {"amplitude_mm": args.amplitude_mm}
    if args.reference == "sine":
        params["frequency_hz"] = args.frequency_hz
    try:
        ref = make_reference(args.reference, **params)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.duration is None:
        duration, source = default_duration(ref)
        checks.check_samples(p.error, f"the default duration ({source}; set --duration)", duration, args.rate_hz)
    else:
        duration, source = args.duration, "--duration"
        checks.check_samples(p.error, "--duration", duration, args.rate_hz)
    try:
        cfg = ControllerConfig.for_controller(args.controller, **config_overrides(args))
        plant: dict[str, Any] = {"encoder_resolution": None if args.encoder_counts is None
                                 else resolution(args.encoder_counts)}  # fmt: skip
        axis = None if args.axis is None else load_axis(args.axis)
        if axis is not None:
            cfg, plant = axis_arguments(axis, cfg)
        res = run(args.controller, ref, duration, args.rate_hz, cfg, **plant,
                  start_on_reference=args.reference == "sine" and not args.from_rest)  # fmt: skip
    except (ValueError, SimulationDiverged) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    figs = scenario_figures(res)
    if args.out:
        res.save(str(args.out))
    if args.json:
        print(to_json({"controller": args.controller, "reference": ref.describe(), "rate_hz": args.rate_hz,
                       "duration_s": duration, "duration_source": source, "config": cfg.as_dict(),
                       "axis": None if axis is None else {"file": str(args.axis), **axis.as_dict()},
                       "figures": figs}, indent=2))  # fmt: skip
    else:
        f_hat = cfg.friction_estimate_for(args.controller)
        print(f"{args.controller} on {ref.describe()} at {args.rate_hz:g} Hz, reading={cfg.reading}, "
              f"f_hat={f_hat}, sampling_aware={cfg.sampling_aware}")  # fmt: skip
        print(f"  {'duration_s':28s} {duration:.4g} ({source})")
        if axis is not None:
            print(f"  {'axis':28s} {args.axis}")
        for k, v in figs.items():
            print(f"  {k:28s} {v:.4g}")
    return 0
