"""Ahead-of-time compilation of the single-run kernel (``inslab demo``, ``inslab run``).

``python -m inslab._kernels.aot`` compiles :func:`inslab._kernels.twin.twin_chunk_rect` (the
rectangle scheme, one member: the default scenario and most single runs) with numba's
``pycc`` into the extension module ``inslab/_kernels/_aot*.so``, for this machine's CPU. A
first run then starts without compiling it (the other kernels still compile on first use
and are cached by numba). It is a build step: run it after installing or after changing the
kernels' code.

The module is used only when its stamp (a hash of the kernels' source files) matches the
sources it is loaded with; otherwise the JIT kernel runs (:func:`load`). Its results are the
JIT kernel's bit for bit (no fast-math; the fused multiply-adds are explicit), which
``tests/test_kernel_aot.py`` checks when the module is built.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the files whose code the module compiles (twin_chunk_rect and its building blocks)
SOURCES = ("twin.py", "truth.py", "computer.py", "layout.py", "geodesy.py")
STAMP = HERE / "_aot_stamp.txt"
MODULE = "_aot"

# the argument types of twin_chunk as simulation.run_direct passes them
_A1 = "f8[::1]"
_A2 = "f8[:, ::1]"
SIGNATURE = ("void(i8, i8, f8, {a2}, {a1}, i8[::1], i8, {a2}, {a1}, {a1}, {a1}, {a1}, i8[::1], "
             "{a1}, {a1}, {a2}, {a2}, i8)").format(a1=_A1, a2=_A2)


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


def build(target_cpu: str = "host", verbose: bool = False) -> Path:
    """Compile the module next to the sources; returns its path."""
    from numba.pycc import CC

    from inslab._kernels import twin

    cc = CC(MODULE, __name__)
    cc.output_dir = str(HERE)
    cc.target_cpu = target_cpu
    cc.verbose = verbose
    cc.export("twin_chunk_rect", SIGNATURE)(twin.twin_chunk_rect.py_func)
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
        if STAMP.read_text().strip() != source_stamp():
            return None
        from inslab._kernels import _aot  # noqa: F401  (built by build())
    except (OSError, ImportError):
        return None
    return _aot


_KERNELS = {}


def kernel(name: str):
    """The kernel ``name`` of :mod:`inslab._kernels.twin`: the compiled module's when it is
    built from the current sources and has it, else the numba (JIT) dispatcher."""
    if name not in _KERNELS:
        from inslab._kernels import twin

        mod = load()
        _KERNELS[name] = getattr(mod, name, None) or getattr(twin, name)
    return _KERNELS[name]


if __name__ == "__main__":  # pragma: no cover - a build step
    import time

    t = time.perf_counter()
    path = build(verbose="-v" in sys.argv)
    print(f"built {path} in {time.perf_counter() - t:.1f} s")
