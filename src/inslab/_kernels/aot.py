"""Ahead-of-time compilation of the kernels a default run calls (``inslab demo``, ``inslab run``).

``python -m inslab._kernels.aot`` compiles the kernels of :data:`AOT_KERNELS` with numba's
``pycc`` into the extension module ``inslab/_kernels/_aot*.so``, for this machine's CPU:

- :func:`inslab._kernels.twin.twin_chunk_rect` (the rectangle scheme, one member: the
  default scenario and most single runs);
- :func:`inslab._kernels.columns.error_columns` (the error columns of the output), used for
  runs of one member (compiled without ``parallel``: its loop over the members is serial in
  the module, so several members take the JIT kernel, which runs them in parallel).

A default run then compiles nothing, and numba's compiler (its target context, ~0.5 s of
imports and set-up) is never started: the module's functions are plain CPython extension
functions. The other kernels still compile on first use and are cached by numba. It is a
build step: run it after installing or after changing the kernels' code.

The module is used only when its stamp (a hash of the kernels' source files, the versions,
the CPU) matches the sources it is loaded with; otherwise the JIT kernels run (:func:`load`).
Its results are the JIT kernels' bit for bit (no fast-math; the fused multiply-adds are
explicit), which ``tests/test_kernel_aot.py`` checks when the module is built.
"""
from __future__ import annotations

import hashlib
import importlib
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the files whose code the module compiles (the kernels of AOT_KERNELS and their building blocks)
SOURCES = ("twin.py", "truth.py", "computer.py", "layout.py", "geodesy.py", "columns.py")
STAMP = HERE / "_aot_stamp.txt"
MODULE = "_aot"

# the argument types of the kernels as their callers pass them
_A1 = "f8[::1]"
_A2 = "f8[:, ::1]"
_A3 = "f8[:, :, ::1]"
#: twin_chunk_rect, as simulation.run_direct passes its arguments (mechanization/orthodromic.py)
SIGNATURE = ("void(i8, i8, f8, {a2}, {a1}, i8[::1], i8, {a2}, {a1}, {a1}, {a1}, {a1}, i8[::1], "
             "{a1}, {a1}, {a2}, {a2}, i8)").format(a1=_A1, a2=_A2)
#: error_columns(E_true, E_comp, h, ideal, m_r, n_r, real, alpha, a_off, out), as
#: mechanization.orthodromic._error_columns_kernel passes them (every array C-contiguous)
COLUMNS_SIGNATURE = "void({a1}, {a1}, {a1}, {a3}, {a1}, {a1}, {a3}, {a3}, i8, {a3})".format(a1=_A1, a3=_A3)

#: the kernels compiled ahead of time: name -> (its module under inslab._kernels, signature)
AOT_KERNELS = {
    "twin_chunk_rect": ("twin", SIGNATURE),
    "error_columns": ("columns", COLUMNS_SIGNATURE),
}


def source_stamp() -> str:
    """sha256 of the kernels' source files, the Python, numba and NumPy versions and the
    host CPU (what the compiled module was built from, with and for).

    :func:`load` computes it with the versions found at run time, so a module built by
    ``pip install .`` in pip's isolated build environment (setup.py) is used only when that
    environment's numba and NumPy are the installed ones and the CPU is the build machine's
    (``target_cpu="host"``); otherwise the JIT kernel runs."""
    import numba
    import numpy
    from llvmlite import binding as llvm

    host = f"{llvm.get_host_cpu_name()}|{llvm.get_host_cpu_features().flatten()}"
    h = hashlib.sha256(f"{sys.version}|{numba.__version__}|{numpy.__version__}|{host}".encode())
    for name in SOURCES:
        h.update((HERE / name).read_bytes())
    return h.hexdigest()


_STAMPS = {}


def _current_stamp() -> str:
    """:func:`source_stamp`, computed once per process (it reads the sources and asks LLVM
    for the CPU)."""
    if "stamp" not in _STAMPS:
        _STAMPS["stamp"] = source_stamp()
    return _STAMPS["stamp"]


def build(target_cpu: str = "host", verbose: bool = False) -> Path:
    """Compile the module next to the sources; returns its path."""
    from numba.pycc import CC

    cc = CC(MODULE, __name__)
    cc.output_dir = str(HERE)
    cc.target_cpu = target_cpu
    cc.verbose = verbose
    for name, (module, signature) in AOT_KERNELS.items():
        cc.export(name, signature)(_jit(name).py_func)
    STAMP.unlink(missing_ok=True)
    cc.compile()
    STAMP.write_text(source_stamp() + "\n")
    built = sorted(HERE.glob(f"{MODULE}.*.so")) + sorted(HERE.glob(f"{MODULE}.*.pyd"))
    return built[0] if built else HERE / MODULE


def load():
    """The compiled module when it is built from the current sources, else None (also when
    the environment variable INSLAB_NO_AOT is set: bench/run.py measures the JIT path)."""
    if os.environ.get("INSLAB_NO_AOT"):
        return None
    try:
        if STAMP.read_text().strip() != _current_stamp():
            return None
        from inslab._kernels import _aot  # noqa: F401  (built by build())
    except (OSError, ImportError):
        return None
    return _aot


def _jit(name: str):
    """The numba (JIT) dispatcher of kernel ``name`` of :data:`AOT_KERNELS`."""
    module = AOT_KERNELS[name][0]
    return getattr(importlib.import_module(f"inslab._kernels.{module}"), name)


_KERNELS = {}


def kernel(name: str):
    """The kernel ``name`` of :data:`AOT_KERNELS`: the compiled module's when it is built
    from the current sources and has it, else the numba (JIT) dispatcher."""
    if name not in _KERNELS:
        mod = load()
        _KERNELS[name] = getattr(mod, name, None) or _jit(name)
    return _KERNELS[name]


if __name__ == "__main__":  # pragma: no cover - a build step
    import time

    t = time.perf_counter()
    path = build(verbose="-v" in sys.argv)
    print(f"built {path} in {time.perf_counter() - t:.1f} s")
