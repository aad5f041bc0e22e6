"""``bag info``: a table a person reads (topics with type, count and rate; duration, start, size; the run
description as key/value lines; gaps counted in points for the reference) and ``--json``, strict JSON.

Every run goes through ``python -m ballscrew_ros``'s own ``main(argv)`` in this process (cwd the repository),
its output captured: the same command-line path without a fresh interpreter's imports.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from conftest import strict_json

from ballscrew_ros.bag.writer import RECORDER_STATS_KEY, RUN_DESCRIPTION_KEY

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "bags" / "samples" / "step_1mm_smc"


def _edited(tmp_path: Path, edit: Any) -> Path:
    """A copy of the sample bag whose metadata.yaml custom_data went through ``edit``."""
    bag = tmp_path / "bag"
    shutil.copytree(SAMPLE, bag)
    meta_path = bag / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    edit(meta["rosbag2_bagfile_information"]["custom_data"])
    meta_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return bag


def test_text_is_a_table_with_duration_start_size_and_a_readable_description(run_cli: Callable[..., Any]) -> None:
    out = run_cli("bag", "info", str(SAMPLE)).out
    lines = out.splitlines()
    assert max(map(len, lines)) < 130, max(lines, key=len)  # no one-line JSON blob
    assert '{"node"' not in out
    assert any(line.split() == ["duration", "2.000", "s"] for line in lines), out
    assert any(line.startswith("start (UTC)") and "1970-01-01T00:00:00.000Z" in line for line in lines), out
    size = sum(p.stat().st_size for p in SAMPLE.iterdir()) / 1e6
    assert f"{size:.2f} MB on disk" in out, out
    rows = {line.split()[0]: line.split() for line in lines if line.startswith("/")}
    assert rows["/reference"][:4] == ["/reference", "trajectory_msgs/msg/JointTrajectory", "41", "20.0"], out
    assert rows["/joint_states"][:4] == ["/joint_states", "sensor_msgs/msg/JointState", "2001", "1000.0"], out
    section = lines[lines.index("run description") + 1 : lines.index("", lines.index("run description"))]
    pairs = dict(re.split(r"\s{2,}", line.strip(), maxsplit=1) for line in section)  # key, 2+ spaces, value
    assert pairs["controller"] == "smc" and pairs["gains"] == "lam 150, eta 120, phi 0.1", pairs
    assert pairs["reference"] == "step: amplitude_mm 1, start_time 0", pairs
    assert pairs["mode"] == "lockstep (rate_hz 1000, clock_rate_hz 100)", pairs
    # the reference's gaps are counted in points (2050 of them in 41 messages), not against its messages
    drop = next(line.split() for line in lines if line.strip().startswith("/reference ") and "points" in line)
    assert drop[:5] == ["/reference", "points", "2050", "2050", "0"], drop
    assert "drops: 0" in out and "expected 5050" not in out


def test_json_is_one_strict_object_with_the_same_figures(run_cli: Callable[..., Any]) -> None:
    info = strict_json(run_cli("bag", "info", str(SAMPLE), "--json").out)
    assert info["duration_s"] == 2.0 and info["start_ns"] == 0 and info["simulated_time"] is True
    assert info["size_bytes"] == sum(p.stat().st_size for p in SAMPLE.iterdir())
    ref = info["topics"]["/reference"]
    assert ref == {"type": "trajectory_msgs/msg/JointTrajectory", "messages": 41, "rate_hz": 20.0}
    gaps = info["recording"]["topics"]
    assert (gaps["/reference"]["unit"], gaps["/reference"]["messages"], gaps["/reference"]["expected"]) == (
        "points", 41, 2050)  # fmt: skip
    assert gaps["/joint_states"]["unit"] == "messages" and gaps["/joint_states"]["missing"] == 0
    assert info["recording"]["drops"] == 0 and info["recording"]["wall_s"] > 0
    nodes = {d["node"]: d for d in info["run_description"]}
    assert nodes["controller"]["controller"] == "smc" and nodes["plant"]["mode"] == "lockstep"


def test_missing_reference_points_are_drops_in_points_and_nan_is_null(
    tmp_path: Path, run_cli: Callable[..., Any]
) -> None:
    def edit(custom: dict[str, str]) -> None:
        stats = json.loads(custom[RECORDER_STATS_KEY])
        stats["topics"]["/reference"]["distinct_stamps"] = 2000  # 50 of the 2050 points never arrived
        custom[RECORDER_STATS_KEY] = json.dumps(stats)
        desc = json.loads(custom[RUN_DESCRIPTION_KEY])
        desc[0]["reference"]["start_time"] = float("nan")  # a non-finite figure: null in --json
        custom[RUN_DESCRIPTION_KEY] = json.dumps(desc)

    bag = _edited(tmp_path, edit)
    out = run_cli("bag", "info", str(bag)).out
    drop = next(
        line.split() for line in out.splitlines() if line.strip().startswith("/reference ") and "points" in line
    )
    assert drop[:5] == ["/reference", "points", "2050", "2000", "50"], drop
    assert "drops: 50 " in out, out
    text = run_cli("bag", "info", str(bag), "--json").out
    info = strict_json(text)
    assert info["recording"]["drops"] == 50 and info["recording"]["topics"]["/reference"]["missing"] == 50
    ref = next(d for d in info["run_description"] if d["node"] == "reference")
    assert ref["reference"]["start_time"] is None and "NaN" not in text
