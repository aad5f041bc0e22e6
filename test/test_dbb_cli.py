"""``dbb --simulate``: ``--plot`` writes exactly the file named (one row of panels per feed), one progress line
per circle on stderr, stdout the result table only; ``--json`` is one strict JSON object.

Every run goes through ``python -m ballscrew_ros``'s own ``main(argv)`` in this process, its cwd a tmp folder
(where ``--plot`` writes) and its output captured: the same command-line path without a fresh interpreter's
imports.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import strict_json

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]
FREQS = ("1", "2")
ARGS = ["dbb", "--simulate", "--controllers", "fsmc", "smc", "--radius-mm", "1", "--frequency-hz", *FREQS,
        "--settle", "0.25"]  # fmt: skip


@pytest.fixture
def _dbb(run_cli: Callable[..., Any]) -> Callable[..., Any]:
    """``_dbb(*args, cwd=folder)``: :func:`conftest.run_cli` of ``dbb --simulate ... *args`` in ``folder`` (where
    --plot writes)."""
    return lambda *args, cwd: run_cli(*ARGS, *args, cwd=cwd)


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_plot_is_the_file_named_with_a_row_per_feed_and_progress_on_stderr(
    tmp_path: Path, _dbb: Callable[..., Any]
) -> None:
    done = _dbb("--plot", "circles.png", cwd=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["circles.png"]  # no circles_R1mm_1Hz.png & co
    width, height = _png_size(tmp_path / "circles.png")
    assert height > 1.6 * width / 2  # 2 feeds × 2 controllers: two rows of two panels, not one row
    progress = [line for line in done.err.splitlines() if line.startswith("circle ")]
    assert len(progress) == 2 * 2 * len(FREQS), done.err  # controllers × directions × feeds
    assert progress[0].startswith("circle 1/8: fsmc R 1 mm 1 Hz CW") and progress[-1].startswith("circle 8/8:")
    assert "wrote circles.png" in done.err
    out = done.out.splitlines()
    assert "circle" not in done.out and "wrote" not in done.out
    assert out[0].split()[:3] == ["controller", "R", "mm"]
    rows = [line.split() for line in out[1 : out.index("")]]  # the table, then the radius shrink
    assert [(r[0], r[2]) for r in rows] == [("fsmc", "1"), ("fsmc", "2"), ("smc", "1"), ("smc", "2")], out
    assert len(out) < 15 and "radius shrink with feed" in done.out, done.out  # not ~18 lines per test


def test_json_is_one_strict_object_matching_the_detail_tables(tmp_path: Path, _dbb: Callable[..., Any]) -> None:
    doc = strict_json(_dbb("--json", cwd=tmp_path).out)
    tests = doc["tests"]
    assert [(t["controller"], t["frequency_hz"]) for t in tests] == [("fsmc", 1.0), ("fsmc", 2.0), ("smc", 1.0),
                                                                    ("smc", 2.0)]  # fmt: skip
    for t in tests:
        assert t["directions"] == ["ccw", "cw"] and min(t["g_cw_um"], t["g_ccw_um"], t["g_bidirectional_um"]) > 0
        assert t["feed_mm_min"] == pytest.approx(2 * 3.141592653589793 * 1.0 * t["frequency_hz"] * 60)
    assert {(s["controller"], s["direction"]) for s in doc["radius_shrink"]} == {
        ("fsmc", "cw"), ("fsmc", "ccw"), ("smc", "cw"), ("smc", "ccw")}  # fmt: skip
    assert doc["plot"] is None
    detail = _dbb("--detail", cwd=tmp_path).out  # the whole ISO 230-4 tables agree with the JSON
    for t in tests:
        assert f"bidirectional G(b) = {t['g_bidirectional_um']:.3f} µm" in detail
