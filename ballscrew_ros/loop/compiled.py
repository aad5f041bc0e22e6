"""The offline closed loop in one compiled function: per sample k, the reading (encoder quantization, motor or
table feedback), the law (:func:`~ballscrew_ros.control.kernel.law_step`), the plant's step (the rigid axis'
:func:`~ballscrew_ros.physics.integrator.advance` or the two-mass axis' :func:`~ballscrew_ros.physics.twomass.
advance`) and the recording, with the reference given as arrays up front.

It is the loop of :func:`ballscrew_ros.loop.sim.simulate` statement for statement (the same kernels, the same
arithmetic in the same order), so both give identical arrays (test/test_compiled_loop.py); ``simulate`` runs it
whenever the law is one of the kernel's.
"""

from __future__ import annotations

import math

import numpy as np

from ballscrew_ros.control import kernel
from ballscrew_ros.physics import integrator, twomass
from ballscrew_ros.physics.jit import njit

DONE, DIVERGED, LAW_FAILED, PLANT_FAILED = range(4)
"""How :func:`closed_loop` ended (``fail[1]``)."""


@njit
def quantize(x, q):
    """:func:`ballscrew_ros.physics.encoder.quantize` for q ≥ 0 (0: the ideal reading)."""
    if q == 0.0:
        return x
    return q * np.rint(x / q) + 0.0  # + 0.0: a count of −0 is +0 rad, as Python's round gives the int 0


@njit
def closed_loop(P, X, R, t0, dt, two_mass, table_fb, q, limit, l_p, p, qc, tol, S, stats, log, out, table, fail):
    """Run the law ``P``/``X`` against the plant state ``S`` over the reference samples ``R`` (3 × n: θ_r, θ̇_r,
    θ̈_r at t_k = t0 + k·dt), recording into ``out`` (12 × n, the rows of ``simulate``) and, on a two-mass axis,
    ``table`` (2 × n: x_t, ẋ_t). ``fail`` = (k, how it ended, the values its message names); X and S are left as
    the run left them."""
    n = R.shape[1]
    u5, work = np.zeros(5), np.empty(kernel.N_WORK)
    vw, h_factor = integrator.DEFAULT_V_WEIGHT, integrator.H_JUMP_FACTOR
    y = S[1:5].copy()
    theta, h, s, c, u_prev, t_plant = S[0], S[5], S[6], S[7], S[8], S[9]
    fail[0], fail[1] = n, DONE
    for k in range(n):
        t = t0 + k * dt
        omega, z = y[0], y[1]
        theta_f, omega_f = theta, omega
        x_t, v_t = 0.0, 0.0
        if two_mass:
            x_t, v_t = l_p * theta - y[2], y[3]
            table[0, k], table[1, k] = x_t, v_t
            if table_fb:
                theta_f, omega_f = x_t / l_p, v_t / l_p
        r_theta, r_omega, r_alpha = R[0, k], R[1, k], R[2, k]
        e = theta_f - r_theta
        if not (math.isfinite(theta_f) and math.isfinite(omega_f)) or abs(e) > limit:
            fail[0], fail[1], fail[2], fail[3] = k, DIVERGED, theta_f, e
            break
        # on the table, its scale as the plant node publishes it (loop/feedback.py); else the encoder
        theta_m = quantize(x_t, l_p * q) / l_p if two_mass and table_fb else quantize(theta_f, q)
        status = kernel.law_step(P, X, t, theta_m, omega_f, r_theta, r_omega, r_alpha, 1, u5, work)
        if status != kernel.OK:
            fail[0], fail[1], fail[2], fail[3], fail[4], fail[5] = k, LAW_FAILED, status, u5[0], theta_m, omega_f
            break
        u = u5[0]
        h_jump = integrator.jump_step(u - u_prev, tol, p, h_factor)
        if two_mass:
            theta_new, h, s, c, ok = twomass.advance(theta, y, u, dt, p, qc, tol, vw, h, s, c, h_jump, stats, log)
        else:
            theta_new, y[0], y[1], h, s, ok = integrator.advance(theta, y[0], y[1], u, dt, p, tol, vw, h, s,
                                                                 h_jump, stats)  # fmt: skip
        if not ok:
            fail[0], fail[1], fail[2], fail[3] = k, PLANT_FAILED, u, t_plant
            break
        row = (t, theta, omega, r_theta, r_omega, u, u5[1], u5[2], u5[3], u5[4], z, theta_m)
        for i in range(12):
            out[i, k] = row[i]
        theta, u_prev = theta_new, u
        t_plant += dt
    S[1:5] = y
    S[0], S[5], S[6], S[7], S[8], S[9] = theta, h, s, c, u_prev, t_plant
