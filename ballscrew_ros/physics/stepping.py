"""Step-control pieces shared by the rigid and the two-mass integrators (:mod:`ballscrew_ros.physics.integrator`,
:mod:`ballscrew_ros.physics.twomass`): the steps of a hold interval, the Illinois regula falsi that lands a step on
an event, the step-size control on the error estimate, the count of a rejected step. Compiled with
:data:`inline` (inlined into the calling kernel).
"""

from __future__ import annotations

import math

import numba

from ballscrew_ros.physics.jit import CACHE

inline = numba.njit(cache=CACHE, fastmath=False, nogil=True, inline="always")
"""As :data:`~ballscrew_ros.physics.jit.njit`, and inlined into the calling kernel (the stepping loops' pieces)."""

H_MIN = 1e-15
"""Smallest step size (s) retried: below it the integration fails (step size underflow)."""


@inline
def first_step(h, h_jump, dt):
    """First step of a hold interval dt: the last step size h, at most h_jump after a torque change (h_jump > 0),
    within [1e-12 s, dt]."""
    h = min(h, h_jump) if h_jump > 0.0 else h
    return min(max(h, 1e-12), dt)


@inline
def clip_step(t, h, dt):
    """(step, last): the step h from t, or the rest of the interval if it would end within round-off of dt."""
    if t + h >= dt * (1.0 - 1e-12):
        return dt - t, True
    return h, False


@inline
def next_time(t, hs, h, h_keep, fac, last, dt):
    """(t, h, h_keep) after an accepted step hs with step factor fac. A step clipped to the interval's end says
    little about the natural step size: h_keep, the next interval's first try, is then h unless hs ≥ h."""
    if last:
        return dt, h, h if hs < h else hs * fac
    return t + hs, hs * fac, h_keep


@inline
def secant(a_h, fa, b_h, fb):
    """Regula falsi point of the event bracket [a_h, b_h] (values fa > 0 > fb); the midpoint if it is outside."""
    hr = a_h + (b_h - a_h) * fa / (fa - fb)
    return hr if a_h < hr < b_h else 0.5 * (a_h + b_h)


@inline
def landed(fr, f_eps, a_h, b_h, hs):
    """Whether the trial's event value fr is within f_eps of 0 or the bracket has shrunk to round-off of hs."""
    return abs(fr) <= f_eps or (b_h - a_h) < 1e-13 * hs


@inline
def illinois(a_h, fa, b_h, fb, side, hr, fr):
    """Illinois update of the bracket by the trial (hr, fr): (a_h, fa, b_h, fb, side); the end kept twice in a
    row has its value halved."""
    if fr > 0.0:
        return hr, fr, b_h, 0.5 * fb if side == 1 else fb, 1
    return a_h, 0.5 * fa if side == -1 else fa, hr, fr, -1


@inline
def underflow(h, stats):
    """Count a rejected step (stats[1], :data:`integrator.REJECTED`); whether its retry size h is below H_MIN."""
    stats[1] += 1
    return h < H_MIN


@inline
def step_control(err, hs, stats):
    """Verdict on a step of size hs with scaled error err: (fac, h, ok). ok: accepted, and the next step is
    hs·fac (fac = 0.9·err^(−1/4) within [0.2, 8]); else rejected (counted), retried with h (0.25·hs if err is not
    finite)."""
    if not math.isfinite(err):
        stats[1] += 1
        return 0.0, 0.25 * hs, False
    fac = 8.0 if err == 0.0 else min(8.0, max(0.2, 0.9 * err**-0.25))
    if err > 1.0:
        stats[1] += 1
        return fac, hs * min(fac, 0.7), False
    return fac, 0.0, True
