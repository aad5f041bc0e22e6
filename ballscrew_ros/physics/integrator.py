"""Adaptive stiff integrator of the plant, eqs (1)-(5): 3-stage Radau IIA (order 5) with v = 0 events, in numba.

Method, in short:

* State (θ, v, z), v = θ̇. Only (v, z) enter the Newton system; θ is the exact quadrature of the stage
  velocities (θ̇ = v is linear), so a step costs one 6×6 linear solve per Newton iteration.
* Within a step |v| in eq (1) is replaced by s·v with a fixed *mode sign* s (sgn v; at v ≈ 0 the sign of the
  break-away drive u − σ₀z), which makes every step smooth, so Radau keeps its order through stick–slip.
* When v changes sign inside a step the step is shortened to land on v = 0 (Illinois regula falsi on the step
  size); v is set to 0 there and the new mode is picked. A dead band |v| ≤ v_eps (≪ tolerance) keeps the
  stepper from chasing round-off sign flips while the axis sticks, so sticking costs a few long steps.
* Full Newton with the exact Jacobian at every stage; Hairer's embedded error estimate
  (I·γ/h − J)⁻¹(f₀ + Σ eᵢZᵢ/h), measured on θ (absolute ``tol`` in rad) and v (``tol·v_weight`` in rad/s); z is
  left out. Step size: h·0.9·err^(−1/4), factor within [0.2, 8].
* After a torque jump Δu the velocity settles within τ = J/σ₁ ≈ 1.2 µs, so the first step of a hold interval
  after a jump is sized from that time constant (0.3·τ, longer when the transient's travel Δu·τ/σ₁ is far
  below the tolerance) instead of the last step size.

The step control that the two-mass axis shares (a hold interval's steps, the event landing, the error verdict,
rejections) is :mod:`ballscrew_ros.physics.stepping`. Everything runs in one compiled call per hold interval
(:func:`advance`); :func:`replay` runs a whole torque sequence in compiled code. The kernels are compiled with
:data:`ballscrew_ros.physics.jit.njit` (cached on disk where a cache location is writable, :data:`CACHE`).
"""

from __future__ import annotations

import math

import numpy as np

from ballscrew_ros.physics import stepping
from ballscrew_ros.physics.jit import CACHE as CACHE  # re-exported: whether the kernels are cached
from ballscrew_ros.physics.jit import njit

_S6 = math.sqrt(6.0)
# Radau IIA, 3 stages (Hairer & Wanner): nodes, coefficients, embedded error weights, real eigenvalue 1/γ.
_C1, _C2 = (4.0 - _S6) / 10.0, (4.0 + _S6) / 10.0
_A = np.array(
    [
        [(88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0, (-2.0 + 3.0 * _S6) / 225.0],
        [(296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0, (-2.0 - 3.0 * _S6) / 225.0],
        [(16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0],
    ]
)
_E = np.array([-13.0 - 7.0 * _S6, -13.0 + 7.0 * _S6, -1.0]) / 3.0
_MU = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)

# stats indices
ACCEPTED, REJECTED, EVENTS, NEWTON_ITERATIONS, NEWTON_FAILURES = range(5)
N_STATS = 5
S_FIELDS = ("theta", "omega", "z", "delta", "w", "h", "s", "c", "u_prev", "t")
"""A plant's stepping state in one vector (``save``/``load``): θ, then the integrator's y = (ω, z[, δ, ẋ_t]), its
last step size h, mode s and contact c, the previous torque and the plant's time."""

DEFAULT_TOL = 1e-11
"""Absolute local error tolerance on θ (rad): worst 0.015 nm of travel on the replay fixtures (3e-10 fails)."""
DEFAULT_V_WEIGHT = 1e5
"""Velocity tolerance = tol·v_weight (rad/s): the ~10 µs time scale relating velocity and angle errors."""

H_JUMP_FACTOR = 0.3
"""First step after a torque change = H_JUMP_FACTOR·J/σ₁ (the velocity transient's time constant)."""


@njit
def _rhs(v, z, u, s, p):
    """Eqs (1)-(5) with |v| → s·v: returns (v̇, ż). p = (σ₀, σ₁, σ₂, F_C, F_S, v_s, J)."""
    s0, s1, s2, fc, fs, vs, J = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    q = v / vs
    gs = fc + (fs - fc) * math.exp(-q * q)  # σ₀·g(v), eq (3)
    zd = v - s * v * z * s0 / gs  # eq (1)
    F = s0 * z + s1 * zd + s2 * v  # eq (2)
    return (u - F) / J, zd


@njit
def _jac(v, z, s, p):
    """Exact Jacobian of (v̇, ż) with respect to (v, z) in mode s: (dv̇/dv, dv̇/dz, dż/dv, dż/dz)."""
    s0, s1, s2, fc, fs, vs, J = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    q = v / vs
    ex = math.exp(-q * q)
    gs = fc + (fs - fc) * ex
    dgs = (fs - fc) * ex * (-2.0 * q / vs)
    dzd_dv = 1.0 - s * s0 * z * (gs - v * dgs) / (gs * gs)
    dzd_dz = -s * v * s0 / gs
    return -(s1 * dzd_dv + s2) / J, -(s0 + s1 * dzd_dz) / J, dzd_dv, dzd_dz


@njit
def _solve(M, b, n):
    """Solve M·x = b in place (b ← x) by Gaussian elimination with partial pivoting; False if singular."""
    for k in range(n):
        piv = k
        big = abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                piv = i
        if big == 0.0:
            return False
        if piv != k:
            for j in range(n):
                M[k, j], M[piv, j] = M[piv, j], M[k, j]
            b[k], b[piv] = b[piv], b[k]
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            f = M[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    M[i, j] -= f * M[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, n):
            acc -= M[k, j] * b[j]
        b[k] = acc / M[k, k]
    return True


@njit
def _radau_step(v0, z0, u, s, h, p, A, Z, M, b, F, tol, vw, stats):
    """One Radau IIA step of size h in mode s; stage increments in Z (3×2). Returns Newton success."""
    ztol = tol
    for i in range(3):
        Z[i, 0] = 0.0
        Z[i, 1] = 0.0
    for _it in range(10):
        stats[3] += 1
        # residual R_i = Z_i − h Σ_j a_ij f(Y_j) and Newton matrix I − h (a_ij J_j)
        for j in range(3):
            vj = v0 + Z[j, 0]
            zj = z0 + Z[j, 1]
            F[j, 0], F[j, 1] = _rhs(vj, zj, u, s, p)
            a11, a12, a21, a22 = _jac(vj, zj, s, p)
            for i in range(3):
                ha = h * A[i, j]
                M[2 * i, 2 * j] = -ha * a11
                M[2 * i, 2 * j + 1] = -ha * a12
                M[2 * i + 1, 2 * j] = -ha * a21
                M[2 * i + 1, 2 * j + 1] = -ha * a22
        for i in range(6):
            M[i, i] += 1.0
        for i in range(3):
            r0 = Z[i, 0]
            r1 = Z[i, 1]
            for j in range(3):
                r0 -= h * A[i, j] * F[j, 0]
                r1 -= h * A[i, j] * F[j, 1]
            b[2 * i] = -r0
            b[2 * i + 1] = -r1
        if not _solve(M, b, 6):
            break
        dn = 0.0
        for i in range(3):
            Z[i, 0] += b[2 * i]
            Z[i, 1] += b[2 * i + 1]
            dn = max(dn, abs(b[2 * i]) / (tol * vw), abs(b[2 * i + 1]) / ztol)
        if not math.isfinite(dn):
            break
        if dn < 1e-3:
            return True
    stats[4] += 1
    return False


@njit
def _error_norm(v0, z0, u, s, h, p, Z, E, mu, tol, vw):
    """Hairer's embedded error estimate (I·μ/h − J₀)⁻¹(f₀ + Σ Eᵢ Zᵢ / h) on (θ, v), scaled by the tolerances."""
    a11, a12, a21, a22 = _jac(v0, z0, s, p)
    f0v, f0z = _rhs(v0, z0, u, s, p)
    # θ-increments of the stages: Zθ_i = h Σ_j a_ij v_j is not needed: Σ E_i Zθ_i is formed from the v stages
    rv = f0v
    rz = f0z
    for i in range(3):
        rv += E[i] * Z[i, 0] / h
        rz += E[i] * Z[i, 1] / h
    m = mu / h
    det = (m - a11) * (m - a22) - a12 * a21
    ev = ((m - a22) * rv + a12 * rz) / det
    return abs(ev) / (tol * vw), ev, m


@njit
def _theta_increments(v0, h, A, Z, out):
    for i in range(3):
        acc = 0.0
        for j in range(3):
            acc += A[i, j] * (v0 + Z[j, 0])
        out[i] = h * acc


@njit
def _mode(v, z, u, s_prev, p, v_eps):
    """Mode sign s: sgn v outside the dead band, else the sign of the drive u − σ₀z at rest (eq 2 at v = 0)."""
    if v > v_eps:
        return 1.0
    if v < -v_eps:
        return -1.0
    drive = u - p[0] * z
    if drive > 0.0:
        return 1.0
    if drive < 0.0:
        return -1.0
    return s_prev


@njit
def _full_error(v0, z0, u, s, h, p, A, Z, E, mu, tol, vw, zth):
    """Scaled error norm on θ and v of a converged step."""
    errv, ev, m = _error_norm(v0, z0, u, s, h, p, Z, E, mu, tol, vw)
    _theta_increments(v0, h, A, Z, zth)
    rth = v0
    for i in range(3):
        rth += E[i] * zth[i] / h
    eth = (rth + ev) / m
    return max(errv, abs(eth) / tol)


@njit
def advance(theta, v, z, u, dt, p, tol, vw, h, s, h_jump, stats):
    """Advance (θ, v, z) over a zero-order hold of torque u for dt seconds.

    Returns (θ, v, z, h_next, s, ok). ``h`` is the step size to try first, ``s`` the previous mode sign,
    ``stats`` an int64 array accumulating (accepted, rejected, events, Newton iterations, Newton failures).
    """
    A = _A
    E = _E
    mu = _MU
    Z = np.empty((3, 2))
    Zt = np.empty((3, 2))
    M = np.empty((6, 6))
    b = np.empty(6)
    Fb = np.empty((3, 2))
    zth = np.empty(3)
    v_eps = 1e-4 * tol * vw
    t = 0.0
    h = h_keep = stepping.first_step(h, h_jump, dt)
    for _ in range(200000):
        if t >= dt:
            return theta, v, z, h_keep, s, True
        hs, last = stepping.clip_step(t, h, dt)
        s = _mode(v, z, u, s, p, v_eps)
        if not _radau_step(v, z, u, s, hs, p, A, Z, M, b, Fb, tol, vw, stats):
            h = 0.25 * hs
            if stepping.underflow(h, stats):
                return theta, v, z, h_keep, s, False
            continue
        v_end = v + Z[2, 0]
        event = False
        if s * v_end < -v_eps:
            if s * v <= v_eps:
                # started at rest but moved against the chosen mode: the other mode applies
                s2 = -s
                if (
                    _radau_step(v, z, u, s2, hs, p, A, Z, M, b, Fb, tol, vw, stats)
                    and s2 * (v + Z[2, 0]) >= -v_eps
                ):
                    s = s2
                    v_end = v + Z[2, 0]
                else:
                    h = 0.5 * hs
                    if stepping.underflow(h, stats):
                        return theta, v, z, h_keep, s, False
                    continue
            else:
                # land on v = 0: Illinois regula falsi on the step size
                a_h, fa = 0.0, s * v
                b_h, fb = hs, s * v_end
                side = 0
                found = False
                for _k in range(60):
                    hr = stepping.secant(a_h, fa, b_h, fb)
                    if not _radau_step(v, z, u, s, hr, p, A, Zt, M, b, Fb, tol, vw, stats):
                        break
                    fr = s * (v + Zt[2, 0])
                    if stepping.landed(fr, v_eps, a_h, b_h, hs):
                        found = True
                        hs = hr
                        for i in range(3):
                            Z[i, 0] = Zt[i, 0]
                            Z[i, 1] = Zt[i, 1]
                        break
                    a_h, fa, b_h, fb, side = stepping.illinois(a_h, fa, b_h, fb, side, hr, fr)
                if not found:
                    h = 0.5 * hs
                    if stepping.underflow(h, stats):
                        return theta, v, z, h_keep, s, False
                    continue
                event = True
                last = False
        err = _full_error(v, z, u, s, hs, p, A, Z, E, mu, tol, vw, zth)
        fac, h_retry, ok = stepping.step_control(err, hs, stats)
        if not ok:
            h = h_retry
            if h < stepping.H_MIN and math.isfinite(err):  # (a non-finite error only shrinks the step)
                return theta, v, z, h_keep, s, False
            continue
        # accept
        stats[0] += 1
        _theta_increments(v, hs, A, Z, zth)
        theta += zth[2]
        z += Z[2, 1]
        if event:
            stats[2] += 1
            v = 0.0
            t += hs
            h = max(h, hs)  # the landing was an event, not a step-size verdict
            continue
        v += Z[2, 0]
        t, h, h_keep = stepping.next_time(t, hs, h, h_keep, fac, last, dt)
    return theta, v, z, h_keep, s, False


@njit
def jump_step(du, tol, p, factor):
    """First step after a torque change du: factor·J/σ₁, longer when the transient's travel |du|·J/σ₁² ≪ tol."""
    tau = p[6] / max(p[1], 1e-300)
    if du != du:  # NaN: no previous torque
        return factor * tau
    travel = abs(du) * tau / max(p[1], 1e-300)
    if travel == 0.0:  # no jump (or one too small to move the axis by a double)
        return 0.0
    return factor * tau * max(1.0, (tol / travel) ** 0.2)


@njit
def replay(torques, dt, y0, p, tol, vw, h_jump_factor):
    """Run a zero-order-hold torque sequence in compiled code; returns states (len+1, 3) and stats (N_STATS,)."""
    n = torques.shape[0]
    out = np.empty((n + 1, 3))
    out[0, 0], out[0, 1], out[0, 2] = y0[0], y0[1], y0[2]
    stats = np.zeros(N_STATS, dtype=np.int64)
    theta, v, z = y0[0], y0[1], y0[2]
    h = dt
    s = 0.0
    u_prev = math.nan
    for k in range(n):
        u = torques[k]
        h_jump = jump_step(u - u_prev, tol, p, h_jump_factor)
        theta, v, z, h, s, ok = advance(theta, v, z, u, dt, p, tol, vw, h, s, h_jump, stats)
        if not ok:
            raise RuntimeError("plant integrator failed (step size underflow)")
        u_prev = u
        out[k + 1, 0], out[k + 1, 1], out[k + 1, 2] = theta, v, z
    return out, stats


def pack_params(friction, mechanics) -> np.ndarray:
    """(σ₀, σ₁, σ₂, F_C, F_S, v_s, J) as the float64 array the kernels take."""
    f = friction
    return np.array([f.sigma0, f.sigma1, f.sigma2, f.Fc, f.Fs, f.vs, mechanics.J], dtype=np.float64)
