"""The controller node's loop, pure Python: one sliding-mode law (SMC eqs 9-11, CSMC 14-15, FSMC 17) answering
the pairs of :class:`~ballscrew_ros.loop.pairing.SamplePairing`, and its run-time reconfiguration.

Each pair is one ``Controller.compute(t_k, θ_k, ω_k, ref_k, steps)`` call, as in ``sim.simulate``; a non-finite
input gives no torque (NaN: the plant's guard holds 0) and is counted. A parameter change is validated at once
(ControllerConfig's own validation, and the switch itself must be possible; a ValueError rejects it, the old law
stays) and applied at the start of the next sample computed, bumplessly (:func:`switch_controller` carries ξ,
e_{k−1} and ẑ over): that sample is ``switch_sample``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ballscrew_ros import __version__
from ballscrew_ros.control import ControllerConfig, make_controller, switch_controller
from ballscrew_ros.control.config import overrides_from
from ballscrew_ros.loop.feedback import table_angle
from ballscrew_ros.loop.pairing import Pair, SamplePairing
from ballscrew_ros.loop.plant_loop import level
from ballscrew_ros.physics.params import MECHANICS
from ballscrew_ros.wire.topics import SCREW_JOINT, TABLE_JOINT
from ballscrew_ros.wire.tracking import TrackingError
from ballscrew_ros.wire.validate import KINDS

STATE_NAMES = ("s", "s_c", "u_eq", "u_switch", "torque")
"""Order of the values of an answer (``controller_state.position``)."""
COUNTS = ("samples", "resets", "switches", "resends", "nonfinite", "unanswered", "skipped", *KINDS)
"""The controller's counters, in the order of its diagnostics (the last: messages rejected, by kind)."""
CONTROLLER_WARN = ("skipped", "unanswered", *KINDS)
CONTROLLER_ERROR = ("nonfinite",)


def controller_level(counts: dict[str, int], before: dict[str, int]) -> tuple[int, str]:
    """The controller's (level, message): ERROR for non-finite inputs, WARN while skipped / unanswered /
    malformed counts rose since ``before`` (updated), else OK. It never stalls on its own: it answers states."""
    return level(counts, before, CONTROLLER_WARN, CONTROLLER_ERROR)


def config_from_params(values: dict[str, Any]) -> ControllerConfig:
    """The ControllerConfig the node parameters describe (ValueError with the reason if invalid)."""
    overrides = {**overrides_from(values), "dt": 1.0 / values["rate_hz"]}
    return ControllerConfig.for_controller(values["controller"], **overrides)


def jsonable(value: Any) -> Any:
    """``value`` with non-finite floats as strings (JSON has none), through dicts, lists and tuples."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value


class ControlLoop:
    """The law of one controller run from the node's parameter ``values`` (kept by reference: the live values).

    ``warn(message)`` is told of states given up and resets (:class:`SamplePairing`), ``error(message)`` of
    non-finite inputs, ``switched(k)`` of a switch that took effect at sample k.
    """

    def __init__(
        self,
        values: dict[str, Any],
        backlog: int,
        warn: Callable[[str], None],
        error: Callable[[str], None],
        switched: Callable[[int], None],
    ) -> None:
        self.values = values
        self.law = make_controller(values["controller"], config_from_params(values))
        self.law.reset(values["z_hat0"])
        self.T = 1.0 / values["rate_hz"]
        self.pending_law: tuple[str, ControllerConfig] | None = None  # applied at the next computed sample
        self.counts = dict.fromkeys(COUNTS, 0)
        self.tracking = TrackingError()
        self.pairing = SamplePairing(round(values["max_gap"] / self.T), backlog, self.counts, warn)
        self.switch_sample = -1
        self.error, self.switched = error, switched
        self.feedback = values.get("feedback", "motor")
        self.joint = TABLE_JOINT if self.feedback == "table" else SCREW_JOINT
        """The ``joint_states`` joint the law is fed back from ('' = the first, the screw)."""

    def measured(self, position: float, velocity: float) -> tuple[float, float]:
        """The law's (θ, ω) from the fed-back joint's reading: the screw's as it is, the table's (m, m/s) as the
        equivalent screw angle (:func:`~ballscrew_ros.loop.feedback.table_angle`), as ``sim.simulate``."""
        if self.joint == TABLE_JOINT:
            return table_angle(position, velocity, MECHANICS.l_p)
        return position, velocity

    def reconfigure(self, values: dict[str, Any]) -> None:
        """Validate new parameter ``values`` (ValueError: rejected) and schedule the law they describe."""
        config = config_from_params(values)  # ValueError → rejected with the reason, old law kept
        switch_controller(self.law, values["controller"], config)  # the switch itself must be possible too
        target = self.pending_law or (self.law.name, self.law.config)
        if (values["controller"], config) != target:
            self.pending_law = (values["controller"], config)
        self.pairing.max_gap = round(values["max_gap"] / self.T)

    def reset(self) -> None:
        """A time jump (the plant restarted, or a gap > ``max_gap``): the law starts afresh (ξ = 0, ẑ = z_hat0),
        and so does the tracking error (a new run)."""
        self.law.reset(self.values["z_hat0"])
        self.tracking = TrackingError()

    def answer(self, pair: Pair) -> tuple[float, list[float]]:
        """The torque and the :data:`STATE_NAMES` values for ``pair`` (remembered for a resend)."""
        k = pair.k
        if self.pending_law is not None:  # a parameter change takes effect at this sample
            name, config = self.pending_law
            self.pending_law = None
            self.law = switch_controller(self.law, name, config)
            self.switch_sample = k
            self.counts["switches"] += 1
            self.switched(k)
        try:
            out = self.law.compute(k * self.T, pair.theta, pair.omega, pair.ref, pair.steps)
            values = [out.s, out.s_c, out.u_eq, out.u_switch, out.torque]
            torque = out.torque
        except ValueError as exc:  # non-finite input: no torque from this law (the plant's guard holds 0)
            self.error(f"sample {k}: {exc}")
            self.counts["nonfinite"] += 1
            torque = math.nan
            values = [math.nan] * len(STATE_NAMES)
        self.pairing.answered(k, (torque, values))
        self.counts["samples"] += 1
        self.tracking.add(k, pair.theta - pair.ref.theta)
        return torque, values

    def gains(self) -> str:
        cfg = self.law.config
        return f"λ={cfg.lam:g} η={cfg.eta:g} φ={cfg.phi:g} reading={cfg.reading} f̂={cfg.friction_estimate}"

    def describe(self, policy: dict[str, Any]) -> dict[str, Any]:
        """The controller's ``run_description`` with the real-time ``policy``."""
        return {
            "node": "controller",
            "controller": self.law.name,
            "config": jsonable(self.law.config.as_dict()),
            "z_hat0": self.values["z_hat0"],
            "feedback": self.feedback,
            "switch_sample": self.switch_sample,
            "realtime": policy,
            "version": __version__,
        }

    def status(self, process: dict[str, Any]) -> dict[str, Any]:
        """The diagnostics values: counters, last sample answered, switch sample, then ``process``."""
        last = self.pairing.last_k
        return {**self.counts, "last_sample": last, "switch_sample": self.switch_sample,
                **self.tracking.values(MECHANICS.l_p), **process}  # fmt: skip

    def summary(self, tail: str) -> str:
        n = self.counts
        return f"controller: done, {n['samples']} samples, {n['resets']} resets, {n['switches']} switches; {tail}"
