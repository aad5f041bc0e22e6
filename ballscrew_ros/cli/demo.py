"""``python -m ballscrew_ros demo``: open-loop demonstration of the LuGre plant, printing figures."""

from __future__ import annotations

import argparse
import time

import numpy as np

from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.params import MECHANICS, TRUE
from ballscrew_ros.studies import openloop


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ballscrew_ros demo", description=__doc__)
    parser.parse_args(argv)
    p = TRUE
    t0 = time.perf_counter()
    print("ballscrew_ros open-loop plant demonstration (Table 1-2 'true' friction)")
    print(f"  J = J_rot + m·l_p² = {MECHANICS.J:.4e} kg·m²;  F_C = {p.Fc}, F_S = {p.Fs} N·m;  v_s = {p.vs} rad/s")
    print(f"  presliding range F_S/σ₀ = {p.Fs / p.sigma0:.3e} rad = {openloop.travel_um(p.Fs / p.sigma0):.3f} µm")

    print("\n1. Stick and presliding: torque ramped (0.5 s) or stepped to a value below F_S, then held 0.2 s")
    print("   u (N·m)   loading   θ end (µrad)   u/σ₀ (µrad)   −g₀ln(1−u/F_S) (µrad)   x end (µm)   max|ω| late")
    for frac in (0.25, 0.5, 0.9):
        for ramp in (0.5, 0.0):
            r = openloop.presliding(frac * p.Fs, ramp_time=ramp)
            print(
                f"   {r.torque:7.3f}   {'ramp' if ramp else 'step':7s}   {r.theta_final * 1e6:12.3f}"
                f"   {r.theta_spring * 1e6:11.3f}   {r.theta_quasistatic * 1e6:21.3f}"
                f"   {openloop.travel_um(r.theta_final):10.4f}   {r.max_abs_omega_late:.1e} rad/s"
            )

    print("   (displacement > u/σ₀: eq (1) lets the bristles slip plastically as they load; v_s = 1 mrad/s is")
    print("    so low that even slow loading weakens g(v), so 0.9·F_S can break away; see break-away below)")
    print("\n2. Break-away: torque ramp from rest until x leaves 10× the presliding range")
    print("   ramp (N·m/s)   break-away torque (N·m)   F_S (N·m)   ω then (rad/s)")
    for rate in (1.0, 5.0, 25.0):
        b = openloop.breakaway(rate)
        print(f"   {rate:12.1f}   {b.breakaway_torque:23.3f}   {p.Fs:9.2f}   {b.omega_at_breakaway:.4f}")

    print("   (LuGre's break-away torque falls with the rate of force application, Canudas et al. 1995)")
    print("\n3. Stribeck curve: constant torque, steady sliding speed (0.5 s)")
    print("   u (N·m)   ω ss (rad/s)   F_ss(ω) model (N·m)   F measured (N·m)")
    for s in openloop.stribeck_points(np.array([6.3, 6.5, 7.0, 8.0, 10.0])):
        print(f"   {s.torque:7.2f}   {s.omega:12.4f}   {s.friction_model:19.4f}   {s.friction_measured:16.4f}")
    print("   the curve itself, F_ss(v) = sgn(v)(F_C + (F_S−F_C)e^{−(v/v_s)²}) + σ₂v:")
    for v in (1e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-1, 1.0, 10.0):
        print(f"     v = {v:8.4f} rad/s   F_ss = {float(lugre.steady_state_friction(v, p)):7.4f} N·m")
    print(f"\ndone in {time.perf_counter() - t0:.1f} s")
    return 0
