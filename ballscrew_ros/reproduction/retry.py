"""The runs of a graph repeated once when a bag came out incomplete (a recorder that fell behind lost samples):
:func:`with_retry` runs them and records each, :func:`with_reruns` marks the repeated ones in the report."""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TypeVar

from ballscrew_ros import reporting as rp
from ballscrew_ros.bag import BagError

K = TypeVar("K", bound=Hashable)
R = TypeVar("R")


def with_retry(
    units: Sequence[K],
    run: Callable[[list[K], Path], None],
    record: Callable[[K], R],
    bag_of: Callable[[K], Path],
    logs: Path,
) -> tuple[dict[K, R], dict[K, str]]:
    """Run ``units`` together (``run(pending, log_folder)``) and ``record`` each; a unit whose bag is incomplete
    (BagError) is run once more on its own, its first bag kept beside the first logs (``<bag>.incomplete``).
    The records and, per repeated unit, why; twice incomplete raises the BagError."""
    out: dict[K, R] = {}
    reruns: dict[K, str] = {}
    pending = list(units)
    for attempt in range(2):
        run(pending, logs.with_name(logs.name + ".rerun" * attempt))
        failed = []
        for u in pending:
            try:
                out[u] = record(u)
            except BagError as exc:
                if attempt:
                    raise
                failed.append(u)
                reruns[u] = str(exc).rsplit(": ", 1)[-1]
                keep(bag_of(u), logs)
        pending = failed
        if not pending:
            break
    return out, reruns


def keep(bag: Path, logs: Path) -> None:
    """Move an incomplete bag next to the logs of the graph that recorded it (its run is repeated)."""
    import shutil

    target = logs / f"{bag.name}.incomplete"
    if target.exists():
        shutil.rmtree(target)
    if bag.exists():
        shutil.move(str(bag), str(target))


def with_reruns(units: Sequence[K], records: dict[K, rp.RunRecord], reruns: dict[K, str]) -> list[rp.RunRecord]:
    """The records of ``units`` in their order, each repeated one with its ``checks["rerun"]`` reason."""
    return [replace(records[u], checks={**records[u].checks, "rerun": reruns[u]}) if u in reruns else records[u]
            for u in units]  # fmt: skip
