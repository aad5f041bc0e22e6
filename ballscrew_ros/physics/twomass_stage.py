"""One Radau IIA step of the two-mass axis (:mod:`ballscrew_ros.physics.twomass`) and its error estimate.

The contact force, the right-hand side (v̇, ż, δ̇, ẇ) built on the rigid axis' LuGre kernels of
:mod:`ballscrew_ros.physics.integrator`, the condensation of the linear (δ, w) stage equations and Hairer's
embedded error estimate; ``p``, ``q`` and the state y = (v, z, δ, w) as in :mod:`ballscrew_ros.physics.twomass`.
"""

from __future__ import annotations

import math

from ballscrew_ros.physics.integrator import _A, _E, _MU, _jac, _rhs, _solve
from ballscrew_ros.physics.jit import njit

DELTA_WEIGHT = 100.0
"""δ's error tolerance = DELTA_WEIGHT·tol·l_p (m): δ stays far smaller than θ's travel, and its error with it."""
TABLE_SPEED_TIME = 1e-4
"""The table speed's error tolerance is tol·l_p/TABLE_SPEED_TIME (m/s; 1.6e-10 m/s at the default tol), a tenth
of the screw's l_p·tol·v_weight: a free table (c_t = 0, in the gap) keeps the speed error an impact leaves, which
turns into travel error for as long as it coasts (test/test_backlash_coasting.py)."""


@njit
def _contact(d, dd, c, q):
    """Contact force F_c (N) and its partials (∂F_c/∂δ, ∂F_c/∂δ̇) in contact mode c."""
    if c > 0:
        return q[2] * (d - q[5]) + q[3] * dd, q[2], q[3]
    if c < 0:
        return q[2] * (d + q[6]) + q[3] * dd, q[2], q[3]
    return 0.0, 0.0, 0.0


@njit
def _f(v, z, d, w, u, s, c, p, q, out):
    """Right-hand side (v̇, ż, δ̇, ẇ) in modes (s, c) into ``out``."""
    lp = q[0]
    fc, _, _ = _contact(d, lp * v - w, c, q)
    out[0], out[1] = _rhs(v, z, u - lp * fc, s, p)
    out[2] = lp * v - w
    out[3] = (fc - q[4] * w) / q[1]


@njit
def _inv3(Q, out):
    """Inverse of a 3×3 matrix by cofactors (Q = I + O(h): well conditioned)."""
    c00 = Q[1, 1] * Q[2, 2] - Q[1, 2] * Q[2, 1]
    c01 = Q[1, 2] * Q[2, 0] - Q[1, 0] * Q[2, 2]
    c02 = Q[1, 0] * Q[2, 1] - Q[1, 1] * Q[2, 0]
    det = Q[0, 0] * c00 + Q[0, 1] * c01 + Q[0, 2] * c02
    out[0, 0], out[1, 0], out[2, 0] = c00 / det, c01 / det, c02 / det
    out[0, 1] = (Q[0, 2] * Q[2, 1] - Q[0, 1] * Q[2, 2]) / det
    out[1, 1] = (Q[0, 0] * Q[2, 2] - Q[0, 2] * Q[2, 0]) / det
    out[2, 1] = (Q[0, 1] * Q[2, 0] - Q[0, 0] * Q[2, 1]) / det
    out[0, 2] = (Q[0, 1] * Q[1, 2] - Q[0, 2] * Q[1, 1]) / det
    out[1, 2] = (Q[0, 2] * Q[1, 0] - Q[0, 0] * Q[1, 2]) / det
    out[2, 2] = (Q[0, 0] * Q[1, 1] - Q[0, 1] * Q[1, 0]) / det


_A2 = _A @ _A
_A1 = _A.sum(axis=1)


@njit
def _coupling(y, c, h, p, q, W3, T):
    """The stage equations of (δ, w) are linear: solve them for the screw's stage velocities V.

    With H = h·A, B = k·H + c_a·I and Q = I + H·(B + c_t·I)/m: W = a_W + P_W·V with P_W = (l_p/m)·Q⁻¹·H·B, and
    the stages' contact forces are F_c = g + G·V with G = B·(l_p·I − P_W) = l_p·B·Q⁻¹·(I + c_t·H/m) and
    g = k·(δ₀ − e)·1 − B·a_W (e the edge of mode c). Fills W3 = [G | g | P_W | a_W | (l_p/J_rot)·H·G] (3×11);
    T is 4×3×3 scratch.
    """
    A, A2, A1 = _A, _A2, _A1
    lp, m, ct = q[0], q[1], q[4]
    if c == 0.0 and ct == 0.0:  # a free table without guide friction: W = w₀, F_c = 0
        for i in range(3):
            for j in range(11):
                W3[i, j] = 0.0
            W3[i, 7] = y[3]
        return
    kk, ca, e = 0.0, 0.0, 0.0
    if c != 0.0:
        kk, ca = q[2], q[3]
        e = q[5] if c > 0.0 else -q[6]
    HB, Qm, Qi, BQ = T[0], T[1], T[2], T[3]
    k2, kh, ch = kk * h * h, kk * h, (ca + ct) * h
    for i in range(3):
        for j in range(3):
            HB[i, j] = k2 * A2[i, j] + ca * h * A[i, j]
            Qm[i, j] = (k2 * A2[i, j] + ch * A[i, j]) / m
        Qm[i, i] += 1.0
    _inv3(Qm, Qi)
    d0 = kk * (y[2] - e)
    for i in range(3):
        W3[i, 8] = y[3] + d0 / m * h * A1[i]  # scratch: the right-hand side of a_W
    for i in range(3):
        aw = 0.0
        for k in range(3):
            aw += Qi[i, k] * W3[k, 8]
        Qm[i, 0] = aw  # Q is no longer needed: scratch for a_W
        for j in range(3):
            acc, bq = 0.0, ca * Qi[i, j]
            for k in range(3):
                acc += Qi[i, k] * HB[k, j]
                bq += kh * A[i, k] * Qi[k, j]
            W3[i, 4 + j] = lp / m * acc
            BQ[i, j] = bq
    for i in range(3):
        W3[i, 7] = Qm[i, 0]
    for i in range(3):
        g = d0
        for k in range(3):
            g -= (kh * A[i, k] + (ca if i == k else 0.0)) * W3[k, 7]
        W3[i, 3] = g
        for j in range(3):
            acc = BQ[i, j]
            if ct != 0.0:
                for k in range(3):
                    acc += BQ[i, k] * ct * h * A[k, j] / m
            W3[i, j] = lp * acc
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += A[i, k] * W3[k, j]
            W3[i, 8 + j] = lp / p[6] * h * acc


@njit
def _radau_step(y, u, s, c, h, p, q, Z, M, b, F, W3, T, sc, stats):
    """One Radau IIA step of size h in modes (s, c) from y = (v, z, δ, w); stage increments in Z (3×4).

    Newton runs on the screw's (v, z) stages only (6 unknowns, as the rigid axis): (δ, w) follow linearly
    (:func:`_coupling`), which adds (l_p/J_rot)·H·G to the Newton matrix and −l_p·F_c to each stage's torque.
    """
    A = _A
    lp = q[0]
    _coupling(y, c, h, p, q, W3, T)
    for i in range(3):
        Z[i, 0] = 0.0
        Z[i, 1] = 0.0
    for _it in range(10):
        stats[3] += 1
        for j in range(3):
            fc = W3[j, 3]
            for k in range(3):
                fc += W3[j, k] * (y[0] + Z[k, 0])
            vj = y[0] + Z[j, 0]
            zj = y[1] + Z[j, 1]
            F[j, 0], F[j, 1] = _rhs(vj, zj, u - lp * fc, s, p)
            a11, a12, a21, a22 = _jac(vj, zj, s, p)
            for i in range(3):
                ha = h * A[i, j]
                M[2 * i, 2 * j] = -ha * a11 + W3[i, 8 + j]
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
            dn = max(dn, abs(b[2 * i]) / sc[0], abs(b[2 * i + 1]) / sc[1])
        if not math.isfinite(dn):
            break
        if dn < 1e-3:
            for i in range(3):
                w = W3[i, 7]
                for k in range(3):
                    w += W3[i, 4 + k] * (y[0] + Z[k, 0])
                Z[i, 3] = w - y[3]
            for i in range(3):
                acc = 0.0
                for j in range(3):
                    acc += h * A[i, j] * (lp * (y[0] + Z[j, 0]) - (y[3] + Z[j, 3]))
                Z[i, 2] = acc
            return True
    stats[4] += 1
    return False


@njit
def _error(y, u, s, c, h, p, q, Z, sc, tol, e4, zth):
    """Hairer's embedded error estimate (I·μ/h − J₀)⁻¹(f₀ + Σ Eᵢ Zᵢ / h) on (θ, v, δ, w), scaled by the
    tolerances (z left out). J₀'s sparsity (ż has no δ, w; δ̇ = l_p·v − w) reduces the 4×4 solve to 2×2."""
    A, E = _A, _E
    lp, m, jr = q[0], q[1], p[6]
    _f(y[0], y[1], y[2], y[3], u, s, c, p, q, e4)
    a11, a12, a21, a22 = _jac(y[0], y[1], s, p)
    _, kd, cd = _contact(y[2], lp * y[0] - y[3], c, q)
    mu = _MU / h
    for r in range(4):
        for i in range(3):
            e4[r] += E[i] * Z[i, r] / h
    rv, rz, rd, rw = e4[0], e4[1], e4[2], e4[3]
    j11, j13, j14 = a11 - lp * lp * cd / jr, -lp * kd / jr, lp * cd / jr
    j41, j43, j44 = lp * cd / m, kd / m, -(cd + q[4]) / m
    mz = mu - a22
    a_ = mu - j11 - a12 * a21 / mz - j13 * lp / mu
    b_ = j13 / mu - j14
    c_ = -j41 - j43 * lp / mu
    d_ = mu - j44 + j43 / mu
    r1 = rv + a12 * rz / mz + j13 * rd / mu
    r2 = rw + j43 * rd / mu
    det = a_ * d_ - b_ * c_
    ev = (r1 * d_ - b_ * r2) / det
    ew = (a_ * r2 - c_ * r1) / det
    ed = (rd + lp * ev - ew) / mu
    rth = y[0]
    for i in range(3):
        acc = 0.0
        for j in range(3):
            acc += A[i, j] * (y[0] + Z[j, 0])
        zth[i] = h * acc
        rth += E[i] * zth[i] / h
    err = abs((rth + ev) / mu) / tol
    return max(err, abs(ev) / sc[0], abs(ed) / (DELTA_WEIGHT * sc[2]), abs(ew) / sc[3])
