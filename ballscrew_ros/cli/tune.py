"""``python -m ballscrew_ros tune``: the best gains of a law for an axis, by constrained Bayesian optimisation.

optuna's TPE sampler (seeded, multivariate) over the law's gains, each trial a run of the compiled offline 1 kHz
loop on the chapter's scenarios (:mod:`ballscrew_ros.studies.tune`), on ``--workers`` processes or a Dask cluster
(``--scheduler tcp://host:8786``). The study is stored in ``DIR/study.db`` (SQLite; the same command resumes it,
``optuna-dashboard sqlite:///DIR/study.db`` shows it); the best feasible gains go to ``DIR/best_params.yaml``, a
controller params file for ``ros2 run ballscrew_ros controller --ros-args --params-file`` and ``bringup
--params-file``, verified once by a lockstep graph run (its max |e| must equal the offline loop's bit for bit).
doc/tuning.md has the details.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json

VERIFY_SCENARIO = "sine_1mm_1hz"
"""The scenario of the lockstep check (2 s, two reversals)."""


def _epilog() -> str:
    from ballscrew_ros.studies.tune import CONSTRAINTS, GAINS, OBJECTIVES

    lines = ["objectives (--objective, minimised):"]
    lines += [f"  {name:<13} {m.doc}" for name, m in OBJECTIVES.items()]
    lines += ["constraints (--constraints, met when <= 0; default all):"]
    lines += [f"  {name:<13} {m.doc}" for name, m in CONSTRAINTS.items()]
    lines += ["gains tuned (log-uniform, the §6 value ×/÷ 10 unless --bounds):"]
    lines += [f"  {law:<13} {', '.join(names)}" for law, names in GAINS.items()]
    return "\n".join(lines)


def _bound(text: str) -> tuple[str, tuple[float, float]]:
    try:
        name, rng = text.split("=", 1)
        lo, hi = (float(v) for v in rng.split(":", 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LO:HI, got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise argparse.ArgumentTypeError(f"expected finite LO < HI, got {text!r}")
    return name.strip(), (lo, hi)


def _names(choices: Any) -> Any:
    def parse(text: str) -> tuple[str, ...]:
        names = tuple(v.strip() for v in text.split(",") if v.strip())
        bad = [n for n in names if n not in choices]
        if bad:
            raise argparse.ArgumentTypeError(f"unknown {bad}; choose from {', '.join(choices)}")
        return names

    return parse


def parser() -> argparse.ArgumentParser:
    from ballscrew_ros.loop.trajectory import SCENARIOS
    from ballscrew_ros.studies.tune import CONSTRAINTS, GAINS, OBJECTIVES

    p = argparse.ArgumentParser(
        prog="python -m ballscrew_ros tune",
        description=__doc__,
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--controller", choices=tuple(GAINS), required=True, help="the law tuned")
    p.add_argument(
        "--axis", type=checks.axis_file, metavar="FILE", help="axis description file (default: Table 2)"
    )
    p.add_argument("--objective", choices=tuple(OBJECTIVES), default="worst_error", help="default worst_error")
    p.add_argument(
        "--constraints",
        type=_names(tuple(CONSTRAINTS)),
        default=tuple(CONSTRAINTS),
        help=f"comma-separated, default {','.join(CONSTRAINTS)}",
    )
    p.add_argument("--trials", type=checks.positive_int, default=100, help="complete trials in the study (100)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    p.add_argument(
        "--scenarios",
        type=_names(tuple(SCENARIOS)),
        default=tuple(SCENARIOS),
        help="comma-separated, default the chapter's four",
    )
    p.add_argument(
        "--bounds",
        type=_bound,
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="search range of one gain (repeatable)",
    )
    p.add_argument("--torque-limit", type=checks.positive, help="N·m (default: the axis file's, else 100)")
    p.add_argument("--chatter-bound", type=checks.positive, help="N·m/s (default: the chapter's gains' worst)")
    p.add_argument("--circle-radius-mm", type=checks.positive, default=5.0, help="circle_g: radius (5 mm)")
    p.add_argument("--feed-mm-min", type=checks.positive, default=1000.0, help="circle_g: feed (1000 mm/min)")
    p.add_argument(
        "--batch",
        type=checks.positive_int,
        default=2,
        help="trials asked at once (2; it shapes the study, the workers do not)",
    )
    p.add_argument("--startup", type=checks.positive_int, help="random trials first (default max(5, 2·gains))")
    p.add_argument("--workers", type=checks.positive_int, default=2, help="local worker processes (2)")
    p.add_argument("--scheduler", help="Dask distributed scheduler address (tcp://host:port)")
    p.add_argument("--out", type=checks.output_folder, metavar="DIR", help="default tune_<controller>_<objective>")
    p.add_argument("--top", type=checks.positive_int, default=5, help="best trials listed (5)")
    p.add_argument("--no-verify", action="store_true", help="skip the lockstep graph run of the best gains")
    p.add_argument("--no-plots", action="store_true", help="no history / importance PNGs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    return p


# -------------------------------------------------------------------------------------------------- verify


def verify_lockstep(
    problem: Any,
    params: dict[str, float],
    params_file: Path,
    scenario: str = VERIFY_SCENARIO,
    timeout: float = 300.0,
) -> dict[str, Any]:
    """Run ``bringup --mode lockstep --params-file params_file`` on ``scenario`` and the offline loop with the
    same gains; their max |e| and final e (µm) must be equal (``equal``), as must the samples."""
    import numpy as np

    from ballscrew_ros.graph.axes import start_params
    from ballscrew_ros.loop import sim
    from ballscrew_ros.loop.trajectory import SCENARIOS
    from ballscrew_ros.physics.params import MECHANICS, TRUE

    ref, duration = SCENARIOS[scenario], sim.SCENARIO_DURATIONS[scenario]
    spec = problem.spec(params)
    cfg, kwargs = spec.config(), {}
    friction, l_p = None, MECHANICS.l_p
    if problem.axis is not None:
        from ballscrew_ros.physics.axis_file import load_axis

        axis = load_axis(problem.axis)
        cfg, kwargs = sim.axis_arguments(axis, cfg)
        friction, l_p = axis.friction, axis.mechanics.l_p
    on_ref = sim.starts_on_reference(ref)
    # the graph's controller answers states k = 0..N (N = duration·rate): one sample more than sim.run(duration)
    res = sim.run(
        problem.controller,
        ref,
        duration + 1.0 / problem.rate_hz,
        problem.rate_hz,
        cfg,
        start_on_reference=on_ref,
        **kwargs,
    )
    um = l_p * 1e6
    offline = {
        "error_max_um": float(np.max(np.abs(res.error))) * um,
        "error_final_um": float(res.error[-1]) * um,
        "samples": len(res.t),
    }
    desc = ref.describe()
    argv = [
        sys.executable,
        "-m",
        "ballscrew_ros",
        "bringup",
        "--mode",
        "lockstep",
        "--controller",
        problem.controller,
        "--params-file",
        str(params_file),
        "--duration",
        repr(duration),
        "--reference",
        desc["type"],
        "--amplitude-mm",
        repr(float(desc["amplitude_mm"])),
        "--json",
        "--quiet",
    ]
    if desc["type"] == "sine":
        argv += ["--frequency-hz", repr(float(desc["frequency_hz"]))]
        if float(desc.get("phase", 0.0)):
            argv += ["-p", f"reference:phase={float(desc['phase'])!r}"]
    if problem.axis is not None:
        argv += ["--axis", str(problem.axis)]
    if on_ref:
        for node, values in zip(("plant", "controller"), start_params(ref, friction or TRUE, cfg.nominal_params),
                                strict=True):  # fmt: skip
            argv += [a for name, v in values.items() for a in ("-p", f"{node}:{name}={v!r}")]
    out = subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    result: dict[str, Any] = {
        "scenario": scenario,
        "command": argv[2:],
        "offline": offline,
        "exit": out.returncode,
    }
    try:
        ctl = json.loads(out.stdout.strip().splitlines()[-1])["controller"]
        graph = {
            "error_max_um": ctl.get("error_max_um"),
            "error_final_um": ctl.get("error_final_um"),
            "samples": ctl.get("tracked"),
        }
    except (ValueError, IndexError, KeyError, TypeError):
        graph = None
        result["stderr"] = out.stderr.strip()[-2000:]
    result["graph"] = graph
    result["equal"] = out.returncode == 0 and graph == offline
    return result


# ---------------------------------------------------------------------------------------------------- output


def _gains(params: dict[str, float]) -> str:
    return "  ".join(f"{k}={v:.4g}" for k, v in params.items())


def table(data: dict[str, Any]) -> str:
    lines = [
        f"tune {data['controller']}: objective {data['objective']}, {data['trials']} trials "
        f"({data['evaluated']} run here in {data['elapsed_s']:.1f} s, {data['per_trial_s'] * 1e3:.0f} ms/trial "
        f"wall), seed {data['seed']}",
        "",
        "best trials (* = every constraint met):",
    ]
    cons = data["constraints"]
    head = f"  {'#':>4}  {'objective':>10}  " + "  ".join(f"{c:>13}" for c in cons) + "  gains"
    lines.append(head)
    for t in data["best_trials"]:
        mark = "*" if t["feasible"] else " "
        cells = "  ".join(f"{t['constraints'][c]:>13.4g}" for c in cons)
        chapter = "  (chapter)" if t["chapter"] else ""
        lines.append(f" {mark}{t['number']:>4}  {t['value']:>10.4g}  {cells}  {_gains(t['params'])}{chapter}")
    lines += [
        "",
        f"chapter's gains: {_gains(data['chapter_params'])}  objective {data['chapter_value']:.4g}",
        f"tuned gains:     {_gains(data['best_params'])}  objective {data['best_value']:.4g}",
        "",
        f"  {'scenario':<14} {'chapter um':>11} {'tuned um':>10} {'ratio':>7}   {'chatter N·m/s':>22}",
    ]
    for s, r in data["improvement"].items():
        lines.append(
            f"  {s:<14} {r['chapter_um']:>11.4g} {r['tuned_um']:>10.4g} {r['ratio']:>7.3f}   "
            f"{r['chapter_chatter']:>10.4g} -> {r['tuned_chatter']:<10.4g}"
        )
    lines.append("  (max |e|: a step's after 0.2 s; circle_G: ISO 230-4 G)")
    v = data.get("verify")
    if v:
        state = "EQUAL" if v["equal"] else "DIFFERENT"
        graph = v["graph"] or {}
        lines.append(
            f"lockstep check on {v['scenario']}: graph max |e| {graph.get('error_max_um')} um, offline "
            f"{v['offline']['error_max_um']} um: {state}"
        )
    lines.append(f"study {data['storage']} ({data['study']}); params file {data['params_file']}")
    for name in data["plots"]:
        lines.append(f"plot {name}")
    return "\n".join(lines)


def _trial_record(t: Any) -> dict[str, Any]:
    from ballscrew_ros.studies.tune import feasible

    return {
        "number": t.number,
        "value": t.value,
        "params": dict(t.params),
        "constraints": dict(t.constraints),
        "feasible": feasible(t),
        "chapter": bool(t.user_attrs.get("chapter")),
    }


# ------------------------------------------------------------------------------------------------------ main


def main(argv: list[str] | None = None) -> int:
    from ballscrew_ros.studies import tune

    p = parser()
    args = p.parse_args(argv)
    try:
        import optuna  # noqa: F401
    except ImportError:
        p.error("tune needs optuna: pip install 'optuna>=5.0' (requirements.txt pins it; setup.py extra 'tune')")
    out = args.out or Path(f"tune_{args.controller}_{args.objective}")
    try:
        torque = args.torque_limit
        if torque is None and args.axis is not None:
            from ballscrew_ros.physics.axis_file import load_axis

            torque = load_axis(args.axis).torque_limit
        problem = tune.Problem(
            args.controller,
            tune.search_space(args.controller, dict(args.bounds)),
            scenarios=args.scenarios,
            objective=args.objective,
            constraints=args.constraints,
            torque_limit=torque or tune.TORQUE_LIMIT,
            chatter_bound=args.chatter_bound,
            circle=(args.circle_radius_mm, args.feed_mm_min),
            axis=None if args.axis is None else str(args.axis),
        )
        out.mkdir(parents=True, exist_ok=True)
        storage = f"sqlite:///{(out / 'study.db').resolve()}"
        from tqdm import tqdm

        with tune.Runner(workers=args.workers, scheduler=args.scheduler) as runner:
            problem.prepare(runner)
            study = tune.open_study(problem, args.seed, storage, n_startup_trials=args.startup)
            done = len([t for t in study.get_trials(deepcopy=False) if t.state.name == "COMPLETE"])
            bar = tqdm(
                total=args.trials,
                initial=min(done, args.trials),
                unit="trial",
                file=sys.stderr,
                disable=args.no_progress,
                dynamic_ncols=True,
            )

            def progress(row: dict[str, Any]) -> None:
                value, _ = problem.judge(row)
                bar.set_postfix_str(f"#{row['number']} {args.objective} {value:.4g}")
                bar.update()

            import time

            t0 = time.perf_counter()
            rows = tune.optimise(problem, study, args.trials, runner, batch=args.batch, progress=progress)
            elapsed = time.perf_counter() - t0
            bar.close()
            best = tune.best_trials(study, args.top)
            if not best or not tune.feasible(best[0]):
                print("error: no trial meets the constraints; widen --bounds or relax them", file=sys.stderr)
                return 1
            params = dict(best[0].params)
            tuned, chapter = runner.map([tune.full_spec(problem, params), tune.full_spec(problem, None)])
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            f"interrupted: the study in {out / 'study.db'} keeps its complete trials; the same command resumes",
            file=sys.stderr,
        )
        return 130
    params_file = out / "best_params.yaml"
    tune.write_params_file(
        params_file,
        args.controller,
        params,
        problem.fixed,
        comment=f"python -m ballscrew_ros tune: {study.study_name}, trial {best[0].number}, "
        f"{args.objective} {best[0].value:.6g}",
    )
    baseline = problem.baseline
    problem.baseline = chapter  # the improvement on all four scenarios
    improvement = tune.improvement(problem, tuned)
    problem.baseline = baseline
    chapter_trial = next((t for t in study.get_trials(deepcopy=False) if t.user_attrs.get("chapter")), None)
    data: dict[str, Any] = {
        "controller": args.controller,
        "objective": args.objective,
        "constraints": list(problem.constraints),
        "seed": args.seed,
        "trials": len(study.get_trials(deepcopy=False, states=(best[0].state,))),
        "evaluated": len(rows),
        "elapsed_s": elapsed,
        "per_trial_s": elapsed / len(rows) if rows else math.nan,
        "dims": problem.describe()["dims"],
        "best_trials": [_trial_record(t) for t in best],
        "best_params": params,
        "best_value": best[0].value,
        "chapter_params": problem.chapter_params(),
        "chapter_value": chapter_trial.value if chapter_trial else math.nan,
        "improvement": improvement,
        "tuned_figures": tuned,
        "chapter_figures": chapter,
        "storage": storage,
        "study": study.study_name,
        "params_file": str(params_file),
        "plots": [],
        "verify": None,
    }
    if not args.no_plots:
        from ballscrew_ros.analysis import tune_plots

        data["plots"].append(str(tune_plots.plot_history(study, out / "history.png", args.objective)))
        data["importances"] = tune_plots.importances(study)
        if data["importances"]:
            data["plots"].append(str(tune_plots.plot_importance(data["importances"], out / "importance.png")))
    code = 0
    if not args.no_verify:
        data["verify"] = verify_lockstep(problem, params, params_file)
        if not data["verify"]["equal"]:
            code = 1
    (out / "result.json").write_text(to_json(data, indent=1, default=str) + "\n", encoding="utf-8")
    print(to_json(data, default=str) if args.json else table(data))
    if code:
        print(f"error: the lockstep graph run differs from the offline loop: {data['verify']}", file=sys.stderr)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
