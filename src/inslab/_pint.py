"""pint, imported and its registry built at the lowest cost (issue 26: the CLI's start-up).

Two costs of pint are not needed by inslab and are avoided here:

- **Optional-module probes.** ``import pint`` imports dask, babel and uncertainties when
  they are installed (``pint.compat``), for quantities of dask arrays, locale-aware
  formatting and quantities with uncertainties; inslab uses none of them, and dask alone
  (present for ``--workers``) costs ~0.15-0.3 s. :func:`import_pint` imports pint with those
  names hidden (``sys.modules[name] = None`` for the duration of the import, then restored,
  so that they import normally afterwards). When pint was imported before inslab, it is used
  as it is.
- **Parsing the definitions.** Building ``pint.UnitRegistry()`` parses pint's definition
  files (~0.2 s). :func:`make_registry` gives pint a disk cache of the parsed definitions
  (pint's ``cache_folder``: pickles keyed by the definition files, invalidated when they
  change) in :func:`cache_folder`. Any failure of the cached path (an unwritable folder, a
  file half written by a concurrent process) falls back to the plain registry: the cache
  changes the time, never the registry.

``INSLAB_UNIT_CACHE`` sets the cache folder; ``off`` (or an empty value) disables the cache.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

#: installed optional modules that ``pint.compat`` would import and inslab never uses
HIDDEN_FROM_PINT = ("dask", "babel", "uncertainties")

#: values of INSLAB_UNIT_CACHE that disable the disk cache
_OFF = ("", "0", "off", "none", "no")


def import_pint():
    """The ``pint`` module, imported without its optional-module probes (see the module
    docstring); the already imported module when there is one."""
    if "pint" in sys.modules:
        return sys.modules["pint"]
    saved = {name: sys.modules[name] for name in HIDDEN_FROM_PINT if name in sys.modules}
    for name in HIDDEN_FROM_PINT:
        if name not in saved:
            sys.modules[name] = None  # "import name" raises ImportError, find_spec(name) is None
    try:
        import pint
    finally:
        for name in HIDDEN_FROM_PINT:
            if name in saved:
                sys.modules[name] = saved[name]
            elif sys.modules.get(name, 0) is None:
                del sys.modules[name]
    return pint


def cache_folder() -> Path | None:
    """Where the parsed definitions are cached: ``$INSLAB_UNIT_CACHE``, else the user's cache
    folder (``~/.cache/inslab/pint`` on Linux); None when disabled."""
    env = os.environ.get("INSLAB_UNIT_CACHE")
    if env is not None:
        return None if env.strip().lower() in _OFF else Path(env)
    try:
        import platformdirs  # a dependency of pint

        return Path(platformdirs.user_cache_path(appname="inslab", appauthor=False)) / "pint"
    except Exception:  # no platformdirs, no home folder: no cache
        return None


def make_registry():
    """A ``pint.UnitRegistry`` with pint's default definitions, from the disk cache when it
    can be used (else parsed, as ``pint.UnitRegistry()``)."""
    pint = import_pint()
    folder = cache_folder()
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            return pint.UnitRegistry(cache_folder=folder)
        except Exception:  # unwritable folder, a truncated or foreign pickle: no cache this time
            _clear(folder)  # and a fresh one next time (a half-written file would fail every run)
    return pint.UnitRegistry()


def _clear(folder: Path) -> None:
    """Remove the cache's files from ``folder`` (best effort)."""
    for pattern in ("*.pickle", "*.json"):
        for path in folder.glob(pattern):
            try:
                path.unlink()
            except OSError:
                pass
