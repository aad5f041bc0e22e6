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


@numba.njit(cache=True, inline="always")
def _aggregate(y: float, w: np.ndarray, out_mf: np.ndarray) -> float:
    """μ(y) of the aggregated output: max over the labels k of min(w[k], μ_k(y)) (w: the first 5 floats)."""
    mu = 0.0
    for k in range(out_mf.shape[0]):
        if w[k] > 0.0:
            m = min(w[k], _tri(y, out_mf[k, 0], out_mf[k, 1], out_mf[k, 2]))
            mu = max(mu, m)
    return mu


@numba.njit(cache=True, inline="always")
def _firing_into(x1: float, x2: float, in_mf: np.ndarray, rules: np.ndarray, w: np.ndarray) -> None:
    x1 = min(max(x1, -1.0), 1.0)
    x2 = min(max(x2, -1.0), 1.0)
    for k in range(5):
        w[k] = 0.0
    for i in range(3):
        m1 = _tri(x1, in_mf[i, 0], in_mf[i, 1], in_mf[i, 2])
        if m1 == 0.0:
            continue
        for j in range(3):
            m = min(m1, _tri(x2, in_mf[j, 0], in_mf[j, 1], in_mf[j, 2]))
            k = rules[i, j]
            w[k] = max(w[k], m)


@numba.njit(cache=True)
def firing_strengths(x1: float, x2: float, in_mf: np.ndarray, rules: np.ndarray) -> np.ndarray:
    """Per output label: max over rules of min(μ_s, μ_sc) at the (clipped) normalized inputs."""
    w = np.empty(5)
    _firing_into(x1, x2, in_mf, rules, w)
    return w


SCRATCH = 5 + 4 * 10 + 3 * 5 + 2 * 5 * 5 + 4 * 5 * 5
"""Floats of :func:`mamdani_centroid`'s work buffer: the 5 firing strengths, 4 × 10 edge lines, and the breakpoints
(vertices, level crossings, edge crossings)."""
_LO, _HI, _SL, _IC, _PTS = 5, 15, 25, 35, 45  # offsets in the buffer (indexed, never sliced: a view costs)


@numba.njit(cache=True)
def mamdani_centroid(x1: float, x2: float, in_mf: np.ndarray, out_mf: np.ndarray, rules: np.ndarray) -> float:
    """Centroid (on [−1, 1]) of the Mamdani min/max output for normalized inputs x1 = s/S, x2 = s_c/S_c."""
    return centroid_into(x1, x2, in_mf, out_mf, rules, np.empty(SCRATCH))


@numba.njit(cache=True)
def centroid_into(
    x1: float, x2: float, in_mf: np.ndarray, out_mf: np.ndarray, rules: np.ndarray, b: np.ndarray
) -> float:
    """:func:`mamdani_centroid` in the caller's work buffer ``b`` (:data:`SCRATCH` floats; a loop allocates it
    once)."""
    _firing_into(x1, x2, in_mf, rules, b)  # b[:5] = w
    n = out_mf.shape[0]
    m = 0  # breakpoints at b[_PTS:]
    ne = 0  # edges of every active triangle as lines y ↦ slope·y + icpt over [lo, hi]
    for k in range(n):
        if b[k] <= 0.0:
            continue
        lo, mid, hi = out_mf[k, 0], out_mf[k, 1], out_mf[k, 2]
        b[_PTS + m] = lo
        b[_PTS + m + 1] = mid
        b[_PTS + m + 2] = hi
        m += 3
        if mid > lo:
            b[_LO + ne], b[_HI + ne], b[_SL + ne], b[_IC + ne] = lo, mid, 1.0 / (mid - lo), -lo / (mid - lo)
            ne += 1
        if hi > mid:
            b[_LO + ne], b[_HI + ne], b[_SL + ne], b[_IC + ne] = mid, hi, -1.0 / (hi - mid), hi / (hi - mid)
            ne += 1
    if m == 0:
        return 0.0
    for i in range(ne):
        for k in range(n):  # edge i crosses firing level w_k
            if b[k] > 0.0:
                y = (b[k] - b[_IC + i]) / b[_SL + i]
                if b[_LO + i] < y < b[_HI + i]:
                    b[_PTS + m] = y
                    m += 1
        for j in range(i + 1, ne):  # edge i crosses edge j
            ds = b[_SL + i] - b[_SL + j]
            if ds != 0.0:
                y = (b[_IC + j] - b[_IC + i]) / ds
                if max(b[_LO + i], b[_LO + j]) < y < min(b[_HI + i], b[_HI + j]):
                    b[_PTS + m] = y
                    m += 1
    for i in range(_PTS + 1, _PTS + m):  # sort the breakpoints in place (a few dozen: insertion sort)
        v = b[i]
        j = i - 1
        while j >= _PTS and b[j] > v:
            b[j + 1] = b[j]
            j -= 1
        b[j + 1] = v
    area = 0.0
    moment = 0.0
    y0 = b[_PTS]
    mu0 = _aggregate(y0, b, out_mf)
    for idx in range(_PTS + 1, _PTS + m):
        y1 = b[idx]
        h = y1 - y0
        if h <= 0.0:
            continue
        mu1 = _aggregate(y1, b, out_mf)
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
