"""The laws as plain Python, an oracle for the compiled kernel (:mod:`ballscrew_ros.control.kernel`): eqs (8)-(11),
(14)-(15), (17) and the friction estimate's hold, written as the package computed them before the kernel (its
arithmetic in the same order, libm's pow for the squares), so the kernel must equal it bit for bit."""

from __future__ import annotations

import math

from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.fuzzy import RULES, mamdani_centroid
from ballscrew_ros.control.samples import ControlOutput, ReferenceSample, limit_torque, sat
from ballscrew_ros.physics.params import FrictionParams

SAMPLING_C = {"smc": 1.0, "csmc": 2.0, "fsmc": 2.0}


def g(v: float, p: FrictionParams) -> float:
    return (p.Fc + (p.Fs - p.Fc) * math.exp(-((v / p.vs) ** 2))) / p.sigma0


def bound_torque(v: float, p: FrictionParams) -> float:
    return p.Fc + (p.Fs - p.Fc) * math.exp(-((v / p.vs) ** 2)) + p.sigma2 * abs(v)


def hold_average(z: float, v: float, dt: float, p: FrictionParams) -> tuple[float, float, float]:
    if v == 0.0:
        return z, z, p.sigma0 * z
    gv = g(v, p)
    z_ss = math.copysign(gv, v)
    x = abs(v) * dt / gv
    decay = -math.expm1(-x)
    z_next = z_ss + (z - z_ss) * (1.0 - decay)
    z_mean = z_ss + (z - z_ss) * (decay / x if x > 1e-300 else 1.0)
    return z_next, z_mean, p.sigma0 * z_mean + p.sigma1 * (z_next - z) / dt + p.sigma2 * v


class OracleLaw:
    """One law of the chapter, sample by sample (``compute`` as :class:`~ballscrew_ros.control.base.Controller`;
    a refused sample leaves its state as it was)."""

    def __init__(self, name: str, config: ControllerConfig) -> None:
        self.name, self.config = name, config
        self.mode = config.friction_estimate_for(name)
        self.nominal, self.bound = config.nominal_params, config.bound_params
        self.lam, self.J = config.lam, config.law_inertia
        self.c = config.sampling_c if config.sampling_c is not None else SAMPLING_C[name]
        self.s_scale, self.sc_scale = config.fuzzy_s_scale, config.fuzzy_sc_scale
        if name == "fsmc" and config.sampling_aware:
            floor = self.c * config.dt * config.fuzzy_out_scale / self.J
            self.s_scale, self.sc_scale = max(self.s_scale, floor), max(self.sc_scale, floor)
        import numpy as np

        self.in_mf = np.asarray(config.fuzzy_input_mf, dtype=float).reshape(3, 3)
        self.out_mf = np.asarray(config.fuzzy_output_mf, dtype=float).reshape(5, 3)
        self.xi, self.e_prev, self.z = 0.0, math.nan, 0.0

    def robust(self, s: float, s_c: float, v: float) -> float:
        cfg = self.config
        if self.name == "fsmc":
            x1, x2 = s / self.s_scale, s_c / self.sc_scale
            return cfg.fuzzy_out_scale * mamdani_centroid(x1, x2, self.in_mf, self.out_mf, RULES)
        K = bound_torque(v, self.bound) + cfg.eta_torque
        phi = max(cfg.phi, self.c * cfg.dt * K / self.J) if cfg.sampling_aware else cfg.phi
        return -K * sat((s if self.name == "smc" else s + s_c) / phi)

    def compute(self, t: float, theta: float, omega: float, ref: ReferenceSample, steps: int = 1) -> ControlOutput:
        for label, value in (("t", t), ("theta", theta), ("omega", omega),
                             *zip(("theta_r", "omega_r", "alpha_r"), ref, strict=True)):  # fmt: skip
            if not math.isfinite(value):
                raise ValueError(f"{self.name}: {label} must be finite, got {value!r}")
        cfg, lam = self.config, self.lam
        e = theta - ref.theta
        ed = omega - ref.omega
        xi = self.xi
        if not math.isnan(self.e_prev):
            xi += 0.5 * cfg.dt * steps * (self.e_prev + e)
        s = ed + 2.0 * lam * e + lam * lam * xi
        s_c = ed - lam * lam * xi
        v_f = omega if self.mode == "observer" else ref.omega
        f_hat = 0.0 if self.mode == "none" else hold_average(self.z, v_f, cfg.dt, self.nominal)[2]
        u_eq = f_hat + self.J * (ref.alpha - 3.0 * lam * lam * e - 3.0 * lam * ed - lam * lam * lam * xi)
        u_sw = self.robust(s, s_c, ref.omega if cfg.bound_velocity == "reference" else omega)
        torque = limit_torque(u_eq + u_sw, cfg.max_torque)
        self.xi, self.e_prev = xi, e
        self.z = hold_average(self.z, v_f, cfg.dt * steps, self.nominal)[0]
        return ControlOutput(torque, s, s_c, u_eq, u_sw)
