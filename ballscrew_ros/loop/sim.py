"""Offline closed loop on the same code path as the ROS graph: per sample k, measure state k, compute the
torque with reference sample k (``controller.compute``), hold it over one period (``plant.step(u, dt)``).

``rate_hz`` is the control sample rate: 1 kHz is the ROS graph, ≥ 100 kHz approximates the chapter's
continuous-time Simulink runs. ``coupling`` makes the plant the two-mass axis with backlash (§2.1,
:mod:`ballscrew_ros.physics.backlash`), and ``feedback`` picks what the law is given: ``motor`` (semi-closed loop,
the rotary encoder on the screw, as the chapter) or ``table`` (full-closed loop, a linear scale on the table,
x_t/l_p and ẋ_t/l_p as the equivalent screw angle and speed). A run that goes non-finite (or leaves
``divergence_limit``) stops with a :class:`SimulationDiverged` naming the controller, reading and rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ballscrew_ros import bounds
from ballscrew_ros.control import Controller, ControllerConfig, make_controller
from ballscrew_ros.loop.feedback import FEEDBACKS, scale_reading, table_angle
from ballscrew_ros.loop.trajectory import Reference
from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.axis_file import AxisDescription
from ballscrew_ros.physics.backlash import Plant, TwoMassPlant, make_plant, screw_angle_for_table
from ballscrew_ros.physics.encoder import quantize
from ballscrew_ros.physics.params import NOMINAL, TRUE, BacklashParams, FrictionParams, travel


class SimulationDiverged(RuntimeError):
    """The closed loop went non-finite or out of bounds."""


@dataclass
class SimResult:
    """Samples k = 0..N−1 at t_k: the state *measured* at t_k and the torque held over [t_k, t_k + T).

    Angles in rad, travel in m, torque in N·m, s and s_c in rad/s. ``theta``, ``omega`` and ``z`` are the true
    plant state (θ, ω, bristle deflection z of eq 1); ``theta_measured`` is the θ the controller was given
    (encoder-quantized when ``encoder_resolution`` is set; with ``feedback`` = table, x_t/l_p). ``x`` is the table
    travel (m; l_p·θ for the rigid axis) and ``v_table`` its speed (two-mass axis only). ``error`` is true
    θ − θ_r (rad); :attr:`error_travel` is l_p·(θ − θ_r) (m), :attr:`table_error` x − l_p·θ_r (m).
    """

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    x: np.ndarray
    reference: np.ndarray
    reference_omega: np.ndarray
    error: np.ndarray
    torque: np.ndarray
    s: np.ndarray
    s_c: np.ndarray
    u_eq: np.ndarray
    u_switch: np.ndarray
    l_p: float
    rate_hz: float
    controller: str
    config: dict[str, Any] = field(default_factory=dict)
    reference_description: dict[str, Any] = field(default_factory=dict)
    z: np.ndarray = field(default_factory=lambda: np.empty(0))
    theta_measured: np.ndarray = field(default_factory=lambda: np.empty(0))
    v_table: np.ndarray = field(default_factory=lambda: np.empty(0))
    feedback: str = "motor"
    coupling: dict[str, float] | None = None

    error_travel = travel("error")
    x_reference = travel("reference")

    @property
    def table_error(self) -> np.ndarray:
        """Table travel error x − l_p·θ_r (m): with backlash the lost motion shows here, not in ``error``."""
        return self.x - self.x_reference

    def save(self, path: str) -> None:
        """Write all arrays and the run description (JSON string) to an ``.npz`` file."""
        import json

        arrays = {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}
        meta = {
            "controller": self.controller,
            "rate_hz": self.rate_hz,
            "l_p": self.l_p,
            "config": self.config,
            "reference": self.reference_description,
            "feedback": self.feedback,
            "coupling": self.coupling,
        }
        np.savez_compressed(path, **arrays, meta=np.array(json.dumps(meta)))


def starts_on_reference(reference: Reference) -> bool:
    """The chapter's scenarios start a sine on the reference and the step from rest."""
    return reference.kind == "sine"


class InitialState(NamedTuple):
    """Plant state (θ, ω, bristle z) and the controller's friction-estimate state ẑ at t = 0 (rad, rad/s)."""

    theta: float
    omega: float
    z: float
    z_hat: float


def initial_state(
    reference: Reference, friction: FrictionParams = TRUE, nominal: FrictionParams = NOMINAL
) -> InitialState:
    """Plant and friction estimate on the reference at t = 0: θ_r(0), θ̇_r(0) and the steady bristle state of
    eq (1) (ż = 0) for the plant's ``friction`` and the controller's ``nominal`` parameters."""
    r0 = reference.sample(0.0)
    z = float(lugre.steady_state_z(r0.omega, friction))
    return InitialState(r0.theta, r0.omega, z, float(lugre.steady_state_z(r0.omega, nominal)))


def simulate(
    controller: Controller,
    reference: Reference,
    duration: float,
    rate_hz: float = 1000.0,
    *,
    plant: Plant | None = None,
    coupling: BacklashParams | None = None,
    feedback: str = "motor",
    start_on_reference: bool = False,
    encoder_resolution: float | None = None,
    divergence_limit: float = 100.0,
    initial_offset: float = 0.0,
    compiled: bool = True,
) -> SimResult:
    """Run ``controller`` against ``plant`` (default: Table 2 true friction at rest, the two-mass axis of
    ``coupling`` when it is given) for ``duration`` s, fed back from the ``motor`` or the ``table``.

    The controller must be built with ``dt = 1/rate_hz`` (see :func:`run`). ``start_on_reference`` puts plant
    and friction estimate on the reference at t = 0 (θ_r, θ̇_r, steady z) instead of at rest, which removes the
    start-up transient of the sines. ``encoder_resolution`` (rad) quantizes the θ the controller is given
    (:func:`ballscrew_ros.physics.encoder.quantize`); ω and the recorded true state are not quantized.
    ``divergence_limit`` (rad) bounds |θ − θ_r| before the run is declared diverged. ``initial_offset`` (rad) is
    added to the plant's initial θ (e.g. 1e-12 rad to measure how chaotic a chattering loop is). Started on the
    reference, the fed-back member is put on it (with ``table``, the screw leads by the gap's edge).
    ``compiled`` runs the loop as one compiled call when the law is a kernel law (the default; the same arrays as
    the Python loop, which ``compiled=False`` and any other :class:`Controller` subclass run).
    """
    bounds.positive("rate_hz", rate_hz)
    bounds.positive("duration", duration)
    if feedback not in FEEDBACKS:
        raise ValueError(f"feedback must be one of {', '.join(FEEDBACKS)}, got {feedback!r}")
    if plant is not None and coupling is not None:
        raise ValueError("give a plant or a coupling, not both (the coupling builds the plant)")
    if encoder_resolution is not None:
        bounds.non_negative("encoder_resolution", encoder_resolution, note=" rad (or None)")
    dt = 1.0 / rate_hz
    cfg = controller.config
    if abs(cfg.dt - dt) > 1e-9 * dt:
        raise ValueError(f"controller dt={cfg.dt} s does not match rate_hz={rate_hz} (T={dt} s)")
    n = round(duration * rate_hz)
    if plant is None:
        plant = BallScrewPlant() if coupling is None else make_plant(coupling=coupling)
    two_mass, table_fb = isinstance(plant, TwoMassPlant), feedback == "table"
    if start_on_reference:
        s0 = initial_state(reference, plant.friction, cfg.nominal_params)
        theta0 = screw_angle_for_table(plant, s0.theta, s0.omega) if table_fb else s0.theta
        plant.reset((theta0, s0.omega, s0.z), 0.0)
        controller.reset(s0.z_hat)
    else:
        controller.reset()
    if initial_offset != 0.0:
        if not math.isfinite(initial_offset):
            raise ValueError(f"initial_offset must be finite, got {initial_offset!r}")
        theta0, omega0, z0 = plant.state
        plant.reset((theta0 + initial_offset, omega0, z0), plant.t)
    t0 = plant.t
    l_p = plant.mechanics.l_p
    out = np.empty((12, n))
    table = np.empty((2, n)) if two_mass else None
    f_hat = cfg.friction_estimate_for(controller.name)
    what = f"{controller.name} (reading={cfg.reading}, f_hat={f_hat}, rate={rate_hz:g} Hz)"
    if compiled and type(controller).compute is Controller.compute:  # a kernel law: the whole loop compiled
        _closed_loop(controller, plant, reference, t0, dt, table_fb, encoder_resolution, divergence_limit, what,
                     out, table)  # fmt: skip
    else:
        _python_loop(controller, plant, reference, t0, dt, table_fb, encoder_resolution, divergence_limit, what,
                     out, table)  # fmt: skip
    return SimResult(
        t=out[0],
        theta=out[1],
        omega=out[2],
        x=l_p * out[1] if table is None else table[0],
        reference=out[3],
        reference_omega=out[4],
        error=out[1] - out[3],
        torque=out[5],
        s=out[6],
        s_c=out[7],
        u_eq=out[8],
        u_switch=out[9],
        l_p=l_p,
        rate_hz=rate_hz,
        controller=controller.name,
        config=cfg.as_dict(),
        reference_description=reference.describe(),
        z=out[10],
        theta_measured=out[11],
        v_table=np.empty(0) if table is None else table[1],
        feedback=feedback,
        coupling=None if not two_mass else plant.coupling.as_dict(),
    )


def _python_loop(controller: Controller, plant: Plant, reference: Reference, t0: float, dt: float, table_fb: bool,
                 encoder_resolution: float | None, divergence_limit: float, what: str, out: np.ndarray,
                 table: np.ndarray | None) -> None:  # fmt: skip
    """:func:`simulate`'s loop one sample at a time through the Python faces (any :class:`Controller`)."""
    n, l_p = out.shape[1], plant.mechanics.l_p
    scale = table is not None and table_fb  # a rigid axis' table is its screw: fed back as the motor
    compute, step, sample = controller.compute, plant.step, reference.sample
    for k in range(n):
        t = t0 + k * dt
        theta, omega, z = plant.state
        theta_f, omega_f = theta, omega
        if table is not None:
            table[:, k] = x_t, v_t = plant.table
            if table_fb:
                theta_f, omega_f = table_angle(x_t, v_t, l_p)
        ref = sample(t)
        e = theta_f - ref.theta
        if not (math.isfinite(theta_f) and math.isfinite(omega_f)) or abs(e) > divergence_limit:
            raise SimulationDiverged(f"{what} diverged at t={t:.6g} s: theta={theta_f!r}, error={e!r} rad")
        if scale:  # the table's scale, read as the plant node publishes it (loop/feedback.py)
            theta_m = table_angle(scale_reading(x_t, l_p, encoder_resolution), v_t, l_p)[0]
        else:
            theta_m = quantize(theta_f, encoder_resolution)
        try:
            u = compute(t, theta_m, omega_f, ref)
            step(u.torque, dt)
        except (ValueError, RuntimeError) as exc:
            raise SimulationDiverged(f"{what} failed at t={t:.6g} s: {exc}") from exc
        out[:, k] = (t, theta, omega, ref.theta, ref.omega, u.torque, u.s, u.s_c, u.u_eq, u.u_switch, z, theta_m)


def _closed_loop(controller: Controller, plant: Plant, reference: Reference, t0: float, dt: float, table_fb: bool,
                 encoder_resolution: float | None, divergence_limit: float, what: str, out: np.ndarray,
                 table: np.ndarray | None) -> None:  # fmt: skip
    """:func:`simulate`'s loop as one compiled call (:func:`ballscrew_ros.loop.compiled.closed_loop`), with the
    same arrays and the same errors as :func:`_python_loop`."""
    from ballscrew_ros.control import kernel
    from ballscrew_ros.loop import compiled

    n, two_mass = out.shape[1], table is not None
    R = reference.samples(t0 + np.arange(n, dtype=np.float64) * dt)
    S, fail = plant.save(), np.zeros(6)
    p, qc = plant.coefficients
    compiled.closed_loop(controller.P, controller.X, R, t0, dt, two_mass, table_fb,
                         0.0 if encoder_resolution is None else encoder_resolution, divergence_limit,
                         plant.mechanics.l_p, p, qc, plant.tol, S, plant.stats, _NO_LOG, out,
                         table if two_mass else _NO_TABLE, fail)  # fmt: skip
    plant.load(S)
    k, how, a, b = int(fail[0]), int(fail[1]), float(fail[2]), float(fail[3])
    t = t0 + k * dt
    if how == compiled.DIVERGED:
        raise SimulationDiverged(f"{what} diverged at t={t:.6g} s: theta={a!r}, error={b!r} rad")
    if how == compiled.LAW_FAILED:
        cause = kernel.failure(controller.name, int(a), b, (t, float(fail[4]), float(fail[5]), *R[:, k].tolist()))
        raise SimulationDiverged(f"{what} failed at t={t:.6g} s: {cause}")
    if how == compiled.PLANT_FAILED:
        cause = f"plant integrator failed at t={b} s (u={a} N·m): step size underflow"
        raise SimulationDiverged(f"{what} failed at t={t:.6g} s: {cause}")


_NO_LOG, _NO_TABLE = np.empty((0, 3)), np.empty((2, 0))


def run(name: str, reference: Reference, duration: float, rate_hz: float = 1000.0,
        config: ControllerConfig | None = None, **kwargs: Any) -> SimResult:  # fmt: skip
    """Build controller ``name`` (§6 gains or ``config``) at dt = 1/rate_hz and :func:`simulate` it."""
    base = ControllerConfig.for_controller(name) if config is None else config
    return simulate(make_controller(name, base.replace(dt=1.0 / rate_hz)), reference, duration, rate_hz, **kwargs)


def axis_arguments(axis: AxisDescription, config: ControllerConfig) -> tuple[ControllerConfig, dict[str, Any]]:
    """How :func:`run` simulates an axis file (:mod:`~ballscrew_ros.physics.axis_file`): ``config`` with the
    axis's torque limit as the law's saturation (the smaller of both), and the keyword arguments ``plant`` (a new
    one at rest) and ``encoder_resolution``. The offline loop has no actuator of its own; the law's state does
    not depend on its output, so the clipped law gives the plant the torques the plant node's ``max_torque``
    applies. The controller's model (Ĵ, the nominal and bound presets) stays ``config``'s."""
    if axis.torque_limit is not None:
        config = config.replace(max_torque=min(config.max_torque, axis.torque_limit))
    return config, {"plant": axis.plant(), "encoder_resolution": axis.encoder.resolution}


SCENARIO_DURATIONS: dict[str, float] = {"step_1mm": 1.0, "sine_0.01mm": 6.5, "sine_5mm": 6.5, "sine_1mm_1hz": 2.0}
"""Default run lengths (s): the step settles within 1 s; each sine covers at least two reversals with a full
half-spacing window after them."""
