"""The reproduction report on a shortened run: every section, through the real ROS graph (processes over DDS, real
MCAP bags), and the HTML verified in headless Chromium (the figures load and decode at their PNG sizes)."""

from __future__ import annotations

import json
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from ballscrew_ros import reporting as rp
from ballscrew_ros.control import CONTROLLERS
from ballscrew_ros.loop.trajectory import SCENARIOS

pytestmark = [pytest.mark.numeric, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
SCALE = "0.05"  # step 50 ms, sines 325 ms / 100 ms of simulated time
SECTIONS = ("claims", "contrast", "figures", "metrics", "circle", "parameters")
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    cmd = [sys.executable, "-m", "ballscrew_ros", "report", "--out", str(out), "--time-scale", SCALE,
           "--circle-hz", "1,2", "--quiet"]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (out / "stdout.txt").write_text(proc.stdout, encoding="utf8")
    return out


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", head[16:24])


@pytest.mark.ros
def test_report_has_every_section_from_ros_bags(report_dir: Path) -> None:
    md = (report_dir / "report.md").read_text("utf8")
    page = (report_dir / "report.html").read_text("utf8")
    for anchor in SECTIONS:
        assert f'<a id="{anchor}"></a>' in md
        assert f'<section id="{anchor}">' in page
    # one real bag per controller × scenario and per controller × circle (direction, feed: both axes), recorded
    # by recorder processes
    bags = sorted(p.name for p in (report_dir / "bags").iterdir() if (p / "metadata.yaml").is_file())
    circles = [f"{c}_{d}_{f}hz" for c in CONTROLLERS for d in ("cw", "ccw") for f in (1, 2)]
    assert bags == sorted([f"{c}_{s}" for c in CONTROLLERS for s in SCENARIOS] + circles)
    # the recorded circles equal the offline circles sample for sample, and so do their ISO 230-4 figures
    assert "12 of 12 recorded circles equal the offline loop exactly." in md
    assert md.count(" | yes |") == 12
    # every §6 claim has a computed verdict in both columns (and the offline 1 kHz check's), every §7 statement
    # one per controller and one overall
    verdicts = re.findall(r'<td class="v-(confirmed|partly|refuted|not-evaluated)">', page)
    assert len(verdicts) == 3 * 8 + 2 * (3 + 1)
    # shortened: said at the top; the claims that need the full runs are not evaluated, with the reason, in the
    # page, the metadata and stdout (under a header), never refuted
    assert md.startswith("# ballscrew_ros — reproduction report\n\n> **Shortened runs (×0.05 the full length")
    assert "in 3 columns: 100 kHz offline, ROS 1 kHz lockstep and offline 1 kHz." in md
    step = next(line for line in md.splitlines() if line.startswith("| step: SMC has the largest positioning"))
    assert step.count("| not evaluated (no settled_max_error_um for SMC, CSMC, FSMC on step_1mm") == 3, step
    assert re.search(r"^Code: ballscrew_ros (git [0-9a-f]{40}|unknown)", md, re.M)
    meta = json.loads((report_dir / "metadata.json").read_text("utf8"))
    assert re.fullmatch(r"[0-9a-f]{40}|unknown", meta["code"]["commit"]) and meta["shortened"]
    ranking = meta["claims"][0]
    assert ranking["key"] == "step_ranking" and {v["verdict"] for v in ranking["verdicts"].values()} == {
        "not evaluated"
    }
    stdout = (report_dir / "stdout.txt").read_text("utf8").splitlines()
    assert stdout[0].startswith("NOTE: Shortened runs")
    assert stdout[1].split(" | ")[-1] == "§6 claim" and "step_ranking" not in "\n".join(stdout)
    # Figs 11-14 in both columns, the contrast chart and one polar plot per circle feed, each a PNG file
    names = {f"{s}_{col}.png" for s in SCENARIOS for col in ("near", "net")} | {"contrast.png", "dbb_0.png"}
    assert names | {"dbb_1.png"} == {p.name for p in (report_dir / "figures").iterdir()}
    for name in names:
        assert f"](figures/{name})" in md
    # the lockstep graph reproduces the offline 1 kHz loop bit for bit (sines: plant and ẑ start on the reference)
    expected = {"step_1mm": 50, "sine_0.01mm": 325, "sine_5mm": 325, "sine_1mm_1hz": 100}
    for c in CONTROLLERS:
        for s, n in expected.items():
            row = re.search(rf"\| {c} \| {s} \| (\d+) \| {n} \| (\S+) \| (\S+) \| (\S+) \|", md)
            assert row is not None, f"no ROS-vs-offline check row for {c} {s}"
            assert int(row.group(1)) > 0 and row.group(2, 3, 4) == ("0", "0", "0"), row.group(0)
    # parameters and versions
    for text in ("Table 1", "Table 2", "§6 gains", "output MF PB", "rclpy", "numpy"):
        assert text in md


def test_report_html_renders_in_chromium(report_dir: Path, tmp_path: Path) -> None:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    assert chromium, "headless Chromium is needed (scripts/test installs Debian's chromium package)"
    page = (report_dir / "report.html").read_text("utf8")
    srcs = re.findall(r'<img src="([^"]{0,40})', page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)  # self-contained
    # a copy of the page that, once loaded, writes each image's decoded size into the DOM
    probe = (
        "<script>window.addEventListener('load', () => { const o = document.createElement('pre');"
        " o.id = 'probe'; o.textContent = JSON.stringify([...document.images].map("
        "i => [i.dataset.name, i.complete, i.naturalWidth, i.naturalHeight])); document.body.append(o); });"
        "</script></body>"
    )
    copy = tmp_path / "probe.html"
    copy.write_text(page.replace("</body>", probe), encoding="utf8")
    cmd = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000",
           "--dump-dom", copy.as_uri()]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    found = re.search(r'<pre id="probe">(.*?)</pre>', proc.stdout, re.S)
    assert found, f"page did not finish loading: {proc.stderr[-2000:]}"
    images = json.loads(found.group(1).replace("&quot;", '"'))
    assert len(images) == len(srcs)
    for name, complete, width, height in images:
        assert complete, name
        assert (width, height) == _png_size(report_dir / "figures" / name), name
    assert "§6 claims" in proc.stdout and "Near-continuous vs 1 kHz" in proc.stdout


def test_polar_plots_rendered_apart_equal_the_circle_sections_own() -> None:
    from ballscrew_ros.studies.circle import bidirectional, simulate_circle

    tests = {
        c: [bidirectional(*(simulate_circle(c, 1.0, 2.0, d, settle=0.125) for d in ("cw", "ccw")))]
        for c in ("smc", "fsmc")
    }
    own = rp.circle_section(tests, 1000.0, "offline")
    apart = [rp.render_polar(task) for task in rp.polar_tasks(tests, "offline")]
    assert len(own.polar_png) == 1
    assert rp.circle_section(tests, 1000.0, "offline", polar_png=apart).polar_png == own.polar_png == apart
    with pytest.raises(ValueError, match="polar plots"):
        rp.circle_section(tests, 1000.0, "offline", polar_png=[])
