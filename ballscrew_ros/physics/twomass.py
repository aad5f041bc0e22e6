"""Compiled integrator of the two-mass axis with backlash (:mod:`ballscrew_ros.physics.backlash`), in numba.

The same method as :mod:`ballscrew_ros.physics.integrator` (3-stage Radau IIA, order 5, step-size control,
events), whose pieces it reuses: the LuGre right-hand side and Jacobian of eqs (1)-(3) (with J → J_rot and the
contact force moved into the torque), the Radau coefficients, the linear solver, the friction mode sign, the first
step after a torque jump, and the step control of :mod:`ballscrew_ros.physics.stepping` (a hold interval's steps,
the event landing, the error verdict, rejections). What is new is the coupling, with y = (v, z, δ, w):

* screw: J_rot·v̇ + F(v, z) = u − l_p·F_c;  table: m·ẇ = F_c − c_t·w;  δ̇ = l_p·v − w (δ = l_p·θ − x_t);
* F_c = 0 in the gap (contact mode c = 0), k_a·(δ − b₊) + c_a·δ̇ ahead (c = +1), k_a·(δ + b₋) + c_a·δ̇
  behind (c = −1). θ is the exact quadrature of the stage velocities and the (δ, w) stage equations are linear,
  so Newton runs on the screw's (v, z) stages alone, 6 unknowns as for the rigid axis
  (:mod:`ballscrew_ros.physics.twomass_stage`).
* Within a step both modes (friction sign s, contact c) are frozen, so each step is smooth. A step that crosses
  v = 0 or a gap edge is shortened to land on it (Illinois regula falsi on the step size, on the first of the two
  event functions to cross), where v is set to 0 or δ to the edge exactly and the new modes are picked: at an
  edge, contact if δ̇ points out of the gap (if δ̇ = 0, if the gap's relative acceleration does).
* Error norm on θ (tol, rad), v (tol·v_weight), δ (DELTA_WEIGHT·tol·l_p, m) and w (tol·l_p/TABLE_SPEED_TIME, m/s:
  a tenth of l_p·tol·v_weight, as the free table keeps its speed error); z left out.
* After a contact event the first step is sized as after a torque jump of l_p·c_a·δ̇ (the damper's force
  switching on or off).

``q`` = (l_p, m, k_a, c_a, c_t, b₊, b₋, has_gap); ``p`` = :func:`integrator.pack_params` with p[6] = J_rot.
"""

from __future__ import annotations

import math

import numpy as np

from ballscrew_ros.physics import stepping
from ballscrew_ros.physics.integrator import H_JUMP_FACTOR, _mode, _rhs, jump_step
from ballscrew_ros.physics.jit import njit
from ballscrew_ros.physics.twomass_stage import TABLE_SPEED_TIME, _contact, _error, _radau_step

CONTACTS = 5
"""Index in the stats array of the contact events (gap edges); 0-4 are those of :mod:`integrator`."""
N_STATS = 6
_EPS = 1e-4
"""Event dead band in units of the tolerances (as the integrator's v_eps = 1e-4·tol·v_weight)."""


@njit
def _contact_mode(y, u, s, c_prev, p, q, d_eps):
    """Contact mode at δ: +1 / −1 beyond an edge, 0 inside; at an edge, where δ̇ (or the gap's δ̈) points."""
    if q[7] == 0.0:
        return 1.0  # no gap: one force law k_a·δ + c_a·δ̇ throughout
    d, bp, bm = y[2], q[5], q[6]
    if d > bp + d_eps:
        return 1.0
    if d < -bm - d_eps:
        return -1.0
    if -bm + d_eps < d < bp - d_eps:
        return 0.0
    lp = q[0]
    dd = lp * y[0] - y[3]
    if dd == 0.0:  # at rest on the edge: the relative acceleration with F_c = 0 decides
        vdot, _ = _rhs(y[0], y[1], u, s, p)
        dd = lp * vdot + q[4] * y[3] / q[1]
    if d >= bp - d_eps:
        return 1.0 if dd > 0.0 else 0.0
    return -1.0 if dd < 0.0 else 0.0


@njit
def _g(v, d, s, c, moving, q, sc):
    """Event value at (v, δ) in tolerance units: > 0 inside the modes (s, c), < −_EPS once v = 0 or an edge is
    crossed (the smaller of the two, so its first zero along a step is the first crossing)."""
    g = s * v / sc[0] if moving else math.inf
    if q[7] != 0.0:
        if c > 0:
            gc = d - q[5]
        elif c < 0:
            gc = -q[6] - d
        else:
            gc = min(q[5] - d, d + q[6])
        g = min(g, gc / sc[2])
    return g


@njit
def advance(theta, y, u, dt, p, q, tol, vw, h, s, c, h_jump, stats, log):
    """Advance θ and y = (v, z, δ, w) (in place) over a zero-order hold of torque u for dt seconds.

    Returns (θ, h_next, s, c, ok); ``stats`` accumulates (accepted, rejected, v = 0 events, Newton iterations,
    Newton failures, contact events). Contact event n (counted in stats) is written to row n of ``log`` while it
    has rows: (time from the hold's start, δ where the step landed before it is set to the edge, the edge).
    """
    Z = np.empty((3, 4))
    Zt = np.empty((3, 4))
    M = np.empty((6, 6))
    b = np.empty(6)
    F = np.empty((3, 2))
    W3 = np.empty((3, 11))
    T = np.empty((4, 3, 3))
    e4 = np.empty(4)
    zth = np.empty(3)
    sc = np.array([tol * vw, tol, tol * q[0], tol * q[0] / TABLE_SPEED_TIME])
    v_eps = _EPS * sc[0]
    d_eps = _EPS * sc[2]
    t = 0.0
    h = h_keep = stepping.first_step(h, h_jump, dt)
    for _ in range(200000):
        if t >= dt:
            return theta, h_keep, s, c, True
        hs, last = stepping.clip_step(t, h, dt)
        c = _contact_mode(y, u, s, c, p, q, d_eps)
        fc, _, _ = _contact(y[2], q[0] * y[0] - y[3], c, q)
        s = _mode(y[0], y[1], u - q[0] * fc, s, p, v_eps)
        if not _radau_step(y, u, s, c, hs, p, q, Z, M, b, F, W3, T, sc, stats):
            h = 0.25 * hs
            if stepping.underflow(h, stats):
                return theta, h_keep, s, c, False
            continue
        moving = s * y[0] > v_eps
        if not moving and s * (y[0] + Z[2, 0]) < -v_eps:
            # started at rest but moved against the chosen mode: the other mode applies
            if not (
                _radau_step(y, u, -s, c, hs, p, q, Z, M, b, F, W3, T, sc, stats) and s * (y[0] + Z[2, 0]) <= v_eps
            ):
                h = 0.5 * hs
                if stepping.underflow(h, stats):
                    return theta, h_keep, s, c, False
                continue
            s = -s
        event = False
        g_end = _g(y[0] + Z[2, 0], y[2] + Z[2, 2], s, c, moving, q, sc)
        if g_end < -_EPS:
            # land on the first crossing: Illinois regula falsi on the step size
            a_h, fa = 0.0, max(_g(y[0], y[2], s, c, moving, q, sc), 0.0)
            b_h, fb = hs, g_end
            side = 0
            found = False
            for _k in range(60):
                hr = stepping.secant(a_h, fa, b_h, fb)
                if not _radau_step(y, u, s, c, hr, p, q, Zt, M, b, F, W3, T, sc, stats):
                    break
                fr = _g(y[0] + Zt[2, 0], y[2] + Zt[2, 2], s, c, moving, q, sc)
                if stepping.landed(fr, _EPS, a_h, b_h, hs):
                    found = True
                    hs = hr
                    for i in range(3):
                        for r in range(4):
                            Z[i, r] = Zt[i, r]
                    break
                a_h, fa, b_h, fb, side = stepping.illinois(a_h, fa, b_h, fb, side, hr, fr)
            if not found:
                h = 0.5 * hs
                if stepping.underflow(h, stats):
                    return theta, h_keep, s, c, False
                continue
            event = True
            last = False
        err = _error(y, u, s, c, hs, p, q, Z, sc, tol, e4, zth)
        fac, h_retry, ok = stepping.step_control(err, hs, stats)
        if not ok:
            h = h_retry
            if h < stepping.H_MIN and math.isfinite(err):  # (a non-finite error only shrinks the step)
                return theta, h_keep, s, c, False
            continue
        # accept (zth holds the θ increments of the stages, from _error)
        stats[0] += 1
        theta += zth[2]
        if event:
            v_new, d_new = y[0] + Z[2, 0], y[2] + Z[2, 2]
            for r in range(4):
                y[r] += Z[2, r]
            if moving and abs(s * v_new) <= 2.0 * v_eps:
                stats[2] += 1
                y[0] = 0.0
            h = max(h, hs)  # the landing was an event, not a step-size verdict
            if q[7] != 0.0 and (abs(d_new - q[5]) <= 2.0 * d_eps or abs(d_new + q[6]) <= 2.0 * d_eps):
                edge = q[5] if abs(d_new - q[5]) <= 2.0 * d_eps else -q[6]
                if stats[5] < log.shape[0]:
                    log[stats[5], 0], log[stats[5], 1], log[stats[5], 2] = t + hs, d_new, edge
                stats[5] += 1
                y[2] = edge
                # the damper's force c_a·δ̇ switches on or off: a torque jump on the screw
                hj = jump_step(q[0] * q[3] * (q[0] * y[0] - y[3]), tol, p, H_JUMP_FACTOR)
                if hj > 0.0:
                    h = min(h, hj)
            t += hs
            continue
        for r in range(4):
            y[r] += Z[2, r]
        t, h, h_keep = stepping.next_time(t, hs, h, h_keep, fac, last, dt)
    return theta, h_keep, s, c, False


@njit
def replay(torques, dt, y0, p, q, tol, vw, h_jump_factor, log):
    """A zero-order-hold torque sequence in compiled code from (θ, v, z, δ, w); returns (len+1, 5) and stats.

    ``log`` rows as :func:`advance`'s, with the time counted from the replay's start."""
    n = torques.shape[0]
    out = np.empty((n + 1, 5))
    for r in range(5):
        out[0, r] = y0[r]
    stats = np.zeros(N_STATS, dtype=np.int64)
    theta = y0[0]
    y = np.empty(4)
    for r in range(4):
        y[r] = y0[r + 1]
    h = dt
    s = 0.0
    c = 0.0
    u_prev = math.nan
    for k in range(n):
        u = torques[k]
        h_jump = jump_step(u - u_prev, tol, p, h_jump_factor)
        n0 = stats[5]
        theta, h, s, c, ok = advance(theta, y, u, dt, p, q, tol, vw, h, s, c, h_jump, stats, log)
        if not ok:
            raise RuntimeError("two-mass integrator failed (step size underflow)")
        for i in range(n0, min(stats[5], log.shape[0])):
            log[i, 0] += k * dt
        u_prev = u
        out[k + 1, 0] = theta
        for r in range(4):
            out[k + 1, r + 1] = y[r]
    return out, stats
