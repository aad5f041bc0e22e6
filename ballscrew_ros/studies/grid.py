"""Grid runner: network delay × loss × controller (× friction mismatch) on the offline 1 kHz closed loop.

Each run is ``sim.simulate`` with the :mod:`ballscrew_ros.loop.impairment` link between controller and plant, built
from a picklable :class:`RunSpec` in the worker that runs it (nothing shared between runs). Runs go to a local
process pool (``workers``, default 2 = this machine's cores) or, given a scheduler address, to a Dask
distributed cluster.

Stability (what "loses stability" means here): a run is **stable** when it stays finite, its error never
exceeds ``limit_um`` of travel (default 1 mm: ``sim.SimulationDiverged`` stops it otherwise) and the worst
error over the last ``tail`` fraction of the run (default 20 %) is at most ``stable_um`` (default 50 µm). The
error is x − x_r of the *true* plant state, not of the delayed measurement.

Mismatch: :func:`mismatch_draws` draws plant friction sets around Table 2 ``true``: each of σ₀, σ₁, σ₂, F_C,
F_S, v_s times an independent log-normal factor e^{N(0, spread²)}, F_S ≥ F_C kept by sorting the pair. The
controllers keep their ``nominal`` (f̂) and ``bound`` (F̃) presets — the robustness claim of §4-§5.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ballscrew_ros import bounds
from ballscrew_ros.physics.params import TRUE, FrictionParams

DEFAULT_SCENARIO = "sine_5mm"
DEFAULT_DURATION = 2.0
FRICTION_FIELDS = ("sigma0", "sigma1", "sigma2", "Fc", "Fs", "vs")


@dataclass(frozen=True)
class RunSpec:
    """One offline run: controller × one-way delay (s) × loss × plant friction, on ``scenario`` for ``duration``
    s. ``delay``, ``jitter`` and ``loss`` apply to ``paths`` (state, command or both); ``overrides`` go to
    :meth:`ControllerConfig.for_controller`; ``draw`` numbers the friction set (-1 = Table 2 true)."""

    controller: str
    delay: float = 0.0
    loss: float = 0.0
    jitter: float = 0.0
    paths: str = "both"
    friction: FrictionParams = TRUE
    draw: int = -1
    scenario: str = DEFAULT_SCENARIO
    duration: float = DEFAULT_DURATION
    seed: int = 0
    command_timeout: float | None = None
    overrides: tuple[tuple[str, Any], ...] = ()
    stable_um: float = 50.0
    limit_um: float = 1000.0
    tail: float = 0.2
    bag_dir: str | None = None

    def __post_init__(self) -> None:
        from ballscrew_ros.control import ControllerConfig
        from ballscrew_ros.loop.impairment import Impairment
        from ballscrew_ros.loop.trajectory import SCENARIOS

        if self.scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {self.scenario!r}; choose one of {sorted(SCENARIOS)}")
        bounds.positive("duration", self.duration)
        for name in ("stable_um", "limit_um"):
            bounds.positive(name, getattr(self, name))
        if not 0.0 < self.tail <= 1.0:
            raise ValueError(f"tail must be in (0, 1], got {self.tail!r}")
        ControllerConfig.for_controller(self.controller, **dict(self.overrides))  # ValueError with the reason
        self.impairment()  # validates delay, jitter, loss, paths, seed, command_timeout
        del Impairment

    def impairment(self) -> Any:
        from ballscrew_ros.loop.impairment import Impairment

        return Impairment.symmetric(
            self.delay, self.jitter, self.loss, self.seed, self.command_timeout, paths=self.paths
        )

    @property
    def label(self) -> str:
        return (
            f"{self.controller}_d{self.delay * 1e3:g}ms_j{self.jitter * 1e3:g}ms_l{self.loss:g}"
            f"_f{self.draw}_s{self.seed}"
        )


def mismatch_draws(
    n: int, seed: int = 0, spread: float = 0.3, base: FrictionParams = TRUE
) -> list[FrictionParams]:
    """``n`` friction sets around ``base``: every parameter times e^{N(0, spread²)}, F_S ≥ F_C (seeded)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"n must be an integer >= 0, got {n!r}")
    bounds.non_negative("spread", spread)
    rng = np.random.default_rng([seed, 0x6D69736D])  # "mism"
    factors = np.exp(rng.normal(0.0, spread, size=(n, len(FRICTION_FIELDS))))
    out = []
    for f in factors:
        values = {name: getattr(base, name) * float(x) for name, x in zip(FRICTION_FIELDS, f, strict=True)}
        values["Fc"], values["Fs"] = sorted((values["Fc"], values["Fs"]))
        out.append(FrictionParams(**values))
    return out


def grid(
    controllers: Sequence[str],
    delays: Sequence[float] = (0.0,),
    losses: Sequence[float] = (0.0,),
    frictions: Sequence[FrictionParams] | None = None,
    **common: Any,
) -> list[RunSpec]:
    """The full product controllers × delays (s) × losses × frictions (default: Table 2 true only)."""
    if not controllers:
        raise ValueError("need at least one controller")
    draws = list(enumerate(frictions)) if frictions else [(-1, TRUE)]
    return [
        RunSpec(controller=c, delay=d, loss=p, friction=f, draw=i, **common)
        for c in controllers
        for d in delays
        for p in losses
        for i, f in draws
    ]


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Run ``spec`` (in whatever process calls it) and return one row: the spec, error figures (µm), link
    counts, ``stable`` and ``status`` (``ok``, ``unstable`` or ``diverged: <reason>``), wall time (s)."""
    from ballscrew_ros.analysis import metrics
    from ballscrew_ros.control import ControllerConfig, make_controller
    from ballscrew_ros.loop import sim
    from ballscrew_ros.loop.impairment import impair
    from ballscrew_ros.loop.trajectory import SCENARIOS
    from ballscrew_ros.physics.axis import BallScrewPlant

    t0 = time.perf_counter()
    ref = SCENARIOS[spec.scenario]
    config = ControllerConfig.for_controller(spec.controller, **dict(spec.overrides))
    ctrl, plant, link = impair(
        make_controller(spec.controller, config), spec.impairment(), BallScrewPlant(spec.friction)
    )
    row: dict[str, Any] = {
        "controller": spec.controller,
        "delay_ms": spec.delay * 1e3,
        "jitter_ms": spec.jitter * 1e3,
        "loss": spec.loss,
        "paths": spec.paths,
        "draw": spec.draw,
        "seed": spec.seed,
        "scenario": spec.scenario,
        "friction": spec.friction.as_dict(),
    }
    limit = spec.limit_um * 1e-6 / plant.mechanics.l_p
    try:
        res = sim.simulate(
            ctrl, ref, spec.duration, rate_hz=1.0 / config.dt, plant=plant,
            start_on_reference=sim.starts_on_reference(ref), divergence_limit=limit,
        )  # fmt: skip
    except sim.SimulationDiverged as exc:
        row.update(
            stable=False, status=f"diverged: {exc}", max_error_um=math.inf, rms_error_um=math.inf,
            tail_max_error_um=math.inf, counts=dict(link.counts), wall_s=time.perf_counter() - t0,
        )  # fmt: skip
        return row
    e = res.error_travel
    tail = metrics.tail_mask(res.t, spec.tail)
    tail_max = metrics.max_abs_um(e[tail])
    stable = bool(np.all(np.isfinite(e))) and tail_max <= spec.stable_um
    row.update(
        stable=stable,
        status="ok" if stable else "unstable",
        max_error_um=metrics.max_abs_um(e),
        rms_error_um=metrics.rms_um(e),
        tail_max_error_um=tail_max,
        max_torque=float(np.max(np.abs(plant.applied))),
        counts=dict(link.counts),
    )
    if spec.bag_dir is not None:
        row["bag"] = _write_bag(spec, res, np.asarray(plant.applied))
    row["wall_s"] = time.perf_counter() - t0
    return row


def _write_bag(spec: RunSpec, res: Any, applied: np.ndarray) -> str:
    """The run as a rosbag2 MCAP bag (the graph's topics) under ``spec.bag_dir``; returns its path."""
    from ballscrew_ros.bag.export import write_run

    path = os.path.join(spec.bag_dir, spec.label)
    # joint_states effort k = torque held over the interval that ended at sample k (README topic contract)
    effort = np.r_[0.0, applied[:-1]]
    write_run(
        path, res.t, res.theta, res.reference, res.torque,
        omega=res.omega, omega_r=res.reference_omega, effort=effort,
        controller_state={"s": res.s, "s_c": res.s_c, "u_eq": res.u_eq, "u_switch": res.u_switch,
                          "torque": res.torque},
        description={"node": "sweep", "controller": spec.controller, "scenario": spec.scenario,
                     "impairment": spec.impairment().as_dict(), "friction": spec.friction.as_dict(),
                     "config": res.config},
    )  # fmt: skip
    return path


@dataclass
class Sweep:
    """Runs specs on ``workers`` local processes, or on the Dask cluster at ``scheduler`` (``tcp://host:port``).

    Ctrl-C (KeyboardInterrupt) stops it: the runs not started are cancelled, those under way finish (the local
    workers ignore SIGINT, so none dies mid-run), and :meth:`run` returns the rows done with ``interrupted``
    set."""

    workers: int = 2
    scheduler: str | None = None
    progress: Callable[[dict[str, Any]], None] | None = None
    elapsed_s: float = field(default=0.0, init=False)
    interrupted: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {self.workers!r}")

    def run(self, specs: Iterable[RunSpec]) -> list[dict[str, Any]]:
        """All rows, in the order of ``specs`` (whatever order they finish in)."""
        specs = list(specs)
        t0 = time.perf_counter()
        rows: list[dict[str, Any] | None] = [None] * len(specs)

        def done(i: int, row: dict[str, Any]) -> None:
            if rows[i] is not None:
                return
            rows[i] = row
            if self.progress is not None:
                self.progress(row)

        try:
            if self.scheduler is not None:
                self._run_dask(specs, done)
            elif self.workers == 1 or len(specs) <= 1:
                for i, spec in enumerate(specs):
                    done(i, run_one(spec))
            else:
                self._run_local(specs, done)
        except KeyboardInterrupt:
            self.interrupted = True
        self.elapsed_s = time.perf_counter() - t0
        return [r for r in rows if r is not None]

    def _run_local(self, specs: list[RunSpec], done: Callable[[int, dict[str, Any]], None]) -> None:
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(specs)), initializer=_ignore_sigint)
        futures = {pool.submit(run_one, spec): i for i, spec in enumerate(specs)}
        try:
            for fut in as_completed(futures):
                done(futures[fut], fut.result())
        except KeyboardInterrupt:  # the runs under way finish; none not started begins
            pool.shutdown(wait=True, cancel_futures=True)
            for fut, i in futures.items():
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    done(i, fut.result())
            raise
        finally:
            pool.shutdown(wait=True)

    def _run_dask(self, specs: list[RunSpec], done: Callable[[int, dict[str, Any]], None]) -> None:
        try:
            from distributed import Client
            from distributed import as_completed as dask_completed
        except ImportError as exc:  # pragma: no cover - the pinned requirements include it
            raise ValueError("--scheduler needs dask[distributed] (see requirements.txt)") from exc
        with Client(self.scheduler, timeout=10) as client:
            futures = client.map(run_one, specs, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            for fut in dask_completed(futures):
                done(index[fut.key], fut.result())


def _ignore_sigint() -> None:
    """A local worker leaves Ctrl-C to the sweep, which stops what is not started and lets its runs end."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _spread(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    finite = a[np.isfinite(a)]
    if len(finite) == 0:
        return {"min": math.inf, "median": math.inf, "max": math.inf}
    return {
        "min": float(finite.min()),
        "median": float(np.median(a)),
        "max": float(a.max()),
    }


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per controller: stability limit and error spread.

    ``first_unstable_delay_ms``: the smallest delay (over the loss-free runs on the true friction) at which the
    controller is unstable, None if stable at every delay tried; ``last_stable_delay_ms`` the largest delay below
    it. Per (delay, loss): runs, stable runs and the min / median / max of RMS and max error (spread over draws).
    """
    out: dict[str, Any] = {}
    for c in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == c]
        base = sorted((r for r in mine if r["loss"] == 0.0 and r["draw"] == -1), key=lambda r: r["delay_ms"])
        if not base:
            base = sorted((r for r in mine if r["loss"] == 0.0), key=lambda r: r["delay_ms"])
        unstable = [r["delay_ms"] for r in base if not r["stable"]]
        first = min(unstable) if unstable else None
        stable_below = [r["delay_ms"] for r in base if r["stable"] and (first is None or r["delay_ms"] < first)]
        cells = {}
        for d, p in dict.fromkeys((r["delay_ms"], r["loss"]) for r in mine):
            cell = [r for r in mine if r["delay_ms"] == d and r["loss"] == p]
            cells[f"{d:g}ms/{p:g}"] = {
                "delay_ms": d,
                "loss": p,
                "runs": len(cell),
                "stable": sum(r["stable"] for r in cell),
                "rms_error_um": _spread([r["rms_error_um"] for r in cell]),
                "max_error_um": _spread([r["max_error_um"] for r in cell]),
            }
        out[c] = {
            "first_unstable_delay_ms": first,
            "last_stable_delay_ms": max(stable_below) if stable_below else None,
            "cells": cells,
        }
    return out
