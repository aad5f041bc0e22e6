"""numba set-up of the plant's compiled kernels (:mod:`ballscrew_ros.physics.integrator`, eqs (1)-(5)).

:data:`njit` compiles nopython, strict IEEE (``fastmath=False``), GIL-free kernels and caches their machine code
(``cache=True``) where it can: next to the package, else numba's own fallback (``NUMBA_CACHE_DIR`` or the
user-wide cache), else a temporary directory; if no location is writable the kernels are still compiled, just
not cached (:data:`CACHE` is False).
"""

from __future__ import annotations

import os
import tempfile

try:
    import numba
    import numba.extending
except ImportError as exc:  # pragma: no cover - exercised only on broken installs
    raise ImportError(
        "ballscrew_ros.physics.integrator needs numba (pip install 'numba==0.68.1', ~210 MB with llvmlite); "
        f"import failed: {exc}"
    ) from exc


def _cache_usable() -> bool:
    """True if numba can write its cache next to this file, to NUMBA_CACHE_DIR, or to the user cache."""
    candidates = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__")]
    if os.environ.get("NUMBA_CACHE_DIR"):
        candidates.append(os.environ["NUMBA_CACHE_DIR"])
    candidates.append(os.path.join(os.path.expanduser("~"), ".cache", "numba"))
    for path in candidates:
        probe = path
        while not os.path.exists(probe):
            parent = os.path.dirname(probe)
            if parent == probe:
                break
            probe = parent
        if os.access(probe, os.W_OK):
            return True
    try:  # last resort: a temporary directory (only if numba's config can still take it)
        fallback = os.path.join(tempfile.gettempdir(), "ballscrew_ros_numba_cache")
        os.makedirs(fallback, exist_ok=True)
        numba.config.CACHE_DIR = fallback
        return True
    except OSError:
        return False


CACHE = _cache_usable()
"""Whether the compiled kernels are cached on disk."""

njit = numba.njit(cache=CACHE, fastmath=False, nogil=True)
"""Decorator of the plant's kernels: nopython, no fastmath (bit-reproducible), releases the GIL, cached."""


def _pow_symbol() -> str:
    """glibc's ``powf64`` (an alias of ``pow`` that LLVM does not know as a library call), else ``pow``."""
    import ctypes

    return "powf64" if hasattr(ctypes.CDLL(None), "powf64") else "pow"  # the symbols this process resolves


POW_SYMBOL = _pow_symbol()


@numba.extending.intrinsic
def libm_pow(typingctx, x, y):
    """libm's pow(x, y) called as is: what CPython's ``x ** y`` returns for floats. LLVM turns ``x ** 2`` into
    x·x, which differs from libm's pow in the last bit for about 0.1 % of x; a law compiled from Python code
    that squares with ``**`` keeps its results bit for bit by calling this instead."""
    from numba.core import cgutils, types

    ir = cgutils.ir  # llvmlite's, as numba uses it

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType(), ir.DoubleType()])
        return builder.call(cgutils.get_or_insert_function(builder.module, fnty, POW_SYMBOL), args)

    return types.float64(types.float64, types.float64), codegen
