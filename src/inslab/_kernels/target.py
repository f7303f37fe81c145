"""The vector width of the numba kernels: 512-bit registers on CPUs that have AVX-512.

LLVM vectorises for 256-bit registers on most CPUs with AVX-512 (the tuning feature
``prefer-256-bit``, which dates from the clock penalty of 512-bit instructions on the first
AVX-512 server parts). For the batch kernels it costs speed: the noise generator's 64-bit
hash (``vpmullq``) and float32 transform do twice the lanes per instruction in 512-bit
registers, and a block of 8 members' float64 states is one register. Measured on the
development machine (docs/stochastic.md, "Speed"): the batch rates up to 10-20 % higher, with
and without noise.

:func:`configure` asks numba for the host's CPU features without ``prefer-256-bit`` through
``NUMBA_CPU_FEATURES``, before numba builds its code generator (the first ``@njit`` of the
process). It changes nothing when:

- the environment variable ``INSLAB_VECTOR_WIDTH`` is ``256`` (``512`` or unset: ask for 512
  where the CPU has AVX-512F, DQ, BW and VL);
- ``NUMBA_CPU_FEATURES`` is already set (the user's choice wins);
- numba has already built its code generator in this process (too late: nothing is changed,
  the kernels run with LLVM's default);
- the CPU lacks AVX-512.

Results do not depend on the vector width: the kernels have no floating-point reductions
that LLVM could reorder (no fast-math) and their fused multiply-adds are explicit, so the
same inputs give the same bits (``tests/test_vector_width.py`` runs both widths). Numba's
on-disk cache keys its entries by the CPU features, so the two widths do not mix.

This module imports only the standard library and llvmlite (layer 2, below numba's kernels).
"""
from __future__ import annotations

import os
import sys

#: the AVX-512 subsets the 512-bit code uses (LLVM feature names)
AVX512 = ("avx512f", "avx512dq", "avx512bw", "avx512vl")
#: the environment variable that chooses the width ("256" keeps LLVM's default)
ENV = "INSLAB_VECTOR_WIDTH"
WIDTHS = ("256", "512")

#: what :func:`configure` did in this process (for ``inslab info`` and the tests)
status = "not configured"


def features_512(host_features: str) -> str | None:
    """The feature string for 512-bit vectors from LLVM's host feature string (``+a,-b,...``),
    or None when the host lacks one of :data:`AVX512`."""
    flags = host_features.split(",")
    if not all(f"+{name}" in flags for name in AVX512):
        return None
    kept = [f for f in flags if f not in ("+prefer-256-bit", "-prefer-256-bit") and f]
    return ",".join(kept + ["-prefer-256-bit"])


def _may_have_avx512() -> bool:
    """False when /proc/cpuinfo (Linux) shows no avx512f flag: spares the import of llvmlite
    (~0.1 s) on CPUs without AVX-512. True elsewhere (llvmlite then decides)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return "avx512f" in line.split()
    except OSError:
        pass
    return True


def _codegen_built() -> bool:
    """True when numba's CPU target (and so its code generator) already exists."""
    if "numba" not in sys.modules:
        return False
    registry = sys.modules.get("numba.core.registry")
    target = getattr(registry, "cpu_target", None)
    return target is None or "_toplevel_target_context" in vars(target)


def env_error() -> str | None:
    """The message for a value of ``INSLAB_VECTOR_WIDTH`` that is neither 256 nor 512 (None
    when it is one of them or unset); the CLI reports it as a usage error."""
    value = os.environ.get(ENV)
    if value is None or value.strip() in ("",) + WIDTHS:
        return None
    return (f"{ENV}={value!r}: expected 256 or 512 (the vector width of the numba kernels; "
            "unset: 512 where the CPU has AVX-512)")


def configure() -> str:
    """Ask numba for 512-bit vectors where the CPU has AVX-512 (see the module docstring);
    returns and records what was done in :data:`status`."""
    global status
    width = os.environ.get(ENV, "512").strip() or "512"
    bad = env_error()
    if bad:
        status = bad + ": LLVM's default width"
    elif width == "256":
        status = f"{ENV}=256: LLVM's default width"
    elif os.environ.get("NUMBA_CPU_FEATURES"):
        status = "NUMBA_CPU_FEATURES is set: left as it is"
    elif _codegen_built():
        status = "numba's code generator was built before inslab was imported: LLVM's default width"
    elif not _may_have_avx512():
        status = "no AVX-512 on this CPU: LLVM's default width"
    else:
        from llvmlite import binding as llvm

        feats = features_512(llvm.get_host_cpu_features().flatten())
        if feats is None:
            status = "no AVX-512 on this CPU: LLVM's default width"
        else:
            os.environ["NUMBA_CPU_FEATURES"] = feats   # read by numba's config (and workers)
            config = sys.modules.get("numba.core.config")
            if config is not None:   # numba imported, code generator not built yet
                config.reload_config()
            status = "512-bit vectors (AVX-512, NUMBA_CPU_FEATURES without prefer-256-bit)"
    return status
