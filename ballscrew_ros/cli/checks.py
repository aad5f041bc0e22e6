"""Argument checks of the cli modules, made before any work starts: argparse ``type=`` functions (finite numbers,
positive ones, a position within the axis' travel, a writable output file or folder; a bad value is argparse's
one ``error:`` line, exit 2) and ``parser.error`` checks of combined values (run sizes, sine speed and rate)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from collections.abc import Callable
from pathlib import Path

from ballscrew_ros import bounds
from ballscrew_ros.physics.params import TOP_SPEED, TRAVEL

Error = Callable[[str], object]  # where a combined check reports: parser.error


def number(text: str) -> float:
    """A finite number."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def within(lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> Callable[[str], float]:
    """A ``type=`` function: a finite number in [lo, hi] ((lo, hi] with ``lo_open``; None: unbounded)."""

    def check(text: str) -> float:
        why = bounds.violation("", number(text), lo, hi, lo_open)
        if why:
            raise argparse.ArgumentTypeError(f"{why.rsplit(', got ', 1)[0]}, got {text!r}")
        return float(text)

    return check


positive = within(0.0, lo_open=True)  # a rate, a duration, a scale
non_negative = within(0.0)  # a delay, a settling time


def positive_int(text: str) -> int:
    """An integer >= 1 (a count of workers, of pixels)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def travel_mm(text: str) -> float:
    """A position of the table (mm), within its :data:`TRAVEL` either side of the start."""
    value = number(text)
    if abs(value) > TRAVEL * 1e3:
        raise argparse.ArgumentTypeError(f"{value:g} mm is beyond the axis' travel of ±{TRAVEL * 1e3:g} mm")
    return value


def axis_file(text: str) -> Path:
    """An axis description that loads (:func:`~ballscrew_ros.physics.axis_file.load_axis`: a path, or a shipped
    axis's name), as an absolute path; its one-line error otherwise."""
    from ballscrew_ros.physics.axis_file import load_axis, resolve_axis

    path = resolve_axis(text).absolute()
    try:
        load_axis(path)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return path


def _probe(folder: Path) -> None:
    """ArgumentTypeError unless a file can be created in ``folder`` (bag.plan.cannot_write)."""
    from ballscrew_ros.bag.plan import cannot_write

    problem = cannot_write(folder)
    if problem:
        raise argparse.ArgumentTypeError(problem)


def output_file(text: str, suffix: str = "") -> Path:
    """A writable file, not a folder, in an existing folder; with ``suffix`` added if missing (as numpy does)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder; give a file name")
    if suffix and path.suffix != suffix:
        path = path.with_name(path.name + suffix)
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write {path}: folder {path.parent} does not exist")
    _probe(path.parent)
    try:  # an existing file must be writable too (opened to append, it is left as it is)
        if path.exists():
            open(path, "ab").close()
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"cannot write {path}: {exc.strerror}") from None
    return path


def output_folder(text: str) -> Path:
    """A folder that can be written: an existing one, or one to create under the nearest existing folder."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a file; give a folder")
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"cannot create {path}: {existing} is a file")
    _probe(existing)
    return path


def _memory_bytes() -> int:
    """The memory available to a new allocation: MemAvailable (physical memory where that is unknown)."""
    try:
        return int(Path("/proc/meminfo").read_text().split("MemAvailable:")[1].split()[0]) * 1024
    except (OSError, IndexError, ValueError):
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def _size(n: float) -> str:
    """``n`` bytes in the binary unit that keeps it below 1024 (TiB at most)."""
    exp = min(max(int(math.log(max(n, 1.0), 1024)), 0), 4)
    return f"{n / 1024**exp:.3g} {('B', 'KiB', 'MiB', 'GiB', 'TiB')[exp]}"


def check_samples(error: Error, what: str, duration: float, rate_hz: float, at_once: int = 1) -> None:
    """``error(reason)`` unless ``at_once`` offline runs of ``duration`` s at ``rate_hz`` fit in memory (a
    float64 per sample and array of :class:`~ballscrew_ros.loop.sim.SimResult`)."""
    from ballscrew_ros.loop.sim import SimResult

    samples = duration * rate_hz
    if samples < 2.0:
        error(f"{what}: {duration:g} s at {rate_hz:g} Hz is {samples:.3g} samples; a run needs at least 2")
    need = samples * 8 * sum("ndarray" in str(f.type) for f in dataclasses.fields(SimResult)) * at_once
    have = _memory_bytes()
    if need > 0.5 * have:
        runs = f" × {at_once} runs at once" if at_once > 1 else ""
        error(f"{what}: {duration:g} s at {rate_hz:g} Hz is {samples:.3g} samples{runs}, {_size(need)} of "
              f"arrays; more than half the {_size(have)} of memory available")  # fmt: skip


def check_sine(error: Error, amplitude_mm: float, frequency_hz: float, rate_hz: float) -> None:
    """``error(reason)`` unless a sine of ``amplitude_mm``, ``frequency_hz`` is sampled above its Nyquist rate
    and its peak speed A·2πf is within the axis' :data:`TOP_SPEED`."""
    speed = abs(amplitude_mm) * 1e-3 * 2.0 * math.pi * frequency_hz
    if not frequency_hz < 0.5 * rate_hz:
        error(f"--frequency-hz {frequency_hz:g} is not below the Nyquist frequency {0.5 * rate_hz:g} Hz of "
              f"--rate-hz {rate_hz:g}")  # fmt: skip
    if speed > TOP_SPEED:
        error(f"a sine of {amplitude_mm:g} mm at {frequency_hz:g} Hz peaks at {speed:.3g} m/s (A·2πf), beyond "
              f"the axis' top speed of {TOP_SPEED:g} m/s")  # fmt: skip
