"""LuGre (Canudas de Wit et al., 1995) friction, eqs (1)-(3) of the chapter, as pure numpy functions.

All functions accept floats or numpy arrays and broadcast. The stiff time integration of eq (1) lives in
:mod:`ballscrew_ros.physics.integrator`; these are the model's algebraic parts, used by it, by the
controllers' friction models and by the tests.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ballscrew_ros.physics.params import FrictionParams


def g(v: ArrayLike, p: FrictionParams) -> np.ndarray:
    """Eq (3): g(v) = (F_C + (F_S − F_C)·exp(−(v/v_s)²)) / σ₀ (rad), the steady bristle deflection."""
    v = np.asarray(v, dtype=float)
    return (p.Fc + (p.Fs - p.Fc) * np.exp(-((v / p.vs) ** 2))) / p.sigma0


def z_dot(v: ArrayLike, z: ArrayLike, p: FrictionParams) -> np.ndarray:
    """Eq (1): dz/dt = v − |v|·z / g(v) (rad/s)."""
    v = np.asarray(v, dtype=float)
    return v - np.abs(v) * np.asarray(z, dtype=float) / g(v, p)


def friction(v: ArrayLike, z: ArrayLike, p: FrictionParams) -> np.ndarray:
    """Eq (2): F = σ₀·z + σ₁·dz/dt + σ₂·v (N·m)."""
    v = np.asarray(v, dtype=float)
    z = np.asarray(z, dtype=float)
    return p.sigma0 * z + p.sigma1 * z_dot(v, z, p) + p.sigma2 * v


def steady_state_friction(v: ArrayLike, p: FrictionParams) -> np.ndarray:
    """Stribeck curve, the steady state of eqs (1)-(3): F_ss(v) = sgn(v)·σ₀·g(v) + σ₂·v (N·m)."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) * p.sigma0 * g(v, p) + p.sigma2 * v


def steady_state_z(v: ArrayLike, p: FrictionParams) -> np.ndarray:
    """Steady bristle deflection z_ss(v) = sgn(v)·g(v) (rad), where eq (1) gives dz/dt = 0."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) * g(v, p)
