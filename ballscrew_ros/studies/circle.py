"""Two-axis circular test offline (chapter §7): two independent ball-screw axes tracking a circle.

A circle x = R cos ωt, y = ±R sin ωt (+ counter-clockwise, − clockwise) is two sines a quarter period apart, one
per axis (:func:`circle_references`). :func:`simulate_circle` runs each axis as its own closed loop — its own
plant (Table 2 true friction) and its own controller — with :func:`ballscrew_ros.loop.sim.run`, and returns the
planar path (:class:`CirclePath`, m); :func:`analyse_circle` and :func:`circular_test` hand the settled whole
turns to the ISO 230-4 analysis of :mod:`ballscrew_ros.analysis.dbb`. The path starts on the reference
(axes on the circle with the reference speed), so only the friction transients remain before the settled turns.
A graph that runs several circles at once gives each its two axes under one prefix, :func:`circle_namespace`
(``<dir>_<f>hz/x`` and ``/y``), read back by :func:`parse_circle_namespace` and :func:`circle_namespaces`.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ballscrew_ros import bounds
from ballscrew_ros.analysis.dbb.bidirectional import analyse_bidirectional
from ballscrew_ros.analysis.dbb.run import analyse_run
from ballscrew_ros.analysis.dbb.types import DIRECTIONS, BidirectionalTest, CircularRun, Direction, as_direction
from ballscrew_ros.loop.trajectory import Sine

if TYPE_CHECKING:
    from ballscrew_ros.control import ControllerConfig
    from ballscrew_ros.physics.params import BacklashParams


AXES = ("x", "y")
"""Axis names of a circle's two namespaces ``<prefix>/x`` and ``<prefix>/y``."""


def circle_namespace(direction: str, frequency_hz: float) -> str:
    """Namespace prefix of one circle of a graph: ``ccw_0p5hz`` → axes ``/ccw_0p5hz/x`` and ``/ccw_0p5hz/y``.

    ``<direction>_<f>hz`` with f formatted ``:g``, '.' written 'p' and '-' written 'm' (valid ROS names).
    """
    return f"{direction}_{f'{frequency_hz:g}'.replace('.', 'p').replace('-', 'm')}hz"


def parse_circle_namespace(prefix: str) -> tuple[Direction, float]:
    """(direction, frequency in Hz to the name's 6 significant digits) of a :func:`circle_namespace` prefix (a
    leading '/' and an axis suffix ``/x`` or ``/y`` are allowed); ValueError if ``prefix`` is not such a name."""
    name = prefix.strip("/")
    head, sep, tail = name.rpartition("/")
    if sep and tail in AXES:
        name = head
    direction, _, f = name.partition("_")
    try:
        frequency = float(f.removesuffix("hz").replace("p", ".").replace("m", "-"))
    except ValueError:
        frequency = math.nan
    ok = direction in DIRECTIONS and math.isfinite(frequency) and frequency > 0.0
    if not ok or circle_namespace(direction, frequency) != name:
        raise ValueError(f"{prefix!r} is not a circle namespace '<cw|ccw>_<f>hz' (e.g. 'ccw_0p5hz')")
    return direction, frequency  # type: ignore[return-value]


def circle_namespaces(spaces: list[str]) -> list[str]:
    """Prefixes P of the circles among a bag's axes: every P with both ``P/x`` and ``P/y`` (``''``: /x, /y)."""
    found = {s.rsplit("/", 1)[0] for s in spaces if s.endswith(("/x", "/y"))}
    return sorted(p for p in found if f"{p}/x" in spaces and f"{p}/y" in spaces)


def circle_frequency(radius_mm: float, feed_mm_per_min: float) -> float:
    """Revolutions per second of a circle of ``radius_mm`` traversed at ``feed_mm_per_min``: f = v / (2πR)."""
    radius_mm, feed_mm_per_min = float(radius_mm), float(feed_mm_per_min)
    bounds.positive("radius_mm", radius_mm)
    bounds.positive("feed_mm_per_min", feed_mm_per_min)
    return feed_mm_per_min / 60.0 / (2.0 * math.pi * radius_mm)


def circle_references(
    radius_mm: float,
    feed_mm_per_min: float | None = None,
    frequency_hz: float | None = None,
    direction: Direction = "ccw",
) -> tuple[Sine, Sine]:
    """(x-axis, y-axis) references of the circle x = R cos 2πft, y = ±R sin 2πft (mm of travel).

    Give exactly one of ``feed_mm_per_min`` (path speed) or ``frequency_hz`` (turns per second). CCW: y leads
    by +90° of path angle (y = R sin); CW: y = −R sin. Both start at (R, 0).
    """
    direction = as_direction(direction)
    if (feed_mm_per_min is None) == (frequency_hz is None):
        raise ValueError("give exactly one of feed_mm_per_min or frequency_hz")
    f = circle_frequency(radius_mm, feed_mm_per_min) if feed_mm_per_min is not None else float(frequency_hz)
    x_ref = Sine(amplitude_mm=radius_mm, frequency_hz=f, phase=0.5 * math.pi)
    y_ref = Sine(amplitude_mm=radius_mm, frequency_hz=f, phase=0.0 if direction == "ccw" else math.pi)
    return x_ref, y_ref


@dataclass(frozen=True)
class CirclePath:
    """A simulated two-axis circle: samples at ``t`` (s) of the measured path x, y and its reference (m).

    ``torque_x``/``torque_y`` are the axis torques (N·m). ``settle`` (s) is where the analysed whole turns start.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    x_ref: np.ndarray
    y_ref: np.ndarray
    torque_x: np.ndarray
    torque_y: np.ndarray
    radius: float
    frequency_hz: float
    direction: Direction
    controller: str
    rate_hz: float
    settle: float

    @property
    def feed(self) -> float:
        """Commanded path speed 2πfR (m/s)."""
        return 2.0 * math.pi * self.frequency_hz * self.radius

    def measured(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, x, y) over the whole turns after ``settle``: the part a ball bar test evaluates."""
        period = 1.0 / self.frequency_hz
        turns = math.floor((self.t[-1] - self.settle) / period + 1e-6)
        if turns < 1:
            raise ValueError(
                f"run has {self.t[-1] - self.settle:.3g} s after settle={self.settle:g} s; "
                f"one turn needs {period:g} s"
            )
        keep = (self.t >= self.settle - 1e-9) & (self.t <= self.settle + turns * period + 1e-9)
        return self.t[keep], self.x[keep], self.y[keep]

    def until(self, t_end: float) -> CirclePath:
        """The path up to and including ``t_end`` (s): e.g. a recorded run cut at its axes' duration."""
        keep = self.t <= t_end + 1e-9
        cut = {k: getattr(self, k)[keep] for k in ("t", "x", "y", "x_ref", "y_ref", "torque_x", "torque_y")}
        return replace(self, **cut)

    def describe(self) -> dict[str, Any]:
        return {
            k: getattr(self, k) for k in ("radius", "frequency_hz", "direction", "controller", "rate_hz", "settle")
        }

    def save(self, path: str | Path) -> None:
        """Write the arrays and the description (JSON in ``meta``) to an ``.npz`` file."""
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        np.savez_compressed(path, **arrays, meta=np.array(json.dumps(self.describe())))


_ARRAYS = ("t", "x", "y", "x_ref", "y_ref", "torque_x", "torque_y")
"""The arrays of a :meth:`CirclePath.save` file (with its ``meta``)."""


def load_circle(path: str | Path) -> CirclePath:
    """Read a :meth:`CirclePath.save` file; ValueError with the reason if ``path`` is not one."""
    if not Path(path).is_file():
        raise ValueError(f"{path}: no such file")
    if not zipfile.is_zipfile(path):  # np.load would call any other file pickled data
        raise ValueError(f"{path} is not an .npz file (a zip of arrays, as dbb --save writes)")
    with np.load(path, allow_pickle=False) as data:
        missing = [k for k in ("meta", *_ARRAYS) if k not in data]
        if missing:
            raise ValueError(f"{path} is not a circle run: it lacks {', '.join(map(repr, missing))}")
        meta = json.loads(str(data["meta"]))
        arrays = {k: np.asarray(data[k], dtype=float) for k in _ARRAYS}
    return CirclePath(**arrays, **meta)


def circle_from_axes(
    t_x: np.ndarray,
    x: np.ndarray,
    x_ref: np.ndarray,
    t_y: np.ndarray,
    y: np.ndarray,
    y_ref: np.ndarray,
    controller: str = "?",
    settle: float | None = None,
    torque_x: np.ndarray | None = None,
    torque_y: np.ndarray | None = None,
) -> CirclePath:
    """A :class:`CirclePath` from two recorded axes (e.g. the ``x/`` and ``y/`` namespaces of a bag), in m.

    Rows are matched on equal time stamps (lockstep runs share them); radius, frequency and direction are read
    off the reference path (LSQ circle about the origin, mean angular rate); ``settle`` defaults to one turn, or
    to the last whole turn (closed by one extra sample) when the run is shorter than two turns.
    """
    from ballscrew_ros.analysis.dbb.fit import fit_circle

    t_x, t_y = np.asarray(t_x, dtype=float), np.asarray(t_y, dtype=float)
    common, ix, iy = np.intersect1d(np.round(t_x, 9), np.round(t_y, 9), return_indices=True)
    if common.size < 16:
        raise ValueError(f"the x and y axes share only {common.size} time stamps; a circle needs both at once")
    cols = [np.asarray(a, dtype=float)[ix] for a in (x, x_ref)] + [
        np.asarray(a, dtype=float)[iy] for a in (y, y_ref)
    ]
    ok = np.logical_and.reduce([np.isfinite(c) for c in cols])
    t = t_x[ix][ok]
    xs, xr, ys, yr = (c[ok] for c in cols)
    ref = fit_circle(xr, yr)
    phi = np.unwrap(np.arctan2(yr - ref.centre_y, xr - ref.centre_x))
    rate = float(np.polyfit(t - t[0], phi, 1)[0])
    if rate == 0.0:
        raise ValueError("the reference does not turn: not a circular test")
    frequency = abs(rate) / (2.0 * math.pi)
    tq = [
        np.full(t.size, np.nan) if a is None else np.asarray(a, dtype=float)[i][ok]
        for a, i in ((torque_x, ix), (torque_y, iy))
    ]
    return CirclePath(
        t=t,
        x=xs,
        y=ys,
        x_ref=xr,
        y_ref=yr,
        torque_x=tq[0],
        torque_y=tq[1],
        radius=ref.radius,
        frequency_hz=frequency,
        direction="ccw" if rate > 0.0 else "cw",
        controller=controller,
        rate_hz=1.0 / float(np.median(np.diff(t))),
        settle=_default_settle(t, frequency) if settle is None else float(settle),
    )


def _default_settle(t: np.ndarray, frequency: float) -> float:
    period, dt = 1.0 / frequency, float(np.median(np.diff(t)))
    if t[-1] - t[0] >= 2.0 * period - 1e-9:
        return float(t[0] + period)
    return float(max(t[0], t[-1] - period - dt))


def simulate_circle(
    controller_name: str,
    radius_mm: float,
    frequency_hz: float,
    direction: Direction = "ccw",
    duration: float | None = None,
    rate_hz: float = 1000.0,
    settle: float | None = None,
    config: ControllerConfig | None = None,
    y_config: ControllerConfig | None = None,
    y_coupling: BacklashParams | None = None,
    **sim_kwargs: Any,
) -> CirclePath:
    """Run the circle on two independent axes (two plants, two ``controller_name`` controllers).

    ``duration`` (s) defaults to ``settle`` + one turn; ``settle`` (s, default one turn) is the run-in before
    the analysed turns. ``config`` sets both axes' controller (default: the §6 gains), ``y_config`` the y axis
    alone (mismatched axes: a servo mismatch), ``y_coupling`` the y axis' backlash alone (``coupling`` sets
    both). Other keyword arguments go to :func:`ballscrew_ros.loop.sim.run`; the path is the tables' travel.
    """
    from ballscrew_ros.loop import sim

    x_ref, y_ref = circle_references(radius_mm, frequency_hz=frequency_hz, direction=direction)
    period = 1.0 / x_ref.frequency_hz
    settle = period if settle is None else float(settle)
    bounds.non_negative("settle", settle)
    duration = settle + period if duration is None else float(duration)
    if not (math.isfinite(duration) and duration >= settle + period):
        raise ValueError(f"duration must cover settle + one turn = {settle + period:g} s, got {duration!r}")
    # one extra sample so that the last whole turn closes on its own start angle
    duration += 1.0 / rate_hz
    sim_kwargs.setdefault("start_on_reference", True)
    ax = sim.run(controller_name, x_ref, duration, rate_hz, config=config, **sim_kwargs)
    y_kwargs = sim_kwargs if y_coupling is None else {**sim_kwargs, "coupling": y_coupling}
    ay = sim.run(
        controller_name, y_ref, duration, rate_hz, config=config if y_config is None else y_config, **y_kwargs
    )
    return CirclePath(
        t=ax.t,
        x=ax.x,
        y=ay.x,
        x_ref=ax.x_reference,
        y_ref=ay.x_reference,
        torque_x=ax.torque,
        torque_y=ay.torque,
        radius=radius_mm * 1e-3,
        frequency_hz=x_ref.frequency_hz,
        direction=as_direction(direction),
        controller=controller_name,
        rate_hz=float(rate_hz),
        settle=settle,
    )


def analyse_circle(path: CirclePath, **kwargs: Any) -> CircularRun:
    """ISO 230-4 analysis of the settled whole turns of ``path`` (nominal circle about the origin)."""
    t, x, y = path.measured()
    return analyse_run(t, x, y, path.radius, path.direction, **kwargs)


def bidirectional(cw: CirclePath, ccw: CirclePath, **kwargs: Any) -> BidirectionalTest:
    """G(b), hysteresis and servo-mismatch lag from a CW and a CCW path of the same circle."""
    _, xc, yc = cw.measured()
    _, xa, ya = ccw.measured()
    return analyse_bidirectional(analyse_circle(cw, **kwargs), analyse_circle(ccw, **kwargs), (xc, yc), (xa, ya))


def circular_test(
    controller_name: str, radius_mm: float, frequency_hz: float, rate_hz: float = 1000.0, **kwargs: Any
) -> tuple[BidirectionalTest, CirclePath, CirclePath]:
    """Simulate CW and CCW and analyse them together: (test, cw path, ccw path)."""
    cw = simulate_circle(controller_name, radius_mm, frequency_hz, "cw", rate_hz=rate_hz, **kwargs)
    ccw = simulate_circle(controller_name, radius_mm, frequency_hz, "ccw", rate_hz=rate_hz, **kwargs)
    return bidirectional(cw, ccw), cw, ccw
