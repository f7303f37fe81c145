"""One contract for the systems: the registry, [system] kind through every command and the API,
the import layering, and no citation of a document outside the repository."""
import ast
import json
from pathlib import Path

import numpy as np
import pytest

from inslab import cli
from inslab.batch import monte_carlo, run_batch, sweep
from inslab.config import ConfigError, load_scenario
from inslab.errors import ErrorFactors, flat_index
from inslab.mechanization.contract import COLUMNS, ERROR_COLUMNS, System
from inslab.mechanization.geographic import COLUMN_NOTES, EXTRA_COLUMNS, errors_from_orthodromic
from inslab.mechanization.systems import SYSTEMS, get_system
from inslab.simulation import ATTITUDE_COLUMNS, on_system, simulate

from conftest import DEG_H, UG, sphere_parked  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "inslab"

SHORT = """
[run]
duration = "20 min"
step = "1 s"
output_interval = "60 s"
integrator = "rk4"

[start]
latitude = "45 deg"
longitude = "10 deg"
track = "0 deg"

[errors]
accel_bias = ["100 ug", "50 ug"]
gyro_drift = ["0.01 deg/h", "0.02 deg/h", "0.05 deg/h"]

[system]
kind = "{kind}"
"""


def test_registry_holds_both_systems_with_the_contract():
    assert set(SYSTEMS) == {"orthodromic", "geographic"}
    for name, s in SYSTEMS.items():
        assert isinstance(s, System) and s.name == name
        assert set(COLUMNS) <= set(s.columns)
        assert len(s.ideal_state) + 10 > 10
        # every column note names a real column of the system
        assert set(s.column_notes) <= set(s.columns)
    assert set(EXTRA_COLUMNS) <= set(COLUMN_NOTES)
    with pytest.raises(ValueError, match="orthodromic, geographic"):
        get_system("wander")


def test_system_kind_in_config_default_and_bad_value():
    assert load_scenario({}).system.kind == "orthodromic"
    assert load_scenario({"system": {"kind": "Geographic"}}).system.kind == "geographic"
    with pytest.raises(ConfigError) as exc:
        load_scenario({"system": {"kind": "geografic"}})
    assert exc.value.key == "system.kind" and "geographic" in str(exc.value)
    # both systems have the exact platform model (tests/test_geographic_exact.py)
    sc = load_scenario({"system": {"kind": "geographic"}, "model": {"platform": "exact"}})
    assert sc.model.platform == "exact" and sc.system.kind == "geographic"


def test_same_scenario_file_runs_both_systems_through_simulate():
    """[system] kind switches the system; the orthodromic run equals the default run bit for
    bit, and at rest with chi = 0 the geographic run with the equivalent factors agrees with it
    to the first-order difference of the two trihedra (independent kernels)."""
    ro = simulate(load_scenario({"run": {"duration": "1 min"}}))
    assert ro.scenario.system.kind == "orthodromic"
    sc = sphere_parked(duration=2 * 3600.0, step=1.0, out=60.0,
                       accel_bias=(100 * UG, 50 * UG), gyro_drift=(0.01 * DEG_H, 0.02 * DEG_H, 0.0))
    sc = sc.replace(run=sc.run.__class__(2 * 3600.0, 1.0, 60.0, "rk4"))
    o = simulate(sc)
    o2 = simulate(on_system(sc, "orthodromic"))
    for c in COLUMNS:
        np.testing.assert_array_equal(o[c], o2[c])
    g = simulate(on_system(sc.replace(errors=errors_from_orthodromic(sc.errors)), "geographic"))
    assert g.scenario.system.kind == "geographic" and set(g.columns) == set(SYSTEMS["geographic"].columns) | set(ATTITUDE_COLUMNS)
    assert g.states.system == "geographic" and g.states.members.shape[2] == 7
    # north/east position and velocity errors are frame independent: at rest, chi = 0, the two
    # systems' trihedra coincide; they differ only through the geographic computer's azimuth
    # command d(v_E) tan(phi)/R from its own velocity error (a few m/s -> ~1e-5 rad of extra
    # azimuth over 2 h), a coupling of relative size ~1e-4: agreement to 1e-3 of the peak
    for c in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps"):
        peak = np.max(np.abs(o[c]))
        assert peak > 0
        assert np.max(np.abs(g[c] - o[c])) < 1e-3 * peak, c


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_batch_members_equal_single_runs_for_each_system(kind):
    sc = load_scenario(_toml(kind))
    base = sc.errors.packed()
    errs = np.repeat(base[None, :], 3, axis=0)
    errs[1, flat_index("tilt", 0)] = 2e-4
    errs[2, flat_index("gyro_drift", 2)] = 0.1 * DEG_H
    b = run_batch(sc, errs)
    for m in range(3):
        r = simulate(sc.replace(errors=ErrorFactors.from_packed(errs[m])))
        for c in ERROR_COLUMNS:
            np.testing.assert_allclose(b.columns[c][m], r[c], rtol=1e-12, atol=1e-12, err_msg=f"{kind} {c}")
    s = sweep(sc, "accel_bias", 0, [0.0, 100 * UG])
    assert s.columns["err_north_m"].shape[0] == 2
    mc = monte_carlo(sc, ErrorFactors(tilt=(1e-4, 1e-4)), 8, seed=3)
    assert mc.columns["alpha_x_arcmin"].shape[0] == 8
    assert np.all(np.isfinite(mc.stats()["err_north_m"]["std"]))


def _toml(kind):
    import tomllib

    return tomllib.loads(SHORT.replace("{kind}", kind))


def _cli(args, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(args)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_every_command_runs_each_system_from_one_file(kind, tmp_path, capsys):
    cfg = tmp_path / "sc.toml"
    cfg.write_text(SHORT.replace("{kind}", kind), encoding="utf-8")
    code, out, err = _cli(["run", str(cfg), "--out", str(tmp_path / "run")], capsys)
    assert code == 0, err
    assert f"{kind} system" in out
    header = (tmp_path / "run" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == list(SYSTEMS[kind].columns) + list(ATTITUDE_COLUMNS)
    summ = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summ["system"] == kind and summ["scenario"]["system"]["kind"] == kind
    r = simulate(load_scenario(cfg))
    assert summ["final"]["err_north_m"] == pytest.approx(r["err_north_m"][-1], rel=1e-12)
    code, _, err = _cli(["compare", str(cfg), "--out", str(tmp_path / "cmp")], capsys)
    assert code == 0, err
    cmp = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert cmp["scenario"]["system"]["kind"] == kind
    assert cmp["peaks_direct"]["err_north_m"] == pytest.approx(np.max(np.abs(r["err_north_m"])), rel=1e-12)
    # each system's own linear error model (inslab.errormodel.models.LINEAR_MODELS)
    assert cmp["info"]["system"] == kind
    assert cmp["metrics"]["err_north_m"]["linear"] < 0.05
    code, _, err = _cli(["sweep", str(cfg), "--factor", "accel_bias[0]", "--values", "0 ug,100 ug",
                         "--out", str(tmp_path / "sw")], capsys)
    assert code == 0, err
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\ntilt = ["1 arcmin", "1 arcmin"]\n', encoding="utf-8")
    code, _, err = _cli(["montecarlo", str(cfg), "--members", "16", "--sigma-file", str(sig), "--seed", "1",
                         "--out", str(tmp_path / "mc")], capsys)
    assert code == 0, err
    # the sweep's member with 100 ug equals a single run of that scenario
    mem = np.genfromtxt(tmp_path / "sw" / "members.csv", delimiter=",", names=True)
    assert mem["err_north_mfinal"][1] == pytest.approx(r["err_north_m"][-1], rel=1e-9)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            for a in node.names:
                out.add(f"{node.module}.{a.name}")
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_nothing_below_simulation_imports_it():
    """docs/architecture.md: the kernels, mechanization (the systems) and the layers under them
    never import inslab.simulation (nor anything above it), even lazily inside a function."""
    above = ("inslab.simulation", "inslab.batch", "inslab.cli", "inslab.studies", "inslab.report",
             "inslab.errormodel", "inslab.outputs", "inslab.plot")
    below = list((SRC / "_kernels").glob("*.py")) + list((SRC / "mechanization").glob("*.py"))
    below += [SRC / f for f in ("earth.py", "frames.py", "errors.py", "scenario.py", "motion.py", "units.py",
                                "run_budget.py")]
    # the layer-1 packages (issue 28: config.py and noise.py became packages)
    below += list((SRC / "config").glob("*.py")) + list((SRC / "noise").glob("*.py"))
    assert len(below) > 30  # the globs found the packages
    for p in below:
        bad = {m for m in _imports(p) if m.startswith(above)}
        assert not bad, f"{p.relative_to(ROOT)} imports {bad}"


def test_no_citation_outside_the_repository():
    """Code, docs, README, examples and templates cite only documents in the repository."""
    # a walk of the tree, not `git ls-files`: CI runs the suite in a copy without .git
    skip = {"__pycache__", "artifacts", ".pytest_cache"}
    files = ["README.md"] + sorted(
        str(p.relative_to(ROOT)) for top in ("src", "docs", "examples", "tests", "bench") for p in (ROOT / top).rglob("*")
        if p.is_file() and not skip.intersection(p.relative_to(ROOT).parts)
        and not any(part.endswith(".egg-info") for part in p.parts))
    assert len(files) > 100  # the walk found the tree
    pattern = ("SYSTEM" + ".md", "../" + "shared", "lab-manual" + "-ru", "/work" + "/")
    for f in files:
        p = ROOT / f
        if p.suffix not in (".py", ".md", ".j2", ".toml", ".txt", ".html") or not p.is_file():
            continue
        text = p.read_text(encoding="utf-8", errors="replace")
        for pat in pattern:
            assert pat not in text, f"{f} cites {pat!r}"
    assert (ROOT / "docs" / "specification.md").is_file()


def test_run_prints_the_small_angle_warning(tmp_path, capsys):
    cfg = tmp_path / "big.toml"
    cfg.write_text('[run]\nduration = "5 min"\nstep = "1 s"\noutput_interval = "60 s"\n'
                   '[errors]\ntilt = ["5 deg", "0 deg"]\n', encoding="utf-8")
    code, out, err = _cli(["run", str(cfg), "--out", str(tmp_path / "o")], capsys)
    assert code == 0, err
    flat = " ".join(out.split())
    assert "warning:" in flat and '[model] platform = "exact"' in flat
    summ = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summ["warnings"] and "5 deg" in summ["warnings"][0]
    cfg.write_text(cfg.read_text() + '[model]\nplatform = "exact"\n', encoding="utf-8")
    code, out, _ = _cli(["run", str(cfg), "--out", str(tmp_path / "x")], capsys)
    assert code == 0 and "warning:" not in out


def test_geographic_refuses_transport_only_coriolis_with_a_message(tmp_path, capsys):
    """The geographic computer has no "transport only" form of (2U + rho) x V: the option is
    refused by name (config and API), not silently run as the full term."""
    from inslab._exceptions import ConfigError
    from inslab.config import load_scenario
    from conftest import run_cli, write_file

    text = ('[system]\nkind = "geographic"\n[model]\ncoriolis = "transport_only"\n'
            '[run]\nduration = "60 s"\nstep = "1 s"\n')
    with pytest.raises(ConfigError, match=r'model\.coriolis.*transport_only.*true or false with system\.kind = "geographic"'):
        load_scenario(write_file(tmp_path, text))
    code, _, err = run_cli(["run", str(write_file(tmp_path, text)), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "model.coriolis" in err and "Traceback" not in err
    # the orthodromic system takes it, and the geographic one takes true / false
    load_scenario(write_file(tmp_path, text.replace("geographic", "orthodromic"), "o.toml"))
    load_scenario(write_file(tmp_path, text.replace('"transport_only"', "false"), "g.toml"))
