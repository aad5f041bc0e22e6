"""The friction feedforward at a fast reference reversal: u_eq at the first sample after it, per law (issue 3).

sin 2πt · 5 mm (``Sine(5.0, 1.0)``, θ̇_r ≈ 19.7 rad/s peak) at 1 kHz, started on the reference, f̂ = feedforward
for every law: prints u_eq at t = 0.251 s (the first sample after the reversal at 0.25 s), the most negative u_eq
and max |u| over the run, RMS e (µm) after 1 s, and the bound σ̂₁·2ĝ/T on the σ̂₁ part of a hold-averaged F̂.
With the old instantaneous F̂ (σ̂₁·dẑ/dt at t_k, dẑ/dt ≈ 2v just after a reversal) u_eq was −150.7 N·m there.

    .venv/bin/python benchmarks/reversal_kick.py [--duration 3] [--rate-hz 1000]
"""

from __future__ import annotations

import argparse

import numpy as np
from _cases import ROOT  # noqa: F401  (puts the repo root on sys.path)

from ballscrew_ros.control import ControllerConfig
from ballscrew_ros.control.friction import g
from ballscrew_ros.loop.sim import run
from ballscrew_ros.loop.trajectory import Sine
from ballscrew_ros.physics import NOMINAL


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=float, default=3.0)
    p.add_argument("--rate-hz", type=float, default=1000.0)
    args = p.parse_args(argv)
    dt = 1.0 / args.rate_hz
    bound = NOMINAL.sigma1 * 2.0 * g(1.0, NOMINAL) / dt
    print(f"sin 2πt · 5 mm at {args.rate_hz:g} Hz, f̂ feedforward; bound σ̂₁·2ĝ/T = {bound:.1f} N·m")
    for law in ("smc", "csmc", "fsmc"):
        cfg = ControllerConfig.for_controller(law, friction_estimate="feedforward", dt=dt)
        res = run(law, Sine(5.0, 1.0), args.duration, args.rate_hz, cfg, start_on_reference=True)
        k = int(np.argmin(np.abs(res.t - 0.251)))
        late = res.t > 1.0
        rms = float(np.sqrt(np.mean(res.error_travel[late] ** 2)) * 1e6)
        print(f"{law:4s} u_eq(0.251 s) {res.u_eq[k]:7.1f} N·m  min u_eq {res.u_eq.min():7.1f} N·m  "
              f"max|u| {np.abs(res.torque).max():6.1f} N·m  RMS e after 1 s {rms:6.3g} µm")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
