"""Replay a recorded run against an axis model (an axis description file): how well does the model explain the bag?

Open loop (:func:`open_loop`): the bag's applied torques drive the model plant (eqs 1-5) from the bag's first
state, each held over its sample period (zero-order hold, ``plant.step(u, T)`` as the offline loop steps it), and
the simulated positions (read through the model's encoder) and speeds are compared with the recorded ones. The
alignment is the plant node's: the state stamped t_k carries, as its effort, the torque held over
[t_{k−1}, t_k) (``loop/plant_loop.py``: the command answering state k steps the plant and state k+1 goes out with
it; state 0 carries 0). So state k+1 = step(state k, effort_{k+1}, t_{k+1} − t_k) (``effort_held="preceding"``);
a log whose effort is the torque applied from its stamp on is ``"following"``.

Closed loop (:func:`closed_loop`): the bag's law and reference (from its run description, or given) run on the
model through the offline loop (``loop/sim.py``) from the recorded initial state, and the simulated tracking
error is compared with the recorded one, sample by sample. On the true axis a lockstep run is the offline loop
bit for bit, so the difference is 0.

Pure (numpy; matplotlib in :func:`plot` only), no ROS. Angles in rad, travel in m, torque in N·m, time in s.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.foreign import JointSeries
from ballscrew_ros.loop.trajectory import Reference
from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.axis_file import AxisDescription
from ballscrew_ros.physics.encoder import quantize

EffortHeld = Literal["preceding", "following"]
EFFORT_HELD: tuple[str, ...] = ("preceding", "following")
"""Which period a stamp's effort was held over: [t_{k−1}, t_k) (this package's plant) or [t_k, t_{k+1})."""


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def _max_abs(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.max(np.abs(x))) if x.size else math.nan


def _node(description: dict[str, Any], name: str) -> dict[str, Any]:
    """The description of node ``name`` (``nodes`` of a merged description), else the merged one."""
    nodes = description.get("nodes")
    if isinstance(nodes, dict) and isinstance(nodes.get(name), dict):
        return nodes[name]
    return description


def recorded_initial_state(description: dict[str, Any]) -> tuple[float, float, float] | None:
    """(θ₀, ω₀, z₀) of the plant's run description (``initial_state``), None if it has none."""
    init = _node(description, "plant").get("initial_state")
    if not isinstance(init, dict):
        return None
    try:
        return float(init["theta0"]), float(init["omega0"]), float(init["z0"])
    except (KeyError, TypeError, ValueError):
        return None


# ---------------------------------------------------------------------------------------------- open loop


@dataclass(frozen=True, eq=False)
class OpenLoopReplay:
    """Recorded against simulated, one row per recorded sample (k = 0 is the initial state).

    ``theta`` / ``omega``: recorded θ (rad) and ω (rad/s, NaN if the bag has none); ``theta_sim``: the model's
    θ read through its encoder, as the plant publishes it; ``theta_true``: its unquantized θ; ``omega_sim``;
    ``torque``: the torque held over [t_k, t_{k+1}) (N·m; NaN at the last sample); ``l_p`` the model's lead (m/rad)
    for travel; ``initial`` where the initial state came from; ``gaps`` the sample periods longer than 1.5 T.
    """

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    theta_sim: np.ndarray
    theta_true: np.ndarray
    omega_sim: np.ndarray
    torque: np.ndarray
    l_p: float
    initial: str
    state0: tuple[float, float, float]
    gaps: int = 0
    effort_held: str = "preceding"

    mode = "open loop"

    @property
    def position_residual(self) -> np.ndarray:
        """θ_sim − θ (rad)."""
        return self.theta_sim - self.theta

    @property
    def travel_residual(self) -> np.ndarray:
        """l_p·(θ_sim − θ) (m of table travel)."""
        return self.l_p * self.position_residual

    @property
    def speed_residual(self) -> np.ndarray:
        """ω_sim − ω (rad/s)."""
        return self.omega_sim - self.omega

    def figures(self) -> dict[str, Any]:
        """RMS and max |·| of the residuals: position (rad and m of travel) and speed (rad/s)."""
        return {
            "mode": self.mode,
            "samples": int(self.t.size),
            "duration_s": float(self.t[-1] - self.t[0]) if self.t.size else 0.0,
            "initial_state": self.initial,
            "effort_held": self.effort_held,
            "gaps": self.gaps,
            "position_rms_rad": _rms(self.position_residual),
            "position_max_rad": _max_abs(self.position_residual),
            "travel_rms_m": _rms(self.travel_residual),
            "travel_max_m": _max_abs(self.travel_residual),
            "speed_rms_rad_s": _rms(self.speed_residual),
            "speed_max_rad_s": _max_abs(self.speed_residual),
        }


def open_loop(
    series: JointSeries,
    axis: AxisDescription,
    *,
    state0: tuple[float, float, float] | None = None,
    effort_held: EffortHeld = "preceding",
) -> OpenLoopReplay:
    """Drive ``axis``'s plant (eqs 1-5) with the bag's applied torques from the bag's first state.

    ``state0`` (θ, ω, z): default the run description's initial state when the bag starts at the run's first
    sample (stamp 0; exact, where the recorded θ is encoder-quantized), else the first sample's θ and ω (0 when
    the bag has no velocity) with the steady bristle deflection z_ss(ω) of eq (1) for ``axis``'s friction. The
    torque over [t_k, t_{k+1}) is effort_{k+1} (``effort_held="preceding"``, this package's plant) or effort_k
    (``"following"``), held over the recorded spacing t_{k+1} − t_k (a gap, a missing sample, is one longer
    hold). BagError if the bag has no effort; ValueError for fewer than two samples.
    """
    if effort_held not in EFFORT_HELD:
        raise ValueError(f"effort_held must be one of {', '.join(EFFORT_HELD)}, got {effort_held!r}")
    effort = series.require_effort("open-loop replay drives the model with the applied torque")
    n = len(series)
    if n < 2:
        raise ValueError(f"{series.what}: {n} sample(s); a replay needs at least 2")
    theta_rec = series.position
    omega_rec = series.velocity if series.velocity is not None else np.full(n, math.nan)
    if state0 is not None:
        initial = "given"
    elif (s := recorded_initial_state(series.description)) is not None and series.stamps_ns[0] == 0:
        state0, initial = s, "run description"
    else:
        omega0 = float(omega_rec[0]) if math.isfinite(omega_rec[0]) else 0.0
        z0 = float(lugre.steady_state_z(omega0, axis.friction))
        state0, initial = (float(theta_rec[0]), omega0, z0), "first sample, steady z"
    held = np.append(effort[1:], math.nan) if effort_held == "preceding" else effort.astype(float)
    if not np.isfinite(held[:-1]).all():
        bad = int(np.flatnonzero(~np.isfinite(held[:-1]))[0])
        raise BagError(f"{series.what}: no effort for the torque over sample {bad} (t = {series.t[bad]:.6g} s)")
    spacing = np.diff(series.stamps_ns)
    period = float(np.median(spacing))
    plant = axis.plant(state0)
    resolution = axis.encoder.resolution
    true = np.empty(n)
    omega = np.empty(n)
    for k in range(n):
        true[k], omega[k] = plant.state.theta, plant.state.omega
        if k + 1 < n:
            plant.step(float(held[k]), int(spacing[k]) / 1e9)  # the plant node's T = 1/rate_hz, bit for bit
    measured = np.array([quantize(v, resolution) for v in true.tolist()])
    return OpenLoopReplay(
        t=series.t,
        theta=theta_rec,
        omega=omega_rec,
        theta_sim=measured,
        theta_true=true,
        omega_sim=omega,
        torque=held,
        l_p=axis.mechanics.l_p,
        initial=initial,
        state0=state0,
        gaps=int(np.count_nonzero(spacing > 1.5 * period)),
        effort_held=effort_held,
    )


# -------------------------------------------------------------------------------------------- closed loop


@dataclass(frozen=True)
class LoopSetup:
    """What the offline loop needs to run a recorded closed loop: law name and config, reference, sample rate,
    the plant's initial state (θ, ω, z), the law's ẑ₀ and what it is fed back from."""

    controller: str
    config: Any  # ControllerConfig
    reference: Reference
    rate_hz: float
    state0: tuple[float, float, float] | None = None
    z_hat0: float = 0.0
    feedback: str = "motor"


def _config_values(values: dict[str, Any]) -> dict[str, Any]:
    """A recorded ``config`` (non-finite floats written as strings, triangles as lists) as ControllerConfig
    fields."""
    out: dict[str, Any] = {}
    for k, v in values.items():
        if isinstance(v, str) and v.lower() in ("inf", "-inf", "infinity", "-infinity", "nan"):
            v = float(v)
        elif k.endswith("_mf") and isinstance(v, list):
            v = tuple(tuple(float(x) for x in tri) for tri in v)
        out[k] = v
    return out


def loop_setup(
    description: dict[str, Any],
    controller: str | None = None,
    reference: Reference | None = None,
    rate_hz: float | None = None,
    fallback_rate_hz: float | None = None,
) -> LoopSetup:
    """The :class:`LoopSetup` of a run description (the controller, reference and plant nodes'), with the
    law (§6 gains of ``controller`` unless it is the recorded law: then its recorded config), ``reference`` and
    ``rate_hz`` given instead where they are not None (``fallback_rate_hz`` when neither gives a rate: the bag's
    sample spacing). ValueError (one line) for what is neither recorded nor given."""
    from ballscrew_ros.control import ControllerConfig
    from ballscrew_ros.loop.trajectory import make_reference
    from ballscrew_ros.physics.params import MECHANICS

    ctl = _node(description, "controller")
    plant = _node(description, "plant")
    recorded = ctl.get("controller")
    recorded = recorded.get("type") or recorded.get("name") if isinstance(recorded, dict) else recorded
    name = controller or recorded
    if not name:
        raise ValueError("the bag's run description names no controller; give one (--controller)")
    if rate_hz is None:
        rate_hz = plant.get("rate_hz") or ctl.get("rate_hz") or fallback_rate_hz
    if not rate_hz:
        raise ValueError("the bag's run description gives no sample rate")
    rate_hz = float(rate_hz)
    if name == recorded and isinstance(ctl.get("config"), dict):
        config = ControllerConfig(**_config_values(ctl["config"]))
    else:
        config = ControllerConfig.for_controller(name)
    config = config.replace(dt=1.0 / rate_hz)
    if reference is None:
        node = _node(description, "reference")
        ref = node.get("reference")
        if not isinstance(ref, dict) or "type" not in ref:
            raise ValueError("the bag's run description has no reference; give one (--reference)")
        l_p = node.get("l_p") or MECHANICS.l_p  # the lead its mm were turned into screw angle with
        reference = make_reference(
            str(ref["type"]), l_p=float(l_p), **{k: v for k, v in ref.items() if k != "type"}
        )
    return LoopSetup(
        controller=str(name),
        config=config,
        reference=reference,
        rate_hz=rate_hz,
        state0=recorded_initial_state(description),
        z_hat0=float(ctl.get("z_hat0") or 0.0) if name == recorded else 0.0,
        feedback=str(ctl.get("feedback") or "motor"),
    )


@dataclass(frozen=True, eq=False)
class ClosedLoopReplay:
    """Recorded against simulated tracking error e = θ − θ_r (rad), one row per recorded sample.

    ``theta_r`` is the rebuilt reference at the recorded samples; ``error`` the recorded error (the bag's θ, as
    measured), ``error_sim`` the model's (its θ as its encoder reads it); ``torque_sim`` the model loop's torque
    over [t_k, t_{k+1}) and ``torque`` the bag's (NaN where unknown); ``l_p`` the model's lead (m/rad)."""

    t: np.ndarray
    theta_r: np.ndarray
    error: np.ndarray
    error_sim: np.ndarray
    torque: np.ndarray
    torque_sim: np.ndarray
    l_p: float
    setup: LoopSetup
    sim: Any = field(repr=False, default=None)  # the SimResult

    mode = "closed loop"

    @property
    def error_residual(self) -> np.ndarray:
        """e_sim − e (rad)."""
        return self.error_sim - self.error

    def figures(self) -> dict[str, Any]:
        """RMS and max |·| of e_sim − e (rad, m of travel), the recorded error's RMS and their ratio."""
        res, lp = self.error_residual, self.l_p
        rms_rec = _rms(self.error)
        rms_res = _rms(res)
        return {
            "mode": self.mode,
            "samples": int(self.t.size),
            "duration_s": float(self.t[-1] - self.t[0]) if self.t.size else 0.0,
            "controller": self.setup.controller,
            "reference": self.setup.reference.describe(),
            "error_rms_rad": rms_rec,
            "error_rms_m": lp * rms_rec,
            "error_max_m": lp * _max_abs(self.error),
            "error_sim_rms_m": lp * _rms(self.error_sim),
            "error_sim_max_m": lp * _max_abs(self.error_sim),
            "residual_rms_rad": rms_res,
            "residual_max_rad": _max_abs(res),
            "residual_rms_m": lp * rms_res,
            "residual_max_m": lp * _max_abs(res),
            "residual_ratio": rms_res / rms_rec if rms_rec > 0 else math.nan,
        }


def closed_loop(
    series: JointSeries,
    axis: AxisDescription,
    setup: LoopSetup | None = None,
    **given: Any,
) -> ClosedLoopReplay:
    """Run the recorded law and reference (``setup``, default :func:`loop_setup` of the bag's description with
    the ``given`` overrides: controller, reference, rate_hz) on ``axis`` through the offline loop (eqs 1-5 and
    the law's), from the recorded initial state (else the first sample's θ, ω and the steady z of eq (1)), the
    law's ẑ₀ recorded too; the axis's torque limit saturates the law and its encoder quantizes θ, as
    ``sim.axis_arguments``. Sample k of the bag (t_k = k·T: from the run's start when its initial state is
    recorded, else from the bag's first sample) is compared with sample k of the loop."""
    from ballscrew_ros.control import make_controller
    from ballscrew_ros.loop import sim

    if setup is None:
        spacing = float(np.median(np.diff(series.stamps_ns))) if len(series) > 1 else math.nan
        fallback = 1e9 / spacing if spacing > 0 else None
        setup = loop_setup(series.description, **given, fallback_rate_hz=fallback)
    T = 1.0 / setup.rate_hz
    state0 = setup.state0
    # a recorded initial state is the state at the run's t = 0 (stamp 0, even if the bag lacks that sample);
    # else the bag's first sample is the start
    k = np.rint((series.stamps_ns * 1e-9 if state0 is not None else series.t) / T).astype(np.int64)
    if k[0] < 0 or np.any(np.diff(k) <= 0):
        raise ValueError(f"{series.what}: samples are not on a {setup.rate_hz:g} Hz grid")
    config, kwargs = sim.axis_arguments(axis, setup.config)
    if state0 is None:
        omega0 = float(series.velocity[0]) if series.velocity is not None else 0.0
        state0 = (float(series.position[0]), omega0, float(lugre.steady_state_z(omega0, axis.friction)))
    kwargs["plant"] = axis.plant(state0)
    law = make_controller(setup.controller, config.replace(dt=T))
    if setup.z_hat0:  # simulate() resets the law; the recorded run started it at ẑ₀
        law.reset = functools.partial(type(law).reset, law, setup.z_hat0)  # type: ignore[method-assign]
    n = int(k[-1]) + 1
    result = sim.simulate(law, setup.reference, n * T, setup.rate_hz, feedback=setup.feedback, **kwargs)
    ref = result.reference[k]
    effort = series.effort
    torque = np.append(effort[1:], math.nan) if effort is not None else np.full(k.size, math.nan)
    return ClosedLoopReplay(
        t=series.t,
        theta_r=ref,
        error=series.position - ref,
        error_sim=result.theta_measured[k] - ref,
        torque=torque,
        torque_sim=result.torque[k],
        l_p=axis.mechanics.l_p,
        setup=setup,
        sim=result,
    )


# ----------------------------------------------------------------------------------------------- plotting


def plot(result: OpenLoopReplay | ClosedLoopReplay, path: str | Path, title: str = "") -> Path:
    """Recorded against simulated (open loop: position in mm and speed in rad/s; closed loop: tracking error
    in µm), and the residual below (nm or µm of travel), as a PNG at ``path`` (matplotlib Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    t, lp = result.t, result.l_p
    if isinstance(result, OpenLoopReplay):
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
        axes[0].plot(t, lp * result.theta * 1e3, lw=1.6, color="0.6", label="recorded")
        axes[0].plot(t, lp * result.theta_sim * 1e3, lw=0.8, color="C0", label="simulated")
        axes[0].set_ylabel("travel l_p·θ (mm)")
        axes[1].plot(t, result.omega, lw=1.6, color="0.6", label="recorded")
        axes[1].plot(t, result.omega_sim, lw=0.8, color="C0", label="simulated")
        axes[1].set_ylabel("ω (rad/s)")
        residual, what = result.travel_residual, "position residual"
    else:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
        axes[0].plot(t, lp * result.error * 1e6, lw=1.6, color="0.6", label="recorded")
        axes[0].plot(t, lp * result.error_sim * 1e6, lw=0.8, color="C0", label="simulated")
        axes[0].set_ylabel("tracking error (µm)")
        residual, what = lp * result.error_residual, "error residual"
    axes[0].legend(loc="best", fontsize=8)
    scale, unit = (1e9, "nm") if _max_abs(residual) < 1e-6 else (1e6, "µm")
    axes[-1].plot(t, residual * scale, lw=0.8, color="C3")
    axes[-1].set_ylabel(f"{what} ({unit})")
    axes[-1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, lw=0.3)
    fig.suptitle(title or f"replay, {result.mode}")
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)
    return path
