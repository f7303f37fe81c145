"""Build hook: compile the ahead-of-time kernels of a single run (``inslab._kernels.aot``:
the rectangle step loop and the error columns) into the package build.

The metadata lives in pyproject.toml; this file only adds two commands:

- ``build_py`` copies the sources as usual, then runs ``python -m inslab._kernels.aot`` on the
  build tree's copy (``<build_lib>/inslab/_kernels/``), which writes ``_aot*.so`` and its
  stamp next to that copy (never into the source tree). If compiling fails (no C compiler,
  an unsupported platform) the build goes on with a one-line warning and the installed
  package uses the JIT kernel. ``INSLAB_NO_AOT_BUILD=1`` skips the step; editable installs
  skip it too (the module is built by hand there: ``python -m inslab._kernels.aot``).
- ``has_ext_modules`` makes the wheel platform-specific (it may hold a CPython extension
  module compiled for the build machine's CPU), so it is never taken for a pure wheel.
"""
import os
import subprocess
import sys
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py as _build_py

#: wall-clock bound of the compilation [s] (it takes 10-60 s; a hung compiler must not hang pip)
AOT_TIMEOUT_S = 900


def _skip_aot() -> bool:
    return os.environ.get("INSLAB_NO_AOT_BUILD", "") not in ("", "0")


def _reason(stderr: str) -> str:
    """The line of a failed compilation's output that says why (the last error line)."""
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if "Error" in ln or "error" in ln]
    return (errors or lines or ["no stamp written"])[-1][:200]


class build_py(_build_py):
    def run(self):
        super().run()
        if _skip_aot() or getattr(self, "editable_mode", False):
            return
        self._build_aot(Path(self.build_lib).resolve())

    def _build_aot(self, build_lib: Path) -> None:
        kernels = build_lib / "inslab" / "_kernels"
        # prepend: pip's isolated build environment reaches its packages through PYTHONPATH
        path = os.pathsep.join(filter(None, [str(build_lib), os.environ.get("PYTHONPATH")]))
        env = dict(os.environ, PYTHONPATH=path, INSLAB_NO_AOT="", PYTHONDONTWRITEBYTECODE="1")
        try:
            proc = subprocess.run([sys.executable, "-m", "inslab._kernels.aot"], cwd=str(build_lib),
                                  env=env, capture_output=True, text=True, timeout=AOT_TIMEOUT_S)
            ok = proc.returncode == 0 and (kernels / "_aot_stamp.txt").exists()
            why = "" if ok else _reason(proc.stderr)
        except (OSError, subprocess.SubprocessError) as exc:
            ok, why = False, str(exc)
        if ok:
            print(proc.stdout.strip())
            return
        for leftover in list(kernels.glob("_aot*.so")) + list(kernels.glob("_aot*.pyd")):
            leftover.unlink()
        (kernels / "_aot_stamp.txt").unlink(missing_ok=True)
        sys.stderr.write(f"warning: inslab: ahead-of-time kernel not built ({why}); "
                         "the first run will compile it with numba\n")


class BinaryDistribution(Distribution):
    """Platform-specific (the wheel may hold an extension module compiled for this CPU), so
    that the wheel is tagged cpXY-cpXY-<platform> and installed into platlib."""

    def has_ext_modules(self):
        return not _skip_aot()


setup(cmdclass={"build_py": build_py}, distclass=BinaryDistribution)
