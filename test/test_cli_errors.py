"""Issue 14, cases 12 and 13: hostile command-line input gets one ``error:`` line naming the cause, a non-zero
exit and no traceback, before any work starts (:mod:`ballscrew_ros.cli.checks`).

Every command runs as a real process, ``python -m ballscrew_ros <command> ...``; read-only folders are made
immutable (``chattr +i``) when the tests run as root, whom mode bits do not stop.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_BAG = ROOT / "bags" / "samples" / "step_1mm_smc"


def _run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "ballscrew_ros", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def _refused(*args: str, timeout: float = 120.0) -> str:
    """The one ``error:`` line of a command that must fail (non-zero exit, no traceback)."""
    out = _run(*args, timeout=timeout)
    errors = [line for line in out.stderr.splitlines() if "error:" in line]
    assert out.returncode != 0, f"{args}: exit 0\n{out.stdout[-2000:]}"
    assert "Traceback" not in out.stderr and len(errors) == 1, f"{args}:\n{out.stderr[-3000:]}"
    return errors[0]


@pytest.fixture
def read_only(tmp_path: Path) -> Iterator[Path]:
    """A folder nobody can create files in (immutable for root, mode 555 otherwise)."""
    folder = tmp_path / "read_only"
    folder.mkdir()
    immutable = os.geteuid() == 0 and shutil.which("chattr") is not None
    if immutable:
        subprocess.run(["chattr", "+i", str(folder)], check=True)
    else:
        folder.chmod(0o555)
    try:
        (folder / "probe").touch()
    except OSError:
        pass
    else:
        pytest.skip("cannot make a read-only folder here")
    try:
        yield folder
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        folder.chmod(0o755)


def test_case_12_zero_rate_of_simulate_and_compare() -> None:
    """case 12: a zero rate, a run too big for memory, an unwritable output: one error line and a non-zero exit,
    before any work. Counted: nothing, no run starts."""
    for command in ("simulate", "compare"):
        line = _refused(command, "--rate-hz", "0")
        assert "--rate-hz" in line and "must be > 0" in line


def test_case_12_run_that_cannot_fit_in_memory() -> None:
    """case 12 (also): simulate --duration 1e9 (87 TiB of arrays) is refused with the size and the memory free"""
    line = _refused("simulate", "--duration", "1e9")
    assert "--duration" in line and "1e+12 samples" in line and "TiB" in line and "memory available" in line


def test_case_12_plot_output_in_a_missing_folder_or_a_folder(tmp_path: Path) -> None:
    """case 12 (also): plot -o /nonexistent/dir/x.png or -o a folder is refused before the bags are read"""
    line = _refused("plot", str(SAMPLE_BAG), "-o", "/nonexistent/dir/x.png")
    assert "/nonexistent/dir does not exist" in line
    line = _refused("plot", str(SAMPLE_BAG), "-o", str(tmp_path))
    assert "is a folder" in line
    assert not list(tmp_path.iterdir())


def test_case_12_report_into_a_read_only_folder_is_refused_at_start(read_only: Path) -> None:
    """case 12 (also): report --out a read-only folder is refused at start (no 6 s of runs first)"""
    t0 = time.monotonic()
    line = _refused("report", "--out", str(read_only / "sub"), "--no-ros", "--no-circle", "--quiet",
                    "--duration-scale", "0.05")  # fmt: skip
    assert "--out" in line and f"cannot write in {read_only}" in line
    assert time.monotonic() - t0 < 30.0  # the parse, not the report's runs


def test_case_12_hostile_values_of_the_other_commands(tmp_path: Path, read_only: Path) -> None:
    """case 12 (also): dbb, sweep, report, play refuse zero rates, huge runs, NaN, bad outputs: one line each"""
    cases = [
        (("dbb", "--simulate", "--rate-hz", "0"), "--rate-hz"),
        (("dbb", "--simulate", "--frequency-hz", "1", "--save", str(read_only / "runs")), "cannot write in"),
        (("sweep", "--rate-hz", "0", "--no-progress"), "--rate-hz"),
        (("sweep", "--duration", "1e9", "--no-progress"), "memory available"),
        (("sweep", "--bags", str(read_only), "--duration", "0.1", "--no-progress"), "cannot write in"),
        (("report", "--near-rate-hz", "1e12", "--no-ros", "--no-circle", "--quiet"), "memory available"),
        (("play", str(SAMPLE_BAG), "--delay", "nan"), "--delay"),
        (("simulate", "--duration", "0.01", "--out", str(tmp_path)), "is a folder"),
        (("simulate", "--rate-hz", "1e-3"), "at least 2"),
        (("simulate", "--lam", "1e300"), "--lam: must be <= 1e+06"),  # the node parameter's bound
    ]
    failures = []
    for args, words in cases:
        try:
            line = _refused(*args)
        except AssertionError as exc:
            failures.append(str(exc).splitlines()[0])
            continue
        if words not in line:
            failures.append(f"{args}: {line}")
    assert not failures, "\n".join(failures)
    assert not list(tmp_path.glob("*.npz")) and not (tmp_path.parent / f"{tmp_path.name}.npz").exists()


def test_case_13_huge_amplitude_blames_the_input_not_the_controller() -> None:
    """case 13: a message names the real cause: an input beyond the axis' travel or speed (not a 'diverged'
    controller), a text file named .npz (not pickled data), a garbage metadata.yaml of an intact bag (rebuilt).
    Counted: nothing, refused as input."""
    line = _refused("simulate", "--amplitude-mm", "1e9")
    assert "--amplitude-mm" in line and "travel" in line and "diverged" not in line
    line = _refused("simulate", "--reference", "sine", "--amplitude-mm", "100", "--frequency-hz", "400")
    assert "top speed" in line and "diverged" not in line
    line = _refused("dbb", "--simulate", "--radius-mm", "1e9")
    assert "--radius-mm" in line and "travel" in line and "diverged" not in line


def test_case_13_dbb_on_a_text_file_named_npz(tmp_path: Path) -> None:
    """case 13 (also): dbb on a text file named .npz says it is not an .npz file, not 'pickled data'"""
    fake = tmp_path / "run.npz"
    fake.write_text("not an archive\n")
    line = _refused("dbb", str(fake))
    assert "is not an .npz file" in line and "pickle" not in line
