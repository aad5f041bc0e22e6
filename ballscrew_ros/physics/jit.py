"""numba set-up of the plant's compiled kernels (:mod:`ballscrew_ros.physics.integrator`, eqs (1)-(5)).

:data:`njit` compiles nopython, strict IEEE (``fastmath=False``), GIL-free kernels and caches their machine code
(``cache=True``) in a folder named by a digest of the kernels' sources (:func:`source_key`): next to the package,
else under ``NUMBA_CACHE_DIR``, the user cache or a temporary directory; if no location is writable the kernels
are still compiled, just not cached (:data:`CACHE` is False).
"""

from __future__ import annotations

import glob
import hashlib
import os
import shutil
import tempfile

try:
    import numba
    import numba.extending
except ImportError as exc:  # pragma: no cover - exercised only on broken installs
    raise ImportError(
        "ballscrew_ros.physics.integrator needs numba (pip install 'numba==0.68.1', ~210 MB with llvmlite); "
        f"import failed: {exc}"
    ) from exc


PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KERNEL_SOURCES = ("physics", "control", os.path.join("loop", "compiled.py"))
"""The package's files whose code or constants compiled kernels hold (relative to the package)."""


def source_key(package: str = PACKAGE) -> str:
    """A digest of :data:`KERNEL_SOURCES`: the kernels' cache lives in a folder of that name. numba checks only
    the time stamp of the file that defines a kernel, so a kernel that inlines a function of another file (the
    two-mass ``advance`` and ``twomass_stage._error``) was loaded stale from its cache after that file changed."""
    digest = hashlib.sha256()
    for entry in KERNEL_SOURCES:
        path = os.path.join(package, entry)
        names = [path] if path.endswith(".py") else sorted(glob.glob(os.path.join(path, "*.py")))
        for name in names:
            digest.update(os.path.relpath(name, package).encode())
            with open(name, "rb") as f:
                digest.update(f.read())
    return digest.hexdigest()[:16]


def _cache_usable() -> bool:
    """Point numba's cache at ``<base>/<source_key()>``, the base next to the package (older keys there are
    removed), else in NUMBA_CACHE_DIR, the user cache or a temporary directory; False if none is writable."""
    key = source_key()
    own = os.path.join(PACKAGE, "__pycache__", "numba")
    bases = [own]
    if os.environ.get("NUMBA_CACHE_DIR"):
        bases.append(os.environ["NUMBA_CACHE_DIR"])
    bases += [os.path.join(os.path.expanduser("~"), ".cache", "ballscrew_ros", "numba"),
              os.path.join(tempfile.gettempdir(), "ballscrew_ros_numba_cache")]  # fmt: skip
    for base in bases:
        try:  # tried, since mode bits do not stop root (os.access says yes on a read-only mount)
            os.makedirs(os.path.join(base, key), exist_ok=True)
            tempfile.TemporaryFile(dir=os.path.join(base, key)).close()
        except OSError:
            continue
        numba.config.CACHE_DIR = os.path.join(base, key)
        if base == own:  # this checkout's older kernels: never loaded again
            for old in os.listdir(base):
                if old != key:
                    shutil.rmtree(os.path.join(base, old), ignore_errors=True)
        return True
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
