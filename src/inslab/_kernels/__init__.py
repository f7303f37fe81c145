"""Private numba kernels.

Everything here sees plain floats and float64 arrays in SI units and radians; units and
validation live at the boundary (:mod:`inslab.config`). Each kernel writes into caller
buffers and has a plain NumPy twin in :mod:`inslab.mechanization.numpy_twin` that the
tests compare it with.

This package's ``__init__`` imports nothing heavy (no numba): :func:`compile_notice` tells a
front end (the CLI) when a kernel is about to be compiled, with the expected time.
"""
from __future__ import annotations

import os

#: typical first compilation of each kernel with its callees [s] (bench/run.py, one core of
#: the machine of docs/performance.md); used only for the notice
COMPILE_SECONDS = {"twin_chunk_rect": 6.0, "twin_chunk": 8.0, "shared_chunk": 6.0,
                   "members_chunk_rect": 8.0, "members_chunk": 9.0, "geo_chunk": 7.0, "error_columns": 3.0}

_notify = None


def set_compile_notice(fn) -> None:
    """Register ``fn(message: str)``, called once before kernels are compiled (None: off)."""
    global _notify
    _notify = fn


def _is_cached(disp) -> bool:
    """True when the dispatcher has machine code in memory or (probably) on disk."""
    if getattr(disp, "signatures", None):
        return True
    if not hasattr(disp, "signatures"):  # an ahead-of-time compiled function
        return True
    try:
        cache_file = disp._cache._cache_file
        return os.path.exists(cache_file._index_path)
    except AttributeError:  # numba internals changed: say nothing
        return True


def compile_notice(kernels) -> None:
    """Tell the registered front end which of ``kernels`` (numba dispatchers) will compile
    now, with the expected time; nothing when all are compiled or cached."""
    if _notify is None:
        return
    todo = [k for k in kernels if not _is_cached(k)]
    if not todo:
        return
    names = [getattr(k, "__name__", "kernel") for k in todo]
    secs = sum(COMPILE_SECONDS.get(n, 5.0) for n in names)
    _notify(f"compiling the numba kernels ({', '.join(names)}; first run only, about {secs:.0f} s;"
            " cached afterwards)")
