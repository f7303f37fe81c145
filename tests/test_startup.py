"""The command line's start-up (issue 26): a run imports only what it uses, and pint is
imported without its optional-module probes and builds its registry from a disk cache that
changes the time, never the registry.

Each probe runs in a fresh interpreter (what is imported depends on what ran before)."""
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TOML = ROOT / "src" / "inslab" / "data" / "default.toml"

#: never imported by `inslab run` of the default scenario: the lab's web stack, SymPy, the
#: cluster, pandas, SciPy's subpackages (the exact platform's rotations, the error models),
#: pint's optional modules (dask, babel, uncertainties)
NEVER_ON_THE_RUN_PATH = ("fastapi", "starlette", "uvicorn", "plotly", "sympy", "dask", "distributed", "pandas",
                         "babel", "uncertainties", "jinja2", "scipy.spatial", "scipy.linalg", "scipy.sparse",
                         "scipy.special", "scipy.integrate", "scipy.optimize")
#: imported by a run only when it writes its plots
PLOTTING = ("matplotlib", "PIL")


def _python(code: str, *args, env=None, timeout=600):
    e = dict(os.environ, MPLBACKEND="Agg")
    e.update(env or {})
    p = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                       env=e, timeout=timeout)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def _present(modules, names):
    return sorted(n for n in names if n in modules)


_BEFORE_PLOTS = r"""
import json, sys
import inslab.cli
from inslab.config import load_scenario
from inslab.simulation import check_budget, simulate
sc = load_scenario(sys.argv[1])
check_budget(sc)
result = simulate(sc)
inslab.cli.summary_table(result)
from inslab.outputs import write_run
import tempfile
write_run(result, tempfile.mkdtemp(), plots=False)
print(json.dumps(sorted(sys.modules)))
"""


def test_the_run_path_before_the_plots_imports_no_plotting_nor_lab():
    """Everything `inslab run` does before its plots (the CLI, the scenario, the run, the summary
    table, the CSV and JSON) imports neither matplotlib nor anything of NEVER_ON_THE_RUN_PATH."""
    mods = set(_python(_BEFORE_PLOTS, DEFAULT_TOML))
    assert "inslab.simulation" in mods and "pint" in mods  # the probe did run
    assert _present(mods, NEVER_ON_THE_RUN_PATH + PLOTTING) == []


_WHOLE_RUN = r"""
import json, sys
from inslab.cli import run_cli
code = run_cli(sys.argv[1:])
print(json.dumps([code, sorted(sys.modules)]))
"""


@pytest.mark.parametrize("command", ["run", "demo"])
def test_inslab_run_imports_matplotlib_only_for_its_plots(tmp_path, command):
    """The whole `inslab run` / `inslab demo`: matplotlib for the plots, nothing of
    NEVER_ON_THE_RUN_PATH; the outputs are all there."""
    args = [command] + ([DEFAULT_TOML] if command == "run" else []) + ["--out", tmp_path / "o"]
    code, mods = _python(_WHOLE_RUN, *args)
    assert code == 0
    mods = set(mods)
    assert "matplotlib" in mods
    assert _present(mods, NEVER_ON_THE_RUN_PATH) == []
    assert sorted(p.name for p in (tmp_path / "o" / "plots").iterdir()) == ["angles.png", "position.png",
                                                                             "velocity.png"]


def test_the_cli_module_alone_imports_no_numerics():
    """`import inslab.cli` (what `inslab --help` and every command start with) imports neither
    NumPy, numba, pint nor rich's tables: each command imports what it needs."""
    mods = set(_python("import json, sys, inslab.cli; print(json.dumps(sorted(sys.modules)))"))
    assert _present(mods, ("numpy", "numba", "pint", "pydantic_core", "matplotlib", "scipy") + NEVER_ON_THE_RUN_PATH) == []


# -- pint ------------------------------------------------------------------------------------
_PINT_PROBE = r"""
import json, sys
from importlib.util import find_spec
from inslab._pint import HIDDEN_FROM_PINT, import_pint
installed = {n: find_spec(n) is not None for n in HIDDEN_FROM_PINT}
pint = import_pint()
after = {n: n in sys.modules for n in HIDDEN_FROM_PINT}
none_left = [n for n in HIDDEN_FROM_PINT if n in sys.modules and sys.modules[n] is None]
importable = {n: find_spec(n) is not None for n in HIDDEN_FROM_PINT}
ok = {}
for n, inst in installed.items():
    if inst:
        __import__(n)          # imports normally after pint
        ok[n] = n in sys.modules and sys.modules[n] is not None
print(json.dumps({"installed": installed, "after": after, "none_left": none_left,
                  "importable": importable, "ok": ok, "has_dask": pint.compat.HAS_DASK,
                  "same": import_pint() is pint}))
"""


def test_pint_is_imported_without_its_optional_modules_which_import_normally_afterwards():
    r = _python(_PINT_PROBE)
    if not any(r["installed"].values()):
        pytest.skip("none of dask, babel, uncertainties is installed: nothing is hidden")
    assert r["after"] == {n: False for n in r["after"]}   # pint did not import them
    assert r["has_dask"] is False
    assert r["none_left"] == []                              # sys.modules restored
    assert r["importable"] == r["installed"]
    assert all(r["ok"].values()) and r["ok"]
    assert r["same"] is True


def test_pint_imported_before_inslab_is_used_as_it_is():
    r = _python("import json, pint, sys\nfrom inslab._pint import import_pint\n"
                "print(json.dumps([import_pint() is pint, pint.compat.HAS_DASK]))")
    from importlib.util import find_spec

    assert r == [True, find_spec("dask") is not None]


def _units(ureg, names):
    """Each unit of ``names`` -> (magnitude of one of it in ``ureg``'s base units, the base
    units), or the exception's name when pint cannot convert it."""
    out = {}
    for name in names:
        try:
            q = ureg.Quantity(1.0, name).to_base_units()
            out[name] = (float(q.magnitude), str(q.units))
        except Exception as exc:  # an offset unit, a unit pint refuses alone
            out[name] = type(exc).__name__
    return out


def test_the_cached_registry_is_the_parsed_registry(tmp_path, monkeypatch):
    """A registry built from the disk cache converts every one of pint's units exactly as the
    one parsed from pint's definition files (the same floats, the same base units), and so do
    the inslab conversions built on it; the second build reads the cache the first wrote."""
    from inslab import _pint

    monkeypatch.setenv("INSLAB_UNIT_CACHE", "off")
    plain = _pint.make_registry()
    assert plain.cache_folder is None
    # every unit the parsed registry holds (a cached one adds some of them, e.g. prefixed
    # aliases, only when first used: their conversions are compared below)
    names = sorted(plain._units)
    monkeypatch.setenv("INSLAB_UNIT_CACHE", str(tmp_path / "cache"))
    first = _pint.make_registry()
    pickles = sorted((tmp_path / "cache").glob("*.pickle"))
    assert pickles and first.cache_folder == tmp_path / "cache"
    stamp = [p.stat().st_mtime_ns for p in pickles]
    cached = _pint.make_registry()
    assert [p.stat().st_mtime_ns for p in pickles] == stamp  # read, not rewritten
    want = _units(plain, names)
    assert len(want) > 500
    assert _units(first, names) == want
    assert _units(cached, names) == want
    for text, unit in (("0.01 deg/h", "rad/s"), ("100 ppm", ""), ("5 arcmin", "rad"), ("900 km/h", "m/s")):
        a, b = plain.Quantity(text).to(unit or "dimensionless"), cached.Quantity(text).to(unit or "dimensionless")
        assert a.magnitude == b.magnitude


def test_a_broken_cache_falls_back_to_parsing_and_is_rebuilt(tmp_path, monkeypatch):
    """A half-written cache file (a process killed while writing it) does not break the
    registry: it is parsed as without a cache, the cache is cleared, and the next build
    writes it afresh."""
    from inslab import _pint

    folder = tmp_path / "cache"
    monkeypatch.setenv("INSLAB_UNIT_CACHE", str(folder))
    _pint.make_registry()
    pickles = sorted(folder.glob("*.pickle"))
    assert pickles
    for p in pickles:
        data = p.read_bytes()
        p.write_bytes(data[: len(data) // 2])
        with pytest.raises(Exception):
            pickle.loads(p.read_bytes())
    ureg = _pint.make_registry()
    assert ureg.cache_folder is None                       # the fallback: parsed
    assert float(ureg.Quantity("1 deg").to("rad").magnitude) == 0.017453292519943295
    assert sorted(folder.glob("*.pickle")) == []           # cleared
    again = _pint.make_registry()
    assert again.cache_folder == folder and sorted(folder.glob("*.pickle"))


def test_an_unusable_cache_folder_falls_back_to_parsing(tmp_path, monkeypatch):
    from inslab import _pint

    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("INSLAB_UNIT_CACHE", str(blocker / "cache"))
    ureg = _pint.make_registry()
    assert ureg.cache_folder is None
    assert float(ureg.Quantity("1 arcmin").to("rad").magnitude) == pytest.approx(2.908882086657216e-4, rel=1e-15)


@pytest.mark.parametrize("value", ["off", "", "0", "OFF"])
def test_the_cache_can_be_switched_off(value, monkeypatch):
    from inslab import _pint

    monkeypatch.setenv("INSLAB_UNIT_CACHE", value)
    assert _pint.cache_folder() is None


def test_python_dash_m_inslab_is_the_command_line():
    p = subprocess.run([sys.executable, "-m", "inslab", "run", "--help"], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert "CONFIG" in p.stdout and "--out" in p.stdout
    p = subprocess.run([sys.executable, "-m", "inslab", "run", "no-such-scenario.toml"], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 2 and "no-such-scenario.toml" in p.stderr and "Traceback" not in p.stderr
