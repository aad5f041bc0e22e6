"""Gain tuning (studies/tune.py, cli/tune.py) on the real compiled loop: the 2-parameter target against a dense
grid, the same seed giving the same study (serially, on a process pool, on a Dask LocalCluster), the reported best
meeting its constraints, the params file the controller node reads, the CLI's --json and --help.

The scenarios are shortened, the same for the grid and the studies: step 0.3 s, 5·sin t 2 s (one reversal)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from ballscrew_ros.studies import tune

pytestmark = [pytest.mark.numeric, pytest.mark.slow]  # the long runs: ./scripts/test -m slow

SHORT = {"scenarios": ("step_1mm", "sine_5mm"), "durations": (0.3, 2.0)}
BOUNDS = {"lam": (50.0, 1000.0), "eta": (10.0, 1000.0)}


def _problem(**kwargs: object) -> tune.Problem:
    dims = tune.search_space("smc", BOUNDS)[:2]  # λ, η
    options = {"objective": "worst_error", "constraints": ("torque_limit", "divergence"), **SHORT, **kwargs}
    return tune.Problem("smc", dims, **options)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def runner() -> tune.Runner:
    with tune.Runner(workers=2) as r:
        yield r


def _study(problem: tune.Problem, runner: tune.Runner, seed: int, trials: int) -> object:
    study = tune.open_study(problem, seed)
    tune.optimise(problem, study, trials, runner, batch=2)
    return study


def test_search_space_from_the_config_metadata() -> None:
    dims = {d.name: d for d in tune.search_space("fsmc")}
    assert list(dims) == ["lam", "fuzzy_s_scale", "fuzzy_sc_scale", "fuzzy_out_scale"]
    assert (dims["lam"].lo, dims["lam"].chapter, dims["lam"].hi) == pytest.approx((15.0, 150.0, 1500.0))
    assert dims["fuzzy_out_scale"].unit == "N·m" and all(d.log for d in dims.values())
    with pytest.raises(ValueError, match="not tuned"):
        tune.search_space("fsmc", {"eta": (1.0, 2.0)})
    with pytest.raises(ValueError, match="lo < hi"):
        tune.search_space("smc", {"lam": (0.0, 10.0)})  # λ > 0 (the field's open lower bound)


def test_two_parameters_within_5_percent_of_a_dense_grid_in_30_trials(runner: tune.Runner) -> None:
    problem = _problem()
    problem.prepare(runner)
    lams, etas = np.geomspace(*BOUNDS["lam"], 15), np.geomspace(*BOUNDS["eta"], 15)
    rows = runner.map([problem.spec({"lam": lam, "eta": eta}) for lam in lams for eta in etas])
    judged = [problem.judge(r) for r in rows]
    grid_best = min(v for v, cons in judged if all(c <= 0.0 for c in cons.values()))
    for seed in (0, 1, 2):
        study = _study(problem, runner, seed, 30)
        assert len(study.trials) == 30
        best = tune.best_trials(study, 1)[0]
        assert tune.feasible(best)
        assert best.value <= 1.05 * grid_best, (seed, best.value, grid_best, best.params)


def test_same_seed_same_study_serial_pool_and_local_cluster(runner: tune.Runner) -> None:
    problem = _problem()

    def record(study: object) -> list[tuple[dict[str, float], float, dict[str, float]]]:
        return [(t.params, t.value, t.constraints) for t in study.trials]  # type: ignore[attr-defined]

    with tune.Runner(workers=1) as serial:
        first = record(_study(problem, serial, 7, 10))
    assert record(_study(problem, runner, 7, 10)) == first
    assert record(_study(problem, runner, 8, 10)) != first
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", protocol="tcp", dashboard_address=None,
        processes=True,
    )  # fmt: skip
    with cluster, tune.Runner(scheduler=cluster.scheduler_address) as dask:
        assert record(_study(problem, dask, 7, 10)) == first


def test_the_best_meets_its_constraints_and_a_diverged_trial_is_infeasible(runner: tune.Runner) -> None:
    problem = _problem(constraints=tuple(tune.CONSTRAINTS), chatter_bound=5000.0)
    study = _study(problem, runner, 3, 12)
    best = tune.best_trials(study, 1)[0]
    assert tune.feasible(best) and set(best.constraints) == set(tune.CONSTRAINTS)
    again = tune.evaluate(problem.spec(best.params))  # the reported figures are the run's
    value, cons = problem.judge(again)
    assert value == best.value and all(c <= 0.0 for c in cons.values())
    wild = tune.evaluate(problem.spec({"lam": 1000.0, "eta": 1000.0}))
    assert wild["diverged"] and problem.judge(wild)[1]["divergence"] > 0
    assert problem.judge(wild)[0] == tune.DIVERGED


def test_params_file_is_what_the_controller_node_reads(tmp_path: Path) -> None:
    from ballscrew_ros.graph.spec import NodeSpec
    from ballscrew_ros.nodes.parameters import check_graph
    from ballscrew_ros.nodes.params_file import check_node_keys, read_params_file

    params = {"lam": 123.456789012345, "fuzzy_s_scale": 0.1 + 0.2, "fuzzy_sc_scale": 3.0, "fuzzy_out_scale": 7.5}
    path = tmp_path / "best_params.yaml"
    tune.write_params_file(path, "fsmc", params, comment="test")
    keys = read_params_file(path)
    assert keys == ["/controller"]
    check_node_keys({path: keys}, "/controller", ["plant", "controller", "reference"])
    values = yaml.safe_load(path.read_text())["controller"]["ros__parameters"]
    assert values == {"controller": "fsmc", **params}  # bit for bit
    assert check_graph([NodeSpec("controller", values)]) is None


def test_cli_json_and_help(run_cli: object, tmp_path: Path) -> None:
    from conftest import strict_json

    help_text = run_cli("tune", "--help").out  # type: ignore[operator]
    for name in (*tune.OBJECTIVES, *tune.CONSTRAINTS):
        assert name in help_text
    args = ("--controller", "smc", "--scenarios", "step_1mm", "--workers", "1", "--no-verify", "--no-plots",
            "--no-progress", "--json", "--out", str(tmp_path / "t"))  # fmt: skip
    data = strict_json(run_cli("tune", "--trials", "6", *args).out)  # type: ignore[operator]
    assert data["trials"] == 6 and data["best_trials"][0]["feasible"]
    assert set(data["improvement"]) == {"step_1mm", "sine_0.01mm", "sine_5mm", "sine_1mm_1hz"}
    assert (tmp_path / "t" / "best_params.yaml").exists() and (tmp_path / "t" / "study.db").exists()
    resumed = strict_json(run_cli("tune", "--trials", "8", *args).out)  # type: ignore[operator]
    assert resumed["trials"] == 8 and resumed["evaluated"] == 2
    json.loads((tmp_path / "t" / "result.json").read_text())
