"""The plant run backwards over a recorded speed: the torque disturbance each sample period needs, eqs (1)-(5).

A recorded run gives, per period [t_k, t_{k+1}), the torque u_k that was applied and the speeds ω_k, ω_{k+1} the
axis had at its ends. :func:`disturbance_path` finds, period by period, the constant torque w_k that, added to
u_k, takes the plant (:func:`~ballscrew_ros.physics.integrator.advance`, the same steps and step-size memory as
:class:`~ballscrew_ros.physics.axis.BallScrewPlant`) from (ω_k, z_k) to ω_{k+1}, and carries the bristle state z
along that step. On the true parameters the w_k are the plant's own disturbance draws, white (0 without one);
on wrong ones they take up what the model misses, so Σw² is a prediction-error criterion that, unlike the open-loop
simulation error, a disturbance does not bias. The speed ω_{k+1} grows with the torque, so each w_k is a
one-dimensional root (secant steps, kept within a bracket). Compiled with :data:`~ballscrew_ros.physics.jit.njit`.
"""

from __future__ import annotations

import math

import numpy as np

from ballscrew_ros.physics import integrator
from ballscrew_ros.physics.jit import njit
from ballscrew_ros.physics.stepping import inline

ITERATIONS = 40
"""Most secant steps per period."""


@njit
def _end_speed(v, z, u, dt, p, tol, vw, h, s, u_prev, h_jump_factor, stats):
    h_jump = integrator.jump_step(u - u_prev, tol, p, h_jump_factor)
    return integrator.advance(0.0, v, z, u, dt, p, tol, vw, h, s, h_jump, stats)


@inline
def _narrow(lo, hi, x, fx):
    """The bracket [lo, hi] (f(lo) < 0 < f(hi)) narrowed by the trial x with f(x) = fx."""
    if fx < 0.0 and x > lo:
        lo = x
    if fx > 0.0 and x < hi:
        hi = x
    return lo, hi


@njit
def disturbance_path(omega, torque, dt, p, z0, tol, vw, h_jump_factor, w_scale):
    """w_k (N·m) for k = 0..n−2 with advance(ω_k, z_k, torque_k + w_k, dt) ending at ω_{k+1}, and the z_k
    (n values) it carries; ``p`` the packed parameters (:func:`~ballscrew_ros.physics.integrator.pack_params`),
    ``w_scale`` the size of the first trial step (N·m). Returns (w, z, gain, found, ok): ``gain`` the slope
    ∂ω_{k+1}/∂w at w_k (over a step of ``w_scale``), ``found`` whether the period found its root within
    :data:`ITERATIONS` steps (else its w is the best found), ``ok`` whether all did."""
    n = omega.shape[0]
    w = np.zeros(n - 1)
    gain = np.zeros(n - 1)
    found = np.ones(n - 1, dtype=np.bool_)
    zs = np.empty(n)
    zs[0] = z0
    stats = np.zeros(integrator.N_STATS, dtype=np.int64)
    z = z0
    h = 1e-3
    s = 0.0
    u_prev = math.nan
    ok = True
    for k in range(n - 1):
        v0, target, u = omega[k], omega[k + 1], torque[k]
        scale = abs(target) + abs(v0) + 1e-300
        a = 0.0
        ra = _end_speed(v0, z, u, dt, p, tol, vw, h, s, u_prev, h_jump_factor, stats)
        fa = ra[1] - target
        best, fbest, rbest = a, fa, ra
        if abs(fa) > 1e-13 * scale:
            b = w_scale if fa < 0.0 else -w_scale
            rb = _end_speed(v0, z, u + b, dt, p, tol, vw, h, s, u_prev, h_jump_factor, stats)
            fb = rb[1] - target
            lo, hi = _narrow(-math.inf, math.inf, a, fa)  # the bracket: f(lo) < 0 < f(hi)
            lo, hi = _narrow(lo, hi, b, fb)
            if abs(fb) < abs(fbest):
                best, fbest, rbest = b, fb, rb
            for _ in range(ITERATIONS):
                if abs(fbest) <= 1e-13 * scale:
                    break
                c = b - fb * (b - a) / (fb - fa) if fb != fa else 2.0 * b - a
                if math.isfinite(lo) and math.isfinite(hi) and not (lo < c < hi):
                    c = 0.5 * (lo + hi)  # the secant left the bracket: bisect
                elif not math.isfinite(lo) and c >= hi:
                    c = hi - 2.0 * abs(hi - best) - w_scale
                elif not math.isfinite(hi) and c <= lo:
                    c = lo + 2.0 * abs(lo - best) + w_scale
                rc = _end_speed(v0, z, u + c, dt, p, tol, vw, h, s, u_prev, h_jump_factor, stats)
                fc = rc[1] - target
                lo, hi = _narrow(lo, hi, c, fc)
                if abs(fc) < abs(fbest):
                    best, fbest, rbest = c, fc, rc
                a, fa, b, fb = b, fb, c, fc
            if abs(fbest) > 1e-9 * scale:
                ok = False
                found[k] = False
        # ∂ω_{k+1}/∂w at the root, over a step of w_scale (the secant's last steps are too short to tell it)
        rg = _end_speed(v0, z, u + best + w_scale, dt, p, tol, vw, h, s, u_prev, h_jump_factor, stats)
        gain[k] = (rg[1] - rbest[1]) / w_scale
        w[k] = best
        z, h, s = rbest[2], rbest[3], rbest[4]
        u_prev = u + best
        zs[k + 1] = z
    return w, zs, gain, found, ok


def disturbances(
    omega: np.ndarray,
    torque: np.ndarray,
    dt: float,
    params: np.ndarray,
    z0: float = 0.0,
    w_scale: float = 1e-3,
    tol: float = integrator.DEFAULT_TOL,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """:func:`disturbance_path` on float64 arrays: (w, z, gain, found, ok)."""
    return disturbance_path(
        np.ascontiguousarray(omega, dtype=np.float64),
        np.ascontiguousarray(torque, dtype=np.float64),
        float(dt),
        np.ascontiguousarray(params, dtype=np.float64),
        float(z0),
        float(tol),
        float(integrator.DEFAULT_V_WEIGHT),
        float(integrator.H_JUMP_FACTOR),
        float(w_scale),
    )
