"""The laws' one implementation, compiled (numba): SMC (9)-(11), CSMC (14)-(15), FSMC (17) with the friction
estimate of eqs (1)-(3) held over each sample (:mod:`ballscrew_ros.control.friction`).

A law is a parameter vector ``P`` (:func:`pack`, indices ``P_*``) and a state vector ``X`` = (ξ, e_{k−1}, ẑ);
:func:`law_step` is one sample. The :class:`~ballscrew_ros.control.base.Controller` classes call it one sample at
a time, the compiled offline loop (:mod:`ballscrew_ros.loop.compiled`) inside its own compiled loop, so the ROS
controller node and the offline simulator run the same machine code.
"""

from __future__ import annotations

import math

import numpy as np

from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.fuzzy import RULES, SCRATCH, centroid_into
from ballscrew_ros.physics.jit import libm_pow, njit
from ballscrew_ros.physics.params import FrictionParams

SMC, CSMC, FSMC = 0, 1, 2
"""Law codes (``P[P_LAW]``)."""
LAW_CODES = {"smc": SMC, "csmc": CSMC, "fsmc": FSMC}
"""The law code of each name of :data:`~ballscrew_ros.control.registry.CONTROLLERS` (checked there)."""
NONE, FEEDFORWARD, OBSERVER = 0, 1, 2
"""Friction-estimate modes (``P[P_MODE]``)."""
MODES = {"none": NONE, "feedforward": FEEDFORWARD, "observer": OBSERVER}

# P: the law's constants
(P_LAW, P_MODE, P_DT, P_LAM, P_J, P_MAX_TORQUE, P_ETA, P_PHI, P_C, P_SAMPLING_AWARE, P_BOUND_ON_REF, P_S_SCALE,
 P_SC_SCALE, P_OUT_SCALE) = range(14)  # fmt: skip
P_NOMINAL = 14  # σ₀, σ₁, σ₂, F_C, F_S, v_s of the estimate (hat)
P_BOUND = 20  # σ₀, σ₁, σ₂, F_C, F_S, v_s of the bound (tilde)
P_IN_MF = 26  # 3 × 3 input triangles
P_OUT_MF = 35  # 5 × 3 output triangles
N_P = 50
SIGMA0, SIGMA1, SIGMA2, FC, FS, VS = range(6)  # offsets in a friction block

# X: the law's state
XI, E_PREV, Z_HAT = range(3)
N_X = 3
N_WORK = SCRATCH
"""Floats of a law's scratch buffer (``work`` of :func:`law_step`): the fuzzy inference's."""

# the status of a sample
OK = 0
BAD_INPUT = 1  # a non-finite measurement or reference (the index of the first one in out[0])
BAD_TORQUE = 2  # u_eq + u_sw not finite (its value in out[0])
INPUT_LABELS = ("t", "theta", "omega", "theta_r", "omega_r", "alpha_r")


def friction_block(p: FrictionParams) -> np.ndarray:
    """(σ₀, σ₁, σ₂, F_C, F_S, v_s) of ``p`` as the kernels take it."""
    return np.array([p.sigma0, p.sigma1, p.sigma2, p.Fc, p.Fs, p.vs], dtype=np.float64)


@njit
def g(v, f, o):
    """Eq (3): g(v) = (F_C + (F_S − F_C)·exp(−(v/v_s)²)) / σ₀ (rad), friction block at ``f[o:]`` (the squares
    here are libm's pow, :func:`~ballscrew_ros.physics.jit.libm_pow`)."""
    return (f[o + FC] + (f[o + FS] - f[o + FC]) * math.exp(-libm_pow(v / f[o + VS], 2.0))) / f[o + SIGMA0]


@njit
def bound_torque(v, f, o):
    """F̃(v) = F̃_c + (F̃_s − F̃_c)·exp(−(v/ṽ_s)²) + σ̃₂|v| (N·m): the bound on the friction mismatch."""
    return f[o + FC] + (f[o + FS] - f[o + FC]) * math.exp(-libm_pow(v / f[o + VS], 2.0)) + f[o + SIGMA2] * abs(v)


@njit
def hold_average(z, v, dt, f, o):
    """Eq (1) solved over [0, dt) from ẑ(0) = z at frozen v, and eq (2) averaged over it: (ẑ(dt), mean ẑ, F̂)."""
    if v == 0.0:
        return z, z, f[o + SIGMA0] * z
    gv = g(v, f, o)
    z_ss = math.copysign(gv, v)
    x = abs(v) * dt / gv
    decay = -math.expm1(-x)  # 1 − e^{−x}, exact for small x
    z_next = z_ss + (z - z_ss) * (1.0 - decay)
    z_mean = z_ss + (z - z_ss) * (decay / x if x > 1e-300 else 1.0)
    return z_next, z_mean, f[o + SIGMA0] * z_mean + f[o + SIGMA1] * (z_next - z) / dt + f[o + SIGMA2] * v


@njit
def steady_z(v, f, o):
    """Eq (1) at rest in ẑ for a constant v: ẑ_ss = sgn(v)·g(v) (rad), 0 at v = 0."""
    return 0.0 if v == 0.0 else math.copysign(g(v, f, o), v)


@njit
def gain(P, v):
    """K = F̃(v) + η as a torque (N·m), eq (11)."""
    return bound_torque(v, P, P_BOUND) + P[P_ETA]


@njit
def layer(P, K):
    """Boundary layer φ, widened to max(φ, c·T·K/J_law) when sampling-aware."""
    if P[P_SAMPLING_AWARE] != 0.0:
        return max(P[P_PHI], P[P_C] * P[P_DT] * K / P[P_J])
    return P[P_PHI]


@njit
def _sat(x):
    return min(max(x, -1.0), 1.0)


@njit
def robust(P, s, s_c, v, work):
    """The robust part as a torque (N·m): −K·sat(s/φ) (11), −K·sat((s+s_c)/φ) (15) or K_f(s, s_c) (17);
    ``work``: :data:`N_WORK` floats of scratch (the fuzzy inference's)."""
    law = P[P_LAW]
    if law == FSMC:
        in_mf = P[P_IN_MF : P_IN_MF + 9].reshape(3, 3)
        out_mf = P[P_OUT_MF : P_OUT_MF + 15].reshape(5, 3)
        x1, x2 = s / P[P_S_SCALE], s_c / P[P_SC_SCALE]
        return P[P_OUT_SCALE] * centroid_into(x1, x2, in_mf, out_mf, RULES, work)
    K = gain(P, v)
    if law == SMC:
        return -K * _sat(s / layer(P, K))
    return -K * _sat((s + s_c) / layer(P, K))


@njit
def law_step(P, X, t, theta, omega, r_theta, r_omega, r_alpha, steps, out, work):
    """One sample k of the law (eqs 8-11, 14-15, 17): out = (torque, s, s_c, u_eq, u_sw); X advanced to k + 1;
    ``work``: :data:`N_WORK` floats of scratch, allocated once by the caller.

    ``steps`` periods since the previous sample (ξ's trapezoid and ẑ's hold span steps·T). Returns :data:`OK`,
    or :data:`BAD_INPUT` (out[0] = the index in :data:`INPUT_LABELS`) / :data:`BAD_TORQUE` (out[0] = u), X
    untouched.
    """
    values = (t, theta, omega, r_theta, r_omega, r_alpha)
    for i in range(6):
        if not math.isfinite(values[i]):
            out[0] = i
            return BAD_INPUT
    lam, J, dt = P[P_LAM], P[P_J], P[P_DT]
    e = theta - r_theta
    ed = omega - r_omega
    xi = X[XI]
    if not math.isnan(X[E_PREV]):
        xi += 0.5 * dt * steps * (X[E_PREV] + e)
    s = ed + 2.0 * lam * e + lam * lam * xi
    s_c = ed - lam * lam * xi
    v_f = omega if P[P_MODE] == OBSERVER else r_omega
    z = X[Z_HAT]
    f_hat = 0.0 if P[P_MODE] == NONE else hold_average(z, v_f, dt, P, P_NOMINAL)[2]
    u_eq = f_hat + J * (r_alpha - 3.0 * lam * lam * e - 3.0 * lam * ed - lam * lam * lam * xi)
    u_sw = robust(P, s, s_c, r_omega if P[P_BOUND_ON_REF] != 0.0 else omega, work)
    u = u_eq + u_sw
    if not math.isfinite(u):
        out[0] = u
        return BAD_TORQUE
    limit = P[P_MAX_TORQUE]
    out[0] = min(max(u, -limit), limit)
    out[1], out[2], out[3], out[4] = s, s_c, u_eq, u_sw
    X[XI], X[E_PREV] = xi, e
    X[Z_HAT] = hold_average(z, v_f, dt * steps, P, P_NOMINAL)[0]
    return OK


def pack(law: str, config: ControllerConfig, default_c: float) -> np.ndarray:
    """The parameter vector of law ``law`` under ``config``: gains, readings and options resolved as the
    chapter's §6 and eqs (10)-(11), (15), (17); ``default_c`` the law's sampling constant c."""
    P = np.zeros(N_P)
    c = config.sampling_c if config.sampling_c is not None else default_c
    J = config.law_inertia
    P[P_LAW], P[P_MODE] = LAW_CODES[law], MODES[config.friction_estimate_for(law)]
    P[P_DT], P[P_LAM], P[P_J], P[P_MAX_TORQUE] = config.dt, config.lam, J, config.max_torque
    P[P_ETA], P[P_PHI], P[P_C] = config.eta_torque, config.phi, c
    P[P_SAMPLING_AWARE], P[P_BOUND_ON_REF] = (
        float(config.sampling_aware),
        float(config.bound_velocity == "reference"),
    )
    s_scale, sc_scale = config.fuzzy_s_scale, config.fuzzy_sc_scale
    if config.sampling_aware:  # the input scales widened like the boundary layer: S_eff = max(S, c·T·K_out/J_law)
        floor = c * config.dt * config.fuzzy_out_scale / J
        s_scale, sc_scale = max(s_scale, floor), max(sc_scale, floor)
    P[P_S_SCALE], P[P_SC_SCALE], P[P_OUT_SCALE] = s_scale, sc_scale, config.fuzzy_out_scale
    P[P_NOMINAL : P_NOMINAL + 6] = friction_block(config.nominal_params)
    P[P_BOUND : P_BOUND + 6] = friction_block(config.bound_params)
    P[P_IN_MF : P_IN_MF + 9] = np.asarray(config.fuzzy_input_mf, dtype=float).ravel()
    P[P_OUT_MF : P_OUT_MF + 15] = np.asarray(config.fuzzy_output_mf, dtype=float).ravel()
    return P


def failure(law: str, status: int, value: float, inputs: tuple[float, ...]) -> str:
    """The message of a sample :func:`law_step` refused (``status``, ``value`` its out[0], ``inputs`` the
    sample's (t, θ, ω, θ_r, θ̇_r, θ̈_r))."""
    if status == BAD_INPUT:
        i = int(value)
        return f"{law}: {INPUT_LABELS[i]} must be finite, got {float(inputs[i])!r}"
    return f"torque must be finite, got {float(value)!r}"
