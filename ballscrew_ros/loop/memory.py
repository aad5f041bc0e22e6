"""The cyclic garbage collector of a loop process: :func:`freeze_heap` moves the objects of start-up into the
permanent generation (``gc.freeze``), so the collections of the loop scan only what the loop allocates, and
:class:`GcWatch` times every collection (``gc.callbacks``), reported in the nodes' diagnostics."""

from __future__ import annotations

import gc
import time


class GcWatch:
    """Times every cyclic-GC collection of this process (``gc.callbacks``): count and longest, per generation."""

    def __init__(self) -> None:
        self.count = [0, 0, 0]
        self.longest_ns = [0, 0, 0]
        self._t0 = 0
        gc.callbacks.append(self._callback)

    def _callback(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._t0 = time.perf_counter_ns()
            return
        gen = info["generation"]
        dt = time.perf_counter_ns() - self._t0
        self.count[gen] += 1
        if dt > self.longest_ns[gen]:
            self.longest_ns[gen] = dt

    def stats(self) -> dict[str, float]:
        """``gc_collections`` and ``gc_longest_us`` (all generations) and the same per generation."""
        out: dict[str, float] = {
            "gc_collections": float(sum(self.count)),
            "gc_longest_us": max(self.longest_ns) / 1e3,
        }
        for g in range(3):
            out[f"gc{g}_collections"] = float(self.count[g])
            out[f"gc{g}_longest_us"] = self.longest_ns[g] / 1e3
        return out

    def close(self) -> None:
        if self._callback in gc.callbacks:
            gc.callbacks.remove(self._callback)


def freeze_heap() -> int:
    """Collect once, then move every surviving object to the permanent generation (``gc.freeze``): the loop's
    collections no longer traverse start-up's objects (modules, message classes, numba dispatchers). Returns the
    number of objects frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()
