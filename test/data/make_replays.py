"""Regenerate the plant-accuracy fixtures ``test/data/replay_*.npz``: 1 kHz torque sequences + ground truth.

Each fixture holds a zero-order-hold torque sequence (N·m, one value per 1 ms), the initial state
y0 = (θ, ω, z) and the ground-truth states at the sample instants, from scipy LSODA at rtol 1e-10, atol 1e-13
(:func:`ballscrew_ros.physics.ground_truth.replay`). The four scenario sequences come from a PD + LuGre
friction-feedforward loop sampled at 1 kHz and closed *on the ground truth* (so the fast integrator under test
plays no part in making them); the sine runs start on the reference and are phased so that a velocity reversal
falls inside the window. Two open-loop profiles stick, break away and reverse: triangle ramps through ±1.2·F_s
with reversals, plus uniform random 1 kHz chatter (±1 N·m, and a harsh ±8 N·m one).

Run from the repository root (takes about a minute):  .venv/bin/python test/data/make_replays.py
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from ballscrew_ros.loop.trajectory import Reference, Sine, Step
from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.ground_truth import replay
from ballscrew_ros.physics.params import MECHANICS, TRUE

DT = 1e-3
RTOL, ATOL, METHOD = 1e-10, 1e-13, "LSODA"
HERE = Path(__file__).resolve().parent
OMEGA_N, ZETA = 500.0, 0.8  # PD: velocity gain 2ζω_n·J = 0.30 N·m·s/rad < 2J/T = 0.74 N·m·s/rad at 1 kHz
U_MAX = 30.0  # torque limit of the recording loop (N·m)


def closed_loop(ref: Reference, duration: float, y0: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """PD + friction feedforward at 1 kHz on the ground-truth plant; returns (torques, states)."""
    J = MECHANICS.J
    n = round(duration / DT)
    torques = np.empty(n)
    states = np.empty((n + 1, 3))
    states[0] = y0
    z_hat = y0[2]
    for k in range(n):
        th, om, _ = states[k]
        r = ref.sample(k * DT)
        e, ed = th - r.theta, om - r.omega
        # friction feedforward: a LuGre copy driven by the reference velocity, eqs (1)-(2), exact over the hold
        g = float(lugre.g(r.omega, TRUE))
        u_ff = TRUE.sigma0 * z_hat + TRUE.sigma1 * float(lugre.z_dot(r.omega, z_hat, TRUE)) + TRUE.sigma2 * r.omega
        z_ss = math.copysign(g, r.omega) if r.omega != 0.0 else z_hat
        z_hat = z_ss + (z_hat - z_ss) * math.exp(-abs(r.omega) * DT / g)
        u = J * (r.alpha - OMEGA_N**2 * e - 2.0 * ZETA * OMEGA_N * ed) + u_ff
        torques[k] = u = min(max(u, -U_MAX), U_MAX)
        states[k + 1] = replay(np.array([u]), DT, tuple(states[k]), TRUE, MECHANICS, METHOD, RTOL, ATOL)[-1]
    return torques, states


def stick_slip_torques(duration: float, half_period: float, chatter: float, seed: int) -> np.ndarray:
    """Triangle ramp between ±1.2·F_s (a reversal every ``half_period`` s) plus uniform ±chatter N·m noise."""
    n = round(duration / DT)
    t = np.arange(n) * DT
    phase = (t / (2.0 * half_period)) % 1.0
    tri = np.where(phase < 0.5, 4.0 * phase - 1.0, 3.0 - 4.0 * phase)  # −1 → +1 → −1
    rng = np.random.default_rng(seed)
    return 1.2 * TRUE.Fs * tri + rng.uniform(-chatter, chatter, n)


def on_reference(ref: Reference) -> tuple[float, float, float]:
    """Plant state sitting on the reference at t = 0 with steady bristles: (θ_r, θ̇_r, z_ss(θ̇_r))."""
    r = ref.sample(0.0)
    return (r.theta, r.omega, float(lugre.steady_state_z(r.omega, TRUE)))


def cases() -> dict[str, tuple[str, object]]:
    before_peak = math.pi / 2.0 - 0.25  # sin t phased so that its reversal falls at t = 0.25 s
    return {
        "step_1mm": ("closed", (Step(amplitude_mm=1.0), 0.3)),
        "sine_0.01mm": (
            "closed",
            (Sine(amplitude_mm=0.01, frequency_hz=1 / (2 * math.pi), phase=before_peak), 0.5),
        ),
        "sine_5mm": ("closed", (Sine(amplitude_mm=5.0, frequency_hz=1 / (2 * math.pi), phase=before_peak), 0.5)),
        "sine_1mm_1hz": ("closed", (Sine(amplitude_mm=1.0, frequency_hz=1.0), 0.5)),
        "stick_slip": ("open", (0.5, 0.05, 1.0, 1)),
        "stick_slip_harsh": ("open", (0.3, 0.05, 8.0, 2)),
    }


def main() -> int:
    only = set(sys.argv[1:])
    for name, (kind, args) in cases().items():
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        if kind == "closed":
            ref, duration = args
            y0 = (0.0, 0.0, 0.0) if isinstance(ref, Step) else on_reference(ref)
            torques, states = closed_loop(ref, duration, y0)
            description = f"PD (omega_n={OMEGA_N}, zeta={ZETA}) + LuGre feedforward on {ref.describe()}"
        else:
            duration, half_period, chatter, seed = args
            torques = stick_slip_torques(duration, half_period, chatter, seed)
            y0 = (0.0, 0.0, 0.0)
            states = replay(torques, DT, y0, TRUE, MECHANICS, METHOD, RTOL, ATOL)
            description = f"ramps ±1.2 Fs, reversal every {half_period} s, chatter ±{chatter} N·m, seed {seed}"
        np.savez_compressed(
            HERE / f"replay_{name}.npz",
            torques=torques,
            y0=np.asarray(y0, dtype=float),
            states=states,
            dt=DT,
            friction=np.array(list(TRUE.as_dict().values())),
            ground_truth=f"{METHOD} rtol={RTOL} atol={ATOL}",
            description=description,
        )
        x = states[:, 0] * MECHANICS.l_p
        print(
            f"{name:18s} {len(torques):4d} samples  x in [{x.min() * 1e6:9.3f}, {x.max() * 1e6:9.3f}] µm  "
            f"|ω|max {np.abs(states[:, 1]).max():8.4f} rad/s  {time.perf_counter() - t0:5.1f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
