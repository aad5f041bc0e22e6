"""Hostile command-line input (zero rates, runs too big for memory, NaN, unwritable outputs, inputs beyond the
axis) gets one ``error:`` line naming the real cause, a non-zero exit and no traceback, before any work starts
(:mod:`ballscrew_ros.cli.checks`).

Every command runs in this process through ``python -m ballscrew_ros``'s own ``main(argv)``, its output captured
(the refusals come before any work, so no process boundary is involved; an exception that escapes fails the test as
a traceback would); read-only folders are made immutable (``chattr +i``) when the tests run as root, whom mode bits
do not stop.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_BAG = ROOT / "bags" / "samples" / "step_1mm_smc"


@pytest.fixture
def refused(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Callable[..., str]:
    """``refused(*args)``: the one ``error:`` line of ``python -m ballscrew_ros *args``, which must fail (non-zero
    exit, nothing else said to be an error), run in this process."""
    from ballscrew_ros.__main__ import main

    def run(*args: str) -> str:
        monkeypatch.setattr(sys, "argv", list(sys.argv))  # main() names the command in sys.argv
        capsys.readouterr()
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code
        out = capsys.readouterr()
        errors = [line for line in out.err.splitlines() if "error:" in line]
        assert code not in (0, None), f"{args}: exit 0\n{out.out[-2000:]}"
        assert len(errors) == 1, f"{args}:\n{out.err[-3000:]}"
        return errors[0]

    return run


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


@pytest.mark.fault(
    "hostile command-line value",
    happens="a zero rate, a NaN, a run too big for memory, an unwritable output: one error line and a non-zero"
    " exit, before any work",
    counted="nothing, no run starts",
)
def test_a_zero_rate_of_simulate_and_compare_is_refused(refused) -> None:
    """simulate and compare refuse --rate-hz 0 in one line naming the option"""
    for command in ("simulate", "compare"):
        line = refused(command, "--rate-hz", "0")
        assert "--rate-hz" in line and "must be finite and > 0" in line


@pytest.mark.fault("hostile command-line value")
def test_a_run_that_cannot_fit_in_memory_is_refused(refused) -> None:
    """simulate --duration 1e9 (87 TiB of arrays) is refused with the size and the memory free"""
    line = refused("simulate", "--duration", "1e9")
    assert "--duration" in line and "1e+12 samples" in line and "TiB" in line and "memory available" in line


@pytest.mark.fault("hostile command-line value")
def test_plot_output_in_a_missing_folder_or_a_folder_is_refused(tmp_path: Path, refused) -> None:
    """plot -o /nonexistent/dir/x.png or -o a folder is refused before the bags are read"""
    line = refused("plot", str(SAMPLE_BAG), "-o", "/nonexistent/dir/x.png")
    assert "/nonexistent/dir does not exist" in line
    line = refused("plot", str(SAMPLE_BAG), "-o", str(tmp_path))
    assert "is a folder" in line
    assert not list(tmp_path.iterdir())


@pytest.mark.fault("hostile command-line value")
def test_report_into_a_read_only_folder_is_refused_at_start(read_only: Path, refused) -> None:
    """report --out a read-only folder is refused at start (no 6 s of runs first)"""
    t0 = time.monotonic()
    line = refused("report", "--out", str(read_only / "sub"), "--no-ros", "--no-circle", "--quiet",
                    "--time-scale", "0.05")  # fmt: skip
    assert "--out" in line and f"cannot write in {read_only}" in line
    assert time.monotonic() - t0 < 30.0  # the parse, not the report's runs


@pytest.mark.fault("hostile command-line value")
def test_hostile_values_of_the_other_commands_are_refused(tmp_path: Path, read_only: Path, refused) -> None:
    """dbb, sweep, report, play refuse zero rates, huge runs, NaN, bad outputs: one line each"""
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
        (("simulate", "--lam", "1e300"), "--lam: must be finite and in (0, 1e+06]"),  # the node parameter's bound
    ]
    failures = []
    for args, words in cases:
        try:
            line = refused(*args)
        except AssertionError as exc:
            failures.append(str(exc).splitlines()[0])
            continue
        if words not in line:
            failures.append(f"{args}: {line}")
    assert not failures, "\n".join(failures)
    assert not list(tmp_path.glob("*.npz")) and not (tmp_path.parent / f"{tmp_path.name}.npz").exists()


@pytest.mark.fault(
    "misleading message",
    happens="a message names the real cause: an input beyond the axis' travel or speed (not a 'diverged'"
    " controller), a text file named .npz (not pickled data), a garbage metadata.yaml of an intact bag (rebuilt)",
    counted="nothing, refused as input",
)
def test_a_huge_amplitude_blames_the_input_not_the_controller(refused) -> None:
    """An amplitude or radius beyond the travel, a sine beyond the top speed: refused as such, never a 'diverged'
    controller"""
    line = refused("simulate", "--amplitude-mm", "1e9")
    assert "--amplitude-mm" in line and "travel" in line and "diverged" not in line
    line = refused("simulate", "--reference", "sine", "--amplitude-mm", "100", "--frequency-hz", "400")
    assert "top speed" in line and "diverged" not in line
    line = refused("dbb", "--simulate", "--radius-mm", "1e9")
    assert "--radius-mm" in line and "travel" in line and "diverged" not in line


@pytest.mark.fault("misleading message")
def test_dbb_on_a_text_file_named_npz_says_it_is_not_one(tmp_path: Path, refused) -> None:
    """dbb on a text file named .npz says it is not an .npz file, not 'pickled data'"""
    fake = tmp_path / "run.npz"
    fake.write_text("not an archive\n")
    line = refused("dbb", str(fake))
    assert "is not an .npz file" in line and "pickle" not in line
