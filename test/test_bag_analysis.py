"""analyze / plot / load on bags with known signals; clear errors (exit ≠ 0, no traceback) on bad input."""

from __future__ import annotations

import csv
import io
import json
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.bag import BagError, load
from ballscrew_ros.bag.export import write_run
from ballscrew_ros.bag.writer import BagWriter
from ballscrew_ros.physics.params import MECHANICS

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]
A_UM = 7.0  # error amplitude (µm of travel)
N = 2000  # 2 s at 1 kHz: two whole periods of a 1 Hz sine


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "ballscrew_ros", *args], capture_output=True, text=True, cwd=ROOT,
                          check=False)  # fmt: skip


def known_bag(path: Path, controller: str = "smc") -> Path:
    """Error e = A·sin 2πt µm of travel, u = 2 ± 1 N·m alternating every sample, reference = the 1 mm step."""
    t = np.arange(N) / 1000
    theta_r = np.full(N, 1e-3 / MECHANICS.l_p)
    e_m = A_UM * 1e-6 * np.sin(2 * np.pi * t)
    u = 2.0 + np.where(np.arange(N) % 2 == 0, 1.0, -1.0)
    desc = {"controller": controller, "reference": {"type": "step", "amplitude_mm": 1.0, "start_time": 0.0}}
    write_run(path, t, theta_r + e_m / MECHANICS.l_p, theta_r, u, controller_state={"s": e_m, "s_c": -e_m},
              description=desc)  # fmt: skip
    return path


def test_analyze_gives_the_known_figures(tmp_path: Path) -> None:
    bags = [str(known_bag(tmp_path / name, name)) for name in ("smc", "fsmc")]
    out = _cli("analyze", *bags, "--json")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [(r["controller"], r["scenario"]) for r in rows] == [("smc", "step_1mm"), ("fsmc", "step_1mm")]
    for r in rows:
        assert r["samples"] == N and r["duration_s"] == pytest.approx(1.999)
        assert r["max_error_um"] == pytest.approx(A_UM, rel=1e-9)  # sin hits 1 at t = 0.25 s
        assert r["rms_error_um"] == pytest.approx(A_UM / math.sqrt(2), rel=1e-9)  # whole periods
        assert r["max_torque"] == pytest.approx(3.0)
        assert r["chatter"] == pytest.approx(2.0 * (N - 1) / 1.999)  # |Δu| = 2 every sample
        assert r["reversal_peak_um"] is None  # a step has no reversals: null in JSON
    table = _cli("analyze", *bags)
    assert table.returncode == 0 and "step_1mm" in table.stdout and "7" in table.stdout.splitlines()[1]
    rows_csv = list(csv.DictReader(io.StringIO(_cli("analyze", *bags, "--csv").stdout)))
    assert [float(r["rms_error_um"]) for r in rows_csv] == pytest.approx([A_UM / math.sqrt(2)] * 2)


def test_load_gives_arrays_in_si_with_the_description(tmp_path: Path) -> None:
    run = load(known_bag(tmp_path / "b"))
    assert run.t.shape == run.x.shape == run.error_m.shape == (N,)
    np.testing.assert_allclose(run.error_m, A_UM * 1e-6 * np.sin(2 * np.pi * run.t), atol=1e-15)
    np.testing.assert_allclose(run.x_r, 1e-3)
    np.testing.assert_array_equal(run.s, A_UM * 1e-6 * np.sin(2 * np.pi * (np.arange(N) / 1000)))
    assert np.isnan(run.controller_state["u_eq"]).all()  # not recorded → NaN, never 0
    assert run.controller == "smc" and run.dt == pytest.approx(1e-3)


def test_plot_writes_a_png_of_the_requested_size(tmp_path: Path) -> None:
    bags = [str(known_bag(tmp_path / name, name)) for name in ("smc", "csmc", "fsmc")]
    png = tmp_path / "fig.png"
    out = _cli("plot", *bags, "-o", str(png), "--width", "900", "--height", "750")
    assert out.returncode == 0, out.stderr
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", data[16:24]) == (900, 750)  # IHDR width, height
    import matplotlib.image

    img = matplotlib.image.imread(png)
    assert img.shape[:2] == (750, 900) and img[..., :3].std() > 0.05  # not a blank canvas


def _no_joint_states_bag(path: Path) -> Path:
    from ballscrew_ros.bag.writer import typestore
    from ballscrew_ros.wire.topics import RUN_DESCRIPTION

    ts = typestore()
    with BagWriter(path, threaded=False) as w:
        h = w.add_topic("/run_description", RUN_DESCRIPTION.msgtype)
        w.put(h, 1, bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="{}"), "std_msgs/msg/String")))
    return path


CASES = ["missing", "empty_dir", "text_file", "truncated", "no_joint_states"]


@pytest.mark.parametrize(
    ("command", "case"), [("analyze", c) for c in CASES] + [("plot", "truncated"), ("plot", "text_file")]
)
def test_bad_bags_give_a_clear_error_not_a_traceback(tmp_path: Path, case: str, command: str) -> None:
    bag = tmp_path / "bag"
    if case == "empty_dir":
        bag.mkdir()
    elif case == "text_file":
        bag = tmp_path / "notes.txt"
        bag.write_text("hello")
    elif case == "truncated":  # finalized, then the file lost its tail (copy interrupted, disk full)
        known_bag(bag)
        mcap = bag / "bag.mcap"
        mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    elif case == "no_joint_states":
        _no_joint_states_bag(bag)
    args = [command, str(bag)] + (["-o", str(tmp_path / "x.png")] if command == "plot" else [])
    out = _cli(*args)
    assert out.returncode != 0
    assert out.stderr.startswith("error: ") and "Traceback" not in out.stderr, out.stderr
    if case == "no_joint_states":
        assert "joint_states" in out.stderr
    with pytest.raises(BagError):
        load(bag)


def test_committed_sample_bags_load_and_analyze() -> None:
    samples = sorted((ROOT / "bags" / "samples").glob("step_1mm_*"))
    assert [p.name for p in samples] == ["step_1mm_csmc", "step_1mm_fsmc", "step_1mm_smc"]
    out = _cli("analyze", *map(str, samples), "--json")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [(r["controller"], r["scenario"]) for r in rows] == [(p.name[9:], "step_1mm") for p in samples]
    for path, row in zip(samples, rows, strict=True):
        run = load(path)
        assert run.recorder_stats["missing"] == 0 and row["samples"] >= 2000
        np.testing.assert_array_equal(run.stamps_ns, np.arange(run.t.size) * 1_000_000)  # gap-free k·T
        assert row["max_error_um"] == pytest.approx(1000.0, rel=1e-3)  # the raw 1 mm step at t = 0
