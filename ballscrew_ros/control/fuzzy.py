"""Exact Mamdani inference for the 9-rule table of §6: min for AND and implication, max aggregation, centroid.

Inputs are normalized s and s_c on [−1, 1] (clipped), each with three triangular MFs N, Z, P; the output has
five triangular MFs NB, NS, ZO, PS, PB on [−1, 1]. The aggregated output MF is piecewise linear, so its centroid
is computed exactly: collect every breakpoint (triangle vertices, the points where an edge crosses a firing
level, pairwise edge crossings), then integrate each linear piece in closed form. No lookup table, no universe
discretization; compiled with numba (a few µs per call). Equal to scikit-fuzzy's Mamdani on a dense universe
up to that universe's discretization (test/test_fuzzy.py).
"""

from __future__ import annotations

import numba
import numpy as np

# Rule table of §6, RULES[i_s, i_sc] = output label, with inputs N=0, Z=1, P=2 and outputs NB=0 ... PB=4.
# Row s = N: (s_c = N → ZO, Z → PS, P → PB); the table is antisymmetric: output = 2 + i_sc − i_s.
RULES = np.array([[2, 3, 4], [1, 2, 3], [0, 1, 2]], dtype=np.int64)
INPUT_LABELS = ("N", "Z", "P")
OUTPUT_LABELS = ("NB", "NS", "ZO", "PS", "PB")


@numba.njit(cache=True, inline="always")
def _tri(x: float, a: float, b: float, c: float) -> float:
    if x < a or x > c:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x > b:
        return (c - x) / (c - b)
    return 1.0


@numba.njit(cache=True)
def _aggregate(y: float, w: np.ndarray, out_mf: np.ndarray) -> float:
    mu = 0.0
    for k in range(out_mf.shape[0]):
        if w[k] > 0.0:
            m = min(w[k], _tri(y, out_mf[k, 0], out_mf[k, 1], out_mf[k, 2]))
            mu = max(mu, m)
    return mu


@numba.njit(cache=True)
def firing_strengths(x1: float, x2: float, in_mf: np.ndarray, rules: np.ndarray) -> np.ndarray:
    """Per output label: max over rules of min(μ_s, μ_sc) at the (clipped) normalized inputs."""
    x1 = min(max(x1, -1.0), 1.0)
    x2 = min(max(x2, -1.0), 1.0)
    w = np.zeros(5)
    for i in range(3):
        m1 = _tri(x1, in_mf[i, 0], in_mf[i, 1], in_mf[i, 2])
        if m1 == 0.0:
            continue
        for j in range(3):
            m = min(m1, _tri(x2, in_mf[j, 0], in_mf[j, 1], in_mf[j, 2]))
            k = rules[i, j]
            w[k] = max(w[k], m)
    return w


@numba.njit(cache=True)
def mamdani_centroid(x1: float, x2: float, in_mf: np.ndarray, out_mf: np.ndarray, rules: np.ndarray) -> float:
    """Centroid (on [−1, 1]) of the Mamdani min/max output for normalized inputs x1 = s/S, x2 = s_c/S_c."""
    w = firing_strengths(x1, x2, in_mf, rules)
    n = out_mf.shape[0]
    pts = np.empty(3 * n + 2 * n * n + 4 * n * n)
    m = 0
    # Edges of every active triangle as lines y ↦ slope·y + icpt over [lo, hi].
    e_lo = np.empty(2 * n)
    e_hi = np.empty(2 * n)
    e_sl = np.empty(2 * n)
    e_ic = np.empty(2 * n)
    ne = 0
    for k in range(n):
        if w[k] <= 0.0:
            continue
        a, b, c = out_mf[k, 0], out_mf[k, 1], out_mf[k, 2]
        pts[m] = a
        pts[m + 1] = b
        pts[m + 2] = c
        m += 3
        if b > a:
            e_lo[ne], e_hi[ne], e_sl[ne], e_ic[ne] = a, b, 1.0 / (b - a), -a / (b - a)
            ne += 1
        if c > b:
            e_lo[ne], e_hi[ne], e_sl[ne], e_ic[ne] = b, c, -1.0 / (c - b), c / (c - b)
            ne += 1
    if m == 0:
        return 0.0
    for i in range(ne):
        for k in range(n):  # edge i crosses firing level w_k
            if w[k] > 0.0:
                y = (w[k] - e_ic[i]) / e_sl[i]
                if e_lo[i] < y < e_hi[i]:
                    pts[m] = y
                    m += 1
        for j in range(i + 1, ne):  # edge i crosses edge j
            ds = e_sl[i] - e_sl[j]
            if ds != 0.0:
                y = (e_ic[j] - e_ic[i]) / ds
                if max(e_lo[i], e_lo[j]) < y < min(e_hi[i], e_hi[j]):
                    pts[m] = y
                    m += 1
    ys = np.sort(pts[:m])
    area = 0.0
    moment = 0.0
    y0 = ys[0]
    mu0 = _aggregate(y0, w, out_mf)
    for idx in range(1, m):
        y1 = ys[idx]
        h = y1 - y0
        if h <= 0.0:
            continue
        mu1 = _aggregate(y1, w, out_mf)
        area += 0.5 * h * (mu0 + mu1)
        moment += h * (y0 * (2.0 * mu0 + mu1) + y1 * (mu0 + 2.0 * mu1)) / 6.0
        y0, mu0 = y1, mu1
    if area <= 0.0:
        return 0.0
    return moment / area


class FuzzyInference:
    """K_f(s, s_c) of eq (17): ``out_scale`` · centroid(s / s_scale, s_c / sc_scale), in N·m."""

    def __init__(
        self,
        input_mf: tuple[tuple[float, float, float], ...],
        output_mf: tuple[tuple[float, float, float], ...],
        s_scale: float,
        sc_scale: float,
        out_scale: float,
    ) -> None:
        self.in_mf = np.asarray(input_mf, dtype=float).reshape(3, 3)
        self.out_mf = np.asarray(output_mf, dtype=float).reshape(5, 3)
        self.s_scale = float(s_scale)
        self.sc_scale = float(sc_scale)
        self.out_scale = float(out_scale)

    def normalized(self, x1: float, x2: float) -> float:
        """Centroid on [−1, 1] for normalized inputs (clipped to the universe)."""
        return mamdani_centroid(float(x1), float(x2), self.in_mf, self.out_mf, RULES)

    def __call__(self, s: float, s_c: float, s_scale: float | None = None, sc_scale: float | None = None) -> float:
        ss = self.s_scale if s_scale is None else s_scale
        sc = self.sc_scale if sc_scale is None else sc_scale
        return self.out_scale * mamdani_centroid(s / ss, s_c / sc, self.in_mf, self.out_mf, RULES)
