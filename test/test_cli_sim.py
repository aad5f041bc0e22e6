"""The ``simulate`` and ``compare`` commands: real runs through ``python -m ballscrew_ros``'s main functions."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.cli import compare, simulate

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_json_and_npz_carry_the_run(tmp_path, capsys):
    out = tmp_path / "run.npz"
    argv = ["--controller", "fsmc", "--reference", "sine", "--amplitude-mm", "5", "--duration", "0.2",
            "--fuzzy-out-scale", "20", "--encoder-counts", "4096", "--json", "--out", str(out)]  # fmt: skip
    assert simulate.main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["config"]["fuzzy_out_scale"] == 20.0 and doc["reference"]["type"] == "sine"
    with np.load(out) as run:
        q = 2 * np.pi / 4096
        assert len(run["t"]) == 200
        assert np.array_equal(run["theta_measured"], q * np.round(run["theta"] / q))
        assert run["z"].shape == (200,) and np.all(np.abs(run["z"]) <= 9.36 / 1e5)  # |z| ≤ F_s/σ₀
        rms = float(np.sqrt(np.mean((run["theta"] - run["reference"]) ** 2)) * 1.5923e-3 * 1e6)
    assert abs(rms - doc["figures"]["rms_error_um"]) < 1e-9 * max(rms, 1.0)


def test_simulate_rejects_bad_input_with_the_reason(capsys):
    for flag in ("--duration", "--encoder-counts"):  # refused by argparse before any work (exit 2)
        with pytest.raises(SystemExit) as exc:
            simulate.main([flag, "-1" if flag == "--duration" else "0"])
        assert exc.value.code == 2 and f"argument {flag}: must be finite and > 0" in capsys.readouterr().err
    assert simulate.main(["--controller", "smc", "--reading", "literal", "--duration", "0.1"]) == 1
    assert "smc (reading=literal" in capsys.readouterr().err  # diverged, named


def test_compare_prints_the_table_and_verdicts(capsys):
    assert compare.main(["--time-scale", "0.1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["table"]) == {"smc", "csmc", "fsmc"}
    assert all(len(rows) == 4 for rows in doc["table"].values())
    assert {v["verdict"] for v in doc["verdicts"]} <= {"confirmed", "partly", "refuted", "not evaluated"}
    assert all(bool(v["reason"]) == (v["verdict"] == "not evaluated") for v in doc["verdicts"])


def test_module_entry_point_runs_simulate():
    done = subprocess.run([sys.executable, "-m", "ballscrew_ros", "simulate", "--duration", "0.05"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "max_error_um" in done.stdout
