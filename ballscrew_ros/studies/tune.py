"""Gain tuning: constrained Bayesian optimisation (optuna's TPE) over the compiled offline 1 kHz closed loop.

A :class:`Problem` names the law, its search space (:func:`search_space`: the gains of :data:`GAINS`, log-uniform
a decade either side of the law's §6 value, clipped to the :class:`~ballscrew_ros.control.config.Option` bounds of
the ControllerConfig field), the scenarios (the chapter's four of :data:`~ballscrew_ros.loop.trajectory.SCENARIOS`,
their :data:`~ballscrew_ros.loop.sim.SCENARIO_DURATIONS`), one objective of :data:`OBJECTIVES` and the
constraints of :data:`CONSTRAINTS` (a value ≤ 0 is met, optuna's convention). A trial is :func:`evaluate` of a
picklable :class:`TrialSpec` in whatever process runs it: the §6 figures of every scenario
(:func:`~ballscrew_ros.analysis.metrics.scenario_figures`) and, for ``circle_g``, the §7 circle's G. Trials are
asked in batches of a fixed size, run serially, on a local process pool or a Dask cluster (:class:`Runner`, as
:class:`~ballscrew_ros.studies.grid.Sweep`), and told in trial order: with a seed the study is the same whatever
runs it. The sampler is ``TPESampler(seed, multivariate=True)`` with each trial's constraints set by name
(``trial.set_constraint``, optuna 5's replacement of the deprecated ``constraints_func``): optuna's GPSampler needs
torch, which the project does not pull.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

from ballscrew_ros import bounds
from ballscrew_ros.control.config import CHAPTER_GAINS, ControllerConfig, options
from ballscrew_ros.physics.params import MECHANICS

GAINS: dict[str, tuple[str, ...]] = {
    "smc": ("lam", "eta", "phi"),
    "csmc": ("lam", "eta", "phi"),
    "fsmc": ("lam", "fuzzy_s_scale", "fuzzy_sc_scale", "fuzzy_out_scale"),
}
"""The gains tuned per law (FSMC has no η, φ: its robust part is the fuzzy K_f of its scaling factors)."""

DECADES = 1.0
"""Default search range: the §6 value ×/÷ 10^DECADES (log-uniform)."""

TORQUE_LIMIT = 100.0
"""N·m: the plant node's saturation (``max_torque``), which the offline loop does not model."""

STEP_SETTLE = 0.2
"""s: a step's max |e| is taken after this (its raw jump is the step), as ``settled_max_error_um``."""

DIVERGENCE_MM = 2.0
"""A run whose |e| exceeds this (mm of travel) stops as diverged (the 1 mm step starts at 1 mm)."""

DIVERGED = 1e9
"""Objective value told for a trial whose runs diverged (it is infeasible as well)."""

CIRCLE_RADIUS_MM = 5.0
CIRCLE_FEED_MM_MIN = 1000.0


# ---------------------------------------------------------------------------------------------- search space


@dataclass(frozen=True)
class Dimension:
    """One tuned gain: ControllerConfig field ``name``, searched on [lo, hi] (log-uniform if ``log``)."""

    name: str
    lo: float
    hi: float
    chapter: float
    unit: str = ""
    help: str = ""
    log: bool = True


def search_space(
    controller: str, bounds: dict[str, tuple[float, float]] | None = None, decades: float = DECADES
) -> tuple[Dimension, ...]:
    """The :data:`GAINS` of ``controller``: [v/10^d, v·10^d] about the §6 value v (``bounds`` override per name),
    clipped to the field's Option bounds (ValueError for a bound outside them or an unknown name)."""
    if controller not in GAINS:
        raise ValueError(f"unknown controller {controller!r}; choose one of {sorted(GAINS)}")
    bounds = dict(bounds or {})
    unknown = set(bounds) - set(GAINS[controller])
    if unknown:
        raise ValueError(f"--bounds: {sorted(unknown)} not tuned for {controller}; its gains: {GAINS[controller]}")
    chapter = ControllerConfig.for_controller(controller)
    opts = {o.name: o for o in options()}
    out = []
    for name in GAINS[controller]:
        opt, value = opts[name], float(getattr(chapter, name))
        lo, hi = bounds.get(name, (value / 10.0**decades, value * 10.0**decades))
        floor = opt.lo if opt.lo is not None else -math.inf
        ceil = opt.hi if opt.hi is not None else math.inf
        if name in bounds and not (floor <= lo < hi <= ceil and (lo > floor or not opt.lo_open)):
            raise ValueError(
                f"--bounds {name}: need {floor:g} {'<' if opt.lo_open else '<='} lo < hi <= {ceil:g}, "
                f"got {lo:g}:{hi:g}"
            )
        lo, hi = max(lo, floor), min(hi, ceil)
        out.append(Dimension(name, lo, hi, value, opt.unit, opt.help, log=lo > 0.0))
    return tuple(out)


# ------------------------------------------------------------------------------------------------- one trial


@dataclass(frozen=True)
class TrialSpec:
    """One evaluation: ``controller`` with ``params`` (+ ``fixed`` overrides) on ``scenarios`` for their
    ``durations`` (s) at ``rate_hz``, and the §7 CCW ``circle`` (radius mm, feed mm/min) if given; ``axis``: an
    axis description file (:func:`~ballscrew_ros.physics.axis_file.load_axis`) for the plant, else Table 2 true."""

    controller: str
    params: tuple[tuple[str, float], ...]
    scenarios: tuple[str, ...]
    durations: tuple[float, ...]
    rate_hz: float = 1000.0
    fixed: tuple[tuple[str, Any], ...] = ()
    circle: tuple[float, float] | None = None
    number: int = -1
    axis: str | None = None

    def config(self) -> ControllerConfig:
        overrides = {**dict(self.fixed), **dict(self.params), "dt": 1.0 / self.rate_hz}
        return ControllerConfig.for_controller(self.controller, **overrides)


KEPT = ("max_error_um", "settled_max_error_um", "rms_error_um", "max_torque", "chatter")


def scenario_error(scenario: str, figures: dict[str, Any]) -> float:
    """The scenario's max |e| (µm): ``max_error_um``; a step's after :data:`STEP_SETTLE` (its jump is the step)."""
    return float(figures["settled_max_error_um" if scenario.startswith("step") else "max_error_um"])


def evaluate(spec: TrialSpec) -> dict[str, Any]:
    """Run ``spec`` (in the calling process): per scenario the figures of :data:`KEPT` and ``error_um``
    (:func:`scenario_error`); ``circle`` {G_um, max_torque, chatter}; ``diverged`` (the reason, or None: the
    runs after a diverged one are not made); ``wall_s``."""
    from ballscrew_ros.analysis import metrics
    from ballscrew_ros.loop import sim
    from ballscrew_ros.loop.trajectory import SCENARIOS

    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "number": spec.number,
        "params": dict(spec.params),
        "scenarios": {},
        "circle": None,
        "diverged": None,
    }
    limit = DIVERGENCE_MM * 1e-3 / MECHANICS.l_p  # rad of the chapter's screw
    try:
        cfg = spec.config()
        axis = None
        if spec.axis is not None:
            from ballscrew_ros.physics.axis_file import load_axis

            axis = load_axis(spec.axis)
        for name, duration in zip(spec.scenarios, spec.durations, strict=True):
            ref = SCENARIOS[name]
            run_cfg, kwargs = (cfg, {}) if axis is None else sim.axis_arguments(axis, cfg)  # a new plant each run
            res = sim.run(
                spec.controller,
                ref,
                duration,
                spec.rate_hz,
                run_cfg,
                start_on_reference=sim.starts_on_reference(ref),
                divergence_limit=limit,
                **kwargs,
            )
            figs = metrics.scenario_figures(res)
            kept = {k: float(figs[k]) for k in KEPT}
            kept["error_um"] = scenario_error(name, figs)
            row["scenarios"][name] = kept
        if spec.circle is not None:
            row["circle"] = circle_figures(spec.controller, cfg, *spec.circle, rate_hz=spec.rate_hz, limit=limit)
    except (sim.SimulationDiverged, ValueError) as exc:  # ValueError: a non-finite figure of a wild run
        row["diverged"] = str(exc)
    row["wall_s"] = time.perf_counter() - t0
    return row


def circle_figures(
    controller: str,
    cfg: ControllerConfig,
    radius_mm: float,
    feed_mm_min: float,
    rate_hz: float = 1000.0,
    limit: float = 100.0,
) -> dict[str, float]:
    """G (µm, ISO 230-4 circular deviation) of the §7 CCW circle at ``feed_mm_min``, worst torque and chatter."""
    from ballscrew_ros.analysis import metrics
    from ballscrew_ros.studies.circle import analyse_circle, circle_frequency, simulate_circle

    f = circle_frequency(radius_mm, feed_mm_min)
    path = simulate_circle(controller, radius_mm, f, "ccw", rate_hz=rate_hz, config=cfg, divergence_limit=limit)
    run = analyse_circle(path)
    torque = max(float(abs(path.torque_x).max()), float(abs(path.torque_y).max()))
    tv = max(metrics.chatter(path.t, path.torque_x), metrics.chatter(path.t, path.torque_y))
    return {"G_um": float(run.circular_deviation) * 1e6, "max_torque": torque, "chatter": tv}


# ------------------------------------------------------------------------------ objectives and constraints


@dataclass(frozen=True)
class Measure:
    """A named function of a trial's row (and the problem: its chapter baseline and limits) to a float."""

    name: str
    fn: Callable[[dict[str, Any], Problem], float]
    needs_circle: bool = False

    @property
    def doc(self) -> str:
        return " ".join((self.fn.__doc__ or "").split())

    def __call__(self, row: dict[str, Any], problem: Problem) -> float:
        return float(self.fn(row, problem))


def _errors(row: dict[str, Any]) -> dict[str, float]:
    return {s: f["error_um"] for s, f in row["scenarios"].items()}


def worst_error(row: dict[str, Any], problem: Problem) -> float:
    """max over the scenarios of max |e| (µm; a step's after 0.2 s)."""
    return max(_errors(row).values())


def worst_ratio(row: dict[str, Any], problem: Problem) -> float:
    """max over the scenarios of max |e| / the chapter's gains' max |e| (1: the chapter on its worst scenario)."""
    base = _errors(problem.baseline)
    return max(e / base[s] for s, e in _errors(row).items())


def mean_ratio(row: dict[str, Any], problem: Problem) -> float:
    """mean over the scenarios of max |e| / the chapter's gains' (each scenario weighted by 1 / the chapter's)."""
    base = _errors(problem.baseline)
    ratios = [e / base[s] for s, e in _errors(row).items()]
    return sum(ratios) / len(ratios)


def circle_g(row: dict[str, Any], problem: Problem) -> float:
    """G (µm), the ISO 230-4 circular deviation of the §7 CCW circle (radius --circle-radius-mm, --feed-mm-min)."""
    return row["circle"]["G_um"]


def chatter(row: dict[str, Any], problem: Problem) -> float:
    """mean over the scenarios of the torque's total variation per second, Σ|Δu| / duration (N·m/s)."""
    values = [f["chatter"] for f in row["scenarios"].values()]
    return sum(values) / len(values)


def _runs(row: dict[str, Any]) -> list[dict[str, Any]]:
    return [*row["scenarios"].values(), *([row["circle"]] if row["circle"] else [])]


def torque_limit(row: dict[str, Any], problem: Problem) -> float:
    """max |u| over every run − the torque limit (--torque-limit, N·m; default the axis file's, else 100, the
    plant node's saturation): the limit is never reached (a law clipped at it breaks this)."""
    return max((r["max_torque"] for r in _runs(row)), default=0.0) - problem.torque_limit * (1.0 - 1e-9)


def chatter_bound(row: dict[str, Any], problem: Problem) -> float:
    """max over every run of the torque's total variation per second − the bound (--chatter-bound, N·m/s;
    default the chapter's gains' own worst): no more chatter than that."""
    return max((r["chatter"] for r in _runs(row)), default=0.0) - problem.chatter_limit


def divergence(row: dict[str, Any], problem: Problem) -> float:
    """1 if a run diverged (non-finite, or |e| beyond 2 mm of travel), else 0: no divergence."""
    return 1.0 if row["diverged"] else 0.0


OBJECTIVES: dict[str, Measure] = {
    m.name: m
    for m in (
        Measure("worst_error", worst_error),
        Measure("worst_ratio", worst_ratio),
        Measure("mean_ratio", mean_ratio),
        Measure("circle_g", circle_g, needs_circle=True),
        Measure("chatter", chatter),
    )
}
"""Objectives (minimised), by name."""

CONSTRAINTS: dict[str, Measure] = {
    m.name: m
    for m in (
        Measure("torque_limit", torque_limit),
        Measure("chatter_bound", chatter_bound),
        Measure("divergence", divergence),
    )
}
"""Constraints (met when ≤ 0), by name."""


# -------------------------------------------------------------------------------------------------- problem


@dataclass
class Problem:
    """What is tuned and how it is judged. ``baseline`` (the chapter's gains' row) is set by :meth:`prepare`."""

    controller: str
    dims: tuple[Dimension, ...]
    scenarios: tuple[str, ...] = ("step_1mm", "sine_0.01mm", "sine_5mm", "sine_1mm_1hz")
    durations: tuple[float, ...] | None = None
    objective: str = "worst_error"
    constraints: tuple[str, ...] = tuple(CONSTRAINTS)
    torque_limit: float = TORQUE_LIMIT
    chatter_bound: float | None = None
    circle: tuple[float, float] = (CIRCLE_RADIUS_MM, CIRCLE_FEED_MM_MIN)
    rate_hz: float = 1000.0
    fixed: tuple[tuple[str, Any], ...] = ()
    axis: str | None = None
    baseline: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from ballscrew_ros.loop.sim import SCENARIO_DURATIONS
        from ballscrew_ros.loop.trajectory import SCENARIOS

        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r}; choose one of {list(OBJECTIVES)}")
        bad = [c for c in self.constraints if c not in CONSTRAINTS]
        if bad:
            raise ValueError(f"unknown constraint(s) {bad}; choose from {list(CONSTRAINTS)}")
        bad = [s for s in self.scenarios if s not in SCENARIOS]
        if bad or not self.scenarios:
            raise ValueError(f"unknown scenario(s) {bad}; choose from {list(SCENARIOS)}")
        if self.durations is None:
            self.durations = tuple(SCENARIO_DURATIONS[s] for s in self.scenarios)
        durations = self.durations
        if len(durations) != len(self.scenarios) or not all(d > 0 and math.isfinite(d) for d in durations):
            raise ValueError(f"need one finite duration > 0 per scenario, got {self.durations!r}")
        bounds.positive("torque_limit", self.torque_limit)
        ControllerConfig.for_controller(self.controller, **dict(self.fixed))
        if self.axis is not None and self.uses_circle:
            raise ValueError("circle_g with an axis file: the circle's two axes take no plant of their own yet")

    @property
    def uses_circle(self) -> bool:
        return OBJECTIVES[self.objective].needs_circle

    @property
    def chatter_limit(self) -> float:
        """The chatter bound: given, or the chapter's gains' worst run (N·m/s)."""
        if self.chatter_bound is not None:
            return self.chatter_bound
        return max(r["chatter"] for r in _runs(self.baseline))

    def spec(self, params: dict[str, float], number: int = -1) -> TrialSpec:
        return TrialSpec(
            self.controller,
            tuple((d.name, float(params[d.name])) for d in self.dims),
            self.scenarios,
            tuple(self.durations or ()),
            self.rate_hz,
            self.fixed,
            self.circle if self.uses_circle else None,
            number,
            self.axis,
        )

    def chapter_params(self) -> dict[str, float]:
        return {d.name: d.chapter for d in self.dims}

    def prepare(self, runner: Runner | None = None) -> dict[str, Any]:
        """Evaluate the chapter's gains (the baseline of ratios, of the default chatter bound, of the report)."""
        spec = self.spec(self.chapter_params(), number=-1)
        self.baseline = (runner or Runner(workers=1)).map([spec])[0]
        if self.baseline["diverged"]:
            raise ValueError(f"the chapter's gains diverge on this problem: {self.baseline['diverged']}")
        return self.baseline

    def judge(self, row: dict[str, Any]) -> tuple[float, dict[str, float]]:
        """(objective value, {constraint: value}) of a row; a diverged row's objective is :data:`DIVERGED`."""
        cons = {c: CONSTRAINTS[c](row, self) for c in self.constraints}
        if row["diverged"]:
            return DIVERGED, cons
        value = OBJECTIVES[self.objective](row, self)
        return (value if math.isfinite(value) else DIVERGED), cons

    def describe(self) -> dict[str, Any]:
        """The settings that make the study (stored with it: a resume must match them)."""
        return {
            "controller": self.controller,
            "dims": [asdict(d) for d in self.dims],
            "scenarios": list(self.scenarios),
            "durations": list(self.durations or ()),
            "objective": self.objective,
            "constraints": list(self.constraints),
            "torque_limit": self.torque_limit,
            "chatter_bound": self.chatter_bound,
            "circle": list(self.circle) if self.uses_circle else None,
            "rate_hz": self.rate_hz,
            "fixed": [list(kv) for kv in self.fixed],
            "axis": self.axis,
        }


# ---------------------------------------------------------------------------------------------------- runner


@dataclass
class Runner:
    """Evaluates batches of specs: serially (``workers`` = 1), on a persistent local process pool, or on the Dask
    cluster at ``scheduler``; results in the order of the specs. Use as a context manager (closes the pool)."""

    workers: int = 2
    scheduler: str | None = None
    _pool: Any = field(default=None, init=False, repr=False)
    _client: Any = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {self.workers!r}")

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def map(self, specs: Sequence[TrialSpec]) -> list[dict[str, Any]]:
        if self.scheduler is not None:
            client = self._dask()
            return client.gather(client.map(evaluate, list(specs), pure=False))
        if self.workers == 1 or len(specs) <= 1:
            return [evaluate(s) for s in specs]
        if self._pool is None:
            from ballscrew_ros.studies.grid import _ignore_sigint

            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_ignore_sigint)
        return list(self._pool.map(evaluate, specs))

    def _dask(self) -> Any:
        if self._client is None:
            try:
                from distributed import Client
            except ImportError as exc:  # pragma: no cover - the pinned requirements include it
                raise ValueError("--scheduler needs dask[distributed] (see requirements.txt)") from exc
            self._client = Client(self.scheduler, timeout=10)
        return self._client

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None


# ----------------------------------------------------------------------------------------------------- study


def startup_trials(problem: Problem) -> int:
    """Random trials before TPE models: max(5, 2 × the gains tuned) (the chapter's trial counts as one)."""
    return max(5, 2 * len(problem.dims))


def sampler(seed: int | None, n_startup_trials: int = 5) -> Any:
    """``TPESampler(seed, multivariate=True)``; the constraints reach it as each trial's named
    ``set_constraint`` values (optuna 5's replacement of the deprecated ``constraints_func``). The GP sampler
    would need torch."""
    import optuna

    return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=n_startup_trials)


def open_study(
    problem: Problem,
    seed: int | None,
    storage: str | None = None,
    name: str | None = None,
    n_startup_trials: int | None = None,
) -> Any:
    """The study ``name`` of ``storage`` (an RDB URL, e.g. ``sqlite:///DIR/study.db``; None: in memory), made or
    resumed; ValueError if it exists with other settings than ``problem``'s."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    name = name or f"{problem.controller}-{problem.objective}-seed{seed}"
    study = optuna.create_study(
        study_name=name,
        storage=storage,
        direction="minimize",
        load_if_exists=True,
        sampler=sampler(seed, n_startup_trials or startup_trials(problem)),
    )
    described = json.loads(json.dumps(problem.describe()))
    stored = study.user_attrs.get("problem")
    if stored is None:
        study.set_user_attr("problem", described)
        study.set_user_attr("seed", seed)
    elif stored != described:
        diff = sorted(k for k in described if described[k] != stored.get(k))
        raise ValueError(
            f"study {name!r} in {storage} was made with other settings ({', '.join(diff)}); "
            f"use another --out or the same settings"
        )
    return study


def distributions(problem: Problem) -> dict[str, Any]:
    import optuna

    return {d.name: optuna.distributions.FloatDistribution(d.lo, d.hi, log=d.log) for d in problem.dims}


def _tell(study: Any, trial: Any, problem: Problem, row: dict[str, Any]) -> None:
    value, cons = problem.judge(row)
    for name, v in cons.items():
        trial.set_constraint(name, v)
    trial.set_user_attr("row", json.loads(json.dumps(row, default=str)))
    study.tell(trial, value)


def optimise(
    problem: Problem,
    study: Any,
    n_trials: int,
    runner: Runner,
    batch: int = 2,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the study until it holds ``n_trials`` complete trials: the chapter's gains first (trial 0, from the
    baseline, no run), then batches of ``batch`` asked trials evaluated by ``runner`` and told in trial order
    (the batch size, not the workers, shapes the study). Ctrl-C: the batch under way is failed, then raised.
    Returns the rows evaluated here."""
    import optuna
    from optuna.trial import TrialState

    if not problem.baseline:
        problem.prepare(runner)
    dist = distributions(problem)
    complete = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if not complete:
        value, cons = problem.judge(problem.baseline)
        study.add_trial(
            optuna.trial.create_trial(
                params=problem.chapter_params(),
                distributions=dist,
                value=value,
                constraints=cons,
                user_attrs={"chapter": True, "row": json.loads(json.dumps(problem.baseline, default=str))},
            )
        )
    rows: list[dict[str, Any]] = []
    left = n_trials - len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    while left > 0:
        trials = [study.ask(dist) for _ in range(min(batch, left))]
        try:
            results = runner.map([problem.spec(t.params, t.number) for t in trials])
        except BaseException:
            for t in trials:
                study.tell(t, state=TrialState.FAIL)
            raise
        for t, row in zip(trials, results, strict=True):
            _tell(study, t, problem, row)
            rows.append(row)
            if progress is not None:
                progress(row)
        left -= len(trials)
    return rows


def feasible(trial: Any) -> bool:
    """Every constraint of ``trial`` met (≤ 0)."""
    return all(c <= 0.0 for c in trial.constraints.values())


def best_trials(study: Any, k: int = 5) -> list[Any]:
    """The ``k`` best complete trials, feasible ones first, by objective value."""
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    return sorted(done, key=lambda t: (not feasible(t), t.value, t.number))[:k]


def improvement(problem: Problem, row: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Per scenario (and the circle if run): the chapter's max |e|, the tuned one and tuned / chapter."""
    out = {}
    for s, f in row["scenarios"].items():
        base = problem.baseline["scenarios"][s]["error_um"]
        out[s] = {
            "chapter_um": base,
            "tuned_um": f["error_um"],
            "ratio": f["error_um"] / base,
            "chapter_chatter": problem.baseline["scenarios"][s]["chatter"],
            "tuned_chatter": f["chatter"],
        }
    if row.get("circle") and problem.baseline.get("circle"):
        base, mine = problem.baseline["circle"]["G_um"], row["circle"]["G_um"]
        out["circle_G"] = {
            "chapter_um": base,
            "tuned_um": mine,
            "ratio": mine / base,
            "chapter_chatter": problem.baseline["circle"]["chatter"],
            "tuned_chatter": row["circle"]["chatter"],
        }
    return out


def full_spec(problem: Problem, params: dict[str, float] | None) -> TrialSpec:
    """``params`` (None: the chapter's gains) on all four scenarios (the problem's durations where it has them)
    and the circle if the objective uses it: the improvement table's run."""
    from ballscrew_ros.loop.sim import SCENARIO_DURATIONS
    from ballscrew_ros.loop.trajectory import SCENARIOS

    names = tuple(SCENARIOS)
    given = dict(zip(problem.scenarios, problem.durations or (), strict=True))
    durations = tuple(given.get(s, SCENARIO_DURATIONS[s]) for s in names)
    values = problem.chapter_params() if params is None else params
    gains = tuple((d.name, float(values[d.name])) for d in problem.dims)
    circle = problem.circle if problem.uses_circle else None
    return TrialSpec(
        problem.controller, gains, names, durations, problem.rate_hz, problem.fixed, circle, axis=problem.axis
    )


# ---------------------------------------------------------------------------------------------- params file


def params_document(
    controller: str, params: dict[str, Any], fixed: Sequence[tuple[str, Any]] = ()
) -> dict[str, Any]:
    """The ROS 2 params YAML of the controller node: ``controller: {ros__parameters: {controller: law, ...}}``
    (the gains by their node parameter names, the ControllerConfig fields')."""
    values = {"controller": controller, **{k: v for k, v in fixed}, **{k: float(v) for k, v in params.items()}}
    return {"controller": {"ros__parameters": values}}


def write_params_file(
    path: Any, controller: str, params: dict[str, Any], fixed: Sequence[tuple[str, Any]] = (), comment: str = ""
) -> None:
    """Write :func:`params_document` to ``path`` (floats as repr: the values read back bit for bit)."""
    import yaml

    head = "".join(f"# {line}\n" for line in comment.splitlines())
    text = yaml.safe_dump(params_document(controller, params, fixed), sort_keys=False)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(head + text)


def chapter_gains(controller: str) -> dict[str, float]:
    """The §6 values of the tuned gains of ``controller``."""
    cfg = ControllerConfig.for_controller(controller)
    return {name: float(getattr(cfg, name)) for name in GAINS[controller]} if controller in CHAPTER_GAINS else {}
