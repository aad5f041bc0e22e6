"""The sweep: tiny grids of short offline runs, local pool vs serial vs a Dask LocalCluster on loopback, the
mismatch draws, the stability verdicts, and the CLI (table and --json)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.physics.params import TRUE
from ballscrew_ros.studies.grid import RunSpec, Sweep, grid, mismatch_draws, run_one, summarize

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"duration": 0.3, "scenario": "sine_5mm"}


def test_spec_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="unknown controller"):
        RunSpec("pid")
    with pytest.raises(ValueError, match="loss must be < 1"):
        RunSpec("smc", loss=1.0)
    with pytest.raises(ValueError, match="unknown scenario"):
        RunSpec("smc", scenario="circle")
    with pytest.raises(ValueError, match="stable_um must be finite and > 0"):
        RunSpec("smc", stable_um=0.0)
    with pytest.raises(ValueError, match="unknown ControllerConfig fields"):
        RunSpec("smc", overrides=(("gain", 1.0),))
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        Sweep(workers=0)
    with pytest.raises(ValueError, match="need at least one controller"):
        grid([])


def test_ideal_run_matches_simulate() -> None:
    row = run_one(RunSpec("smc", **SHORT))
    res = sim.run("smc", SCENARIOS["sine_5mm"], 0.3, start_on_reference=True)
    e = res.error_travel * 1e6
    assert row["stable"] and row["status"] == "ok"
    assert row["max_error_um"] == float(np.max(np.abs(e)))
    assert row["rms_error_um"] == pytest.approx(float(np.sqrt(np.mean(e * e))), rel=1e-12)
    assert row["counts"]["commands_applied"] == 300 and row["counts"]["states_lost"] == 0


def test_delay_makes_the_error_grow_and_is_flagged_unstable() -> None:
    """5 ms each way on the §6 SMC: the tracking error grows far beyond the ideal link's (measured: ~100x)."""
    ideal = run_one(RunSpec("smc", duration=1.0))
    late = run_one(RunSpec("smc", delay=5e-3, duration=1.0))
    assert ideal["stable"] and not late["stable"] and late["status"] == "unstable"
    assert late["tail_max_error_um"] > 5 * ideal["tail_max_error_um"]
    assert late["tail_max_error_um"] > 50.0


def test_divergence_is_reported_not_raised() -> None:
    row = run_one(RunSpec("smc", delay=5e-3, duration=1.0, limit_um=30.0))
    assert not row["stable"] and row["status"].startswith("diverged:") and math.isinf(row["max_error_um"])


def test_mismatch_draws_are_seeded_valid_and_spread() -> None:
    a = mismatch_draws(50, seed=1)
    assert a == mismatch_draws(50, seed=1) and a != mismatch_draws(50, seed=2)
    assert all(f.Fs >= f.Fc > 0 for f in a)
    ratios = np.log([f.sigma0 / TRUE.sigma0 for f in a])
    assert 0.15 < ratios.std() < 0.45 and abs(ratios.mean()) < 0.15  # log-normal, σ = 0.3
    assert mismatch_draws(3, spread=0.0) == [TRUE] * 3
    with pytest.raises(ValueError, match="n must be an integer >= 0"):
        mismatch_draws(-1)


def test_pool_equals_serial_and_keeps_order() -> None:
    specs = grid(["smc", "fsmc"], [0.0, 2e-3], [0.0, 0.05], **SHORT)
    seen = []
    pooled = Sweep(workers=2, progress=seen.append).run(specs)
    serial = Sweep(workers=1).run(specs)
    assert len(seen) == len(specs) == 8
    for p, s, spec in zip(pooled, serial, specs, strict=True):
        assert (p["controller"], p["delay_ms"], p["loss"]) == (spec.controller, spec.delay * 1e3, spec.loss)
        assert p["max_error_um"] == s["max_error_um"] and p["counts"] == s["counts"]
    summary = summarize(pooled)
    assert set(summary) == {"smc", "fsmc"}
    assert summary["smc"]["cells"]["2ms/0.05"]["runs"] == 1


def test_summary_stability_limit() -> None:
    rows = [
        {"controller": "a", "delay_ms": d, "loss": 0.0, "draw": -1, "stable": d < 2, "rms_error_um": d,
         "max_error_um": d} for d in (0.0, 1.0, 2.0, 5.0)
    ]  # fmt: skip
    s = summarize(rows)["a"]
    assert s["first_unstable_delay_ms"] == 2.0 and s["last_stable_delay_ms"] == 1.0
    assert summarize([{**r, "stable": True} for r in rows])["a"]["first_unstable_delay_ms"] is None


def test_dask_local_cluster_gives_the_same_rows() -> None:
    distributed = pytest.importorskip("distributed")
    specs = grid(["csmc"], [0.0, 1e-3], [0.01], seed=3, **SHORT)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", protocol="tcp", dashboard_address=None,
        processes=True,
    ) as cluster:  # fmt: skip
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        rows = Sweep(scheduler=cluster.scheduler_address).run(specs)
    local = Sweep(workers=1).run(specs)
    assert [r["max_error_um"] for r in rows] == [r["max_error_um"] for r in local]
    assert [r["counts"] for r in rows] == [r["counts"] for r in local]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros", "sweep", *args], cwd=ROOT, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip


def test_cli_json_mismatch() -> None:
    out = _cli("--delay-ms", "0,5", "--loss", "0", "--controller", "smc", "--mismatch", "2", "--duration", "0.3",
               "--json", "--no-progress")  # fmt: skip
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["runs"] == 4 and len(data["rows"]) == 4
    assert {r["draw"] for r in data["rows"]} == {0, 1}
    assert len({json.dumps(r["friction"], sort_keys=True) for r in data["rows"]}) == 2
    cell = data["summary"]["smc"]["cells"]["5ms/0"]
    assert cell["runs"] == 2 and cell["max_error_um"]["min"] <= cell["max_error_um"]["max"]
    assert data["runs_per_minute"] > 0


def test_cli_table_and_errors() -> None:
    out = _cli("--delay-ms", "0", "--loss", "0,0.05", "--controller", "fsmc", "--duration", "0.3")
    assert out.returncode == 0, out.stderr
    assert "fsmc:" in out.stdout and "2 runs of 0.3 s" in out.stdout
    assert "2/2" in out.stderr  # tqdm's progress bar on stderr
    bad = _cli("--loss", "1.5", "--controller", "smc")
    assert bad.returncode == 1 and "loss must be < 1" in bad.stderr
    bad = _cli("--controller", "pid")
    assert bad.returncode == 2 and "unknown controller" in bad.stderr
