"""Robustness (docs/robustness.md): the four findings of a new user's first session, the run
budget, numeric health, validity warnings, physical bounds, staged output folders and the
CLI's error wrapper.

The four ``test_finding_*`` tests failed on the code before the fix (checked with
``git stash``) and pass now.
"""
import json
import re
import math
import os
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from inslab import cli, io
from inslab._exceptions import BudgetError, ConfigError, NumericalError
from inslab.config import load_scenario
from inslab.scenario import Motion, RunSettings, Scenario
from inslab.simulation import (
    RAD2ARCMIN, SMALL_ANGLE_LIMIT_RAD, check_budget, limits, run_budget, simulate, validity_warnings,
)

from conftest import child_env, sigint_default

SHORT = """
[run]
duration = "10 min"
step = "1 s"
output_interval = "60 s"
[errors]
accel_bias = ["100 ug", "0 ug"]
"""


def _cli(args, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(args)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def _write(tmp_path, text, name="sc.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def _tree(path):
    """Every file under ``path`` with its bytes (to prove a folder unchanged)."""
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def _no_staging_left(parent):
    return not [p for p in parent.iterdir() if p.name.endswith(io.STAGING_SUFFIX)]


# -- finding 1: usage errors without click ---------------------------------------------------
@pytest.mark.parametrize("args,needle", [
    (["run", "--bogus"], "--bogus"),
    (["montecarlo", "cfg.toml", "--members", "-5", "--sigma-file", "s.toml"], "--members"),
    (["sweep"], "config"),
    (["nosuchcommand"], "nosuchcommand"),
    (["run", "x.toml", "--max-memory", "lots"], "--max-memory"),
])
def test_finding_1_usage_errors_need_no_click(monkeypatch, capsys, args, needle):
    """typer >= 0.29 does not install click: a usage error must not import it."""
    monkeypatch.setitem(sys.modules, "click", None)  # `import click` now fails
    code, _, err = _cli(args, capsys)
    assert code == 2
    assert needle in err and err.startswith("error: ")
    assert "Traceback" not in err and "ModuleNotFoundError" not in err


def test_finding_1_in_a_fresh_process_without_click(tmp_path):
    """The same as a user sees it: a new interpreter in which click cannot be imported."""
    code = ("import sys; sys.modules['click'] = None; sys.argv[0] = 'inslab'; "
            "from inslab.cli import main; main()")
    p = subprocess.run([sys.executable, "-c", code, "run", "--bogus"], capture_output=True,
                       text=True, env=child_env(), timeout=120, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert "No such option: --bogus" in p.stderr and "Traceback" not in p.stderr


# -- finding 2: a long duration is refused before any work, with the figures ----------------
def test_finding_2_huge_duration_refused_with_figures(tmp_path, capsys):
    cfg = _write(tmp_path, '[run]\nduration = "1e9 h"\n')
    out = tmp_path / "res"
    t0 = time.perf_counter()
    code, _, err = _cli(["run", str(cfg), "--out", str(out)], capsys)
    assert time.perf_counter() - t0 < 30  # refused before work (the old code tried 47 TiB)
    assert code == 2 and "Traceback" not in err and "MemoryError" not in err
    # 1e9 h at 10 s per output row: 3.6e11 rows; at 0.1 s per step: 3.6e13 steps
    assert "3.6e+11 output rows" in err and "3.6e+13 steps" in err
    assert "TiB" in err and "run.duration" in err and "run.output_interval" in err
    assert "--max-memory" in err
    assert not out.exists() and _no_staging_left(tmp_path)


def test_budget_figures_are_the_grid():
    """run_budget counts what run_direct allocates: steps = duration/step, rows = steps/decim + 1."""
    sc = load_scenario({"run": {"duration": "2 h", "step": "0.5 s", "output_interval": "30 s"}})
    b = run_budget(sc, members=7)
    assert (b.n_steps, b.n_out, b.members) == (14400, 241, 7)  # 2 h / 0.5 s; every 60th step
    r = simulate(sc)
    assert r.states.shared.shape[0] == b.n_out
    # the memory figure covers the states actually allocated (8 bytes per float)
    assert b.bytes >= 8 * b.n_out * (r.states.shared.shape[1] + 7 * r.states.members.shape[2])


def test_max_memory_and_max_steps_override_the_limits(tmp_path, capsys):
    cfg = _write(tmp_path, SHORT)
    out = tmp_path / "res"
    # 601 s / 1 s steps -> 600 steps; 11 rows: a 1 kB limit refuses, anywhere on the line
    code, _, err = _cli(["run", str(cfg), "--out", str(out), "--max-memory", "1kB"], capsys)
    assert code == 2 and "more than the limit of 1000 B" in err and "11 output rows" in err
    assert not out.exists()
    code, _, err = _cli(["--max-steps", "100", "run", str(cfg), "--out", str(out)], capsys)
    assert code == 2 and "600 integration steps" in err and "--max-steps" in err
    code, _, _ = _cli(["run", str(cfg), "--max-steps=600", "--max-memory", "1GiB", "--out", str(out)], capsys)
    assert code == 0 and (out / "timeseries.csv").exists()


def test_budget_checked_before_monte_carlo_draws(tmp_path, capsys):
    """10^12 members: refused by the budget, not by a MemoryError drawing their errors."""
    cfg = _write(tmp_path, SHORT)
    sig = _write(tmp_path, '[errors]\naccel_bias = ["100 ug", "100 ug"]\n', "sig.toml")
    code, _, err = _cli(["montecarlo", str(cfg), "--members", "1000000000000", "--sigma-file", str(sig),
                         "--out", str(tmp_path / "mc")], capsys)
    assert code == 2 and "members" in err and "Traceback" not in err


def test_limits_context_is_scoped():
    sc = load_scenario(SHORT_DICT)
    with limits(max_steps=10):
        with pytest.raises(BudgetError) as exc:
            check_budget(sc)
        assert exc.value.figures["n_steps"] == 600 and exc.value.figures["limit"] == 10
    assert check_budget(sc).n_steps == 600


SHORT_DICT = {"run": {"duration": "10 min", "step": "1 s", "output_interval": "60 s"}}


# -- finding 3: a run that blows up fails; a runaway run is announced -----------------------
def test_finding_3_orbital_speed_is_refused(tmp_path, capsys):
    cfg = _write(tmp_path, '[motion]\nkind = "cruise"\nspeed = "1e7 m/s"\n')
    out = tmp_path / "res"
    code, stdout, err = _cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code in (2, 3)
    assert "orbital velocity" in err and "motion.speed" in err
    assert "nan" not in stdout.lower()  # no table of NaN
    assert not out.exists() and _no_staging_left(tmp_path)


def test_numeric_health_stops_at_the_first_non_finite_state():
    """Built in Python (past the config's bounds), 1e7 m/s goes non-finite within a minute."""
    sc = Scenario(run=RunSettings(3600.0, 0.1, 10.0), motion=Motion("cruise", speed=1e7))
    with pytest.raises(NumericalError) as exc:
        simulate(sc)
    e = exc.value
    assert e.t_s is not None and 0 < e.t_s <= 60.0
    assert e.quantity.startswith(("truth.", "ideal.", "real."))
    assert "orbital velocity" in e.cause
    assert f"t = {e.t_s:.6g} s" in str(e)


def test_numeric_health_time_matches_the_kernel_output():
    """The reported time is the first output sample with a non-finite value, as found by
    running the kernels without the check (a plain loop over the same chunks)."""
    import inslab.simulation as sim

    sc = Scenario(run=RunSettings(600.0, 0.1, 1.0), motion=Motion("cruise", speed=1e7))
    with pytest.raises(NumericalError) as exc:
        simulate(sc)
    saved = sim.check_chunk
    try:
        sim.check_chunk = lambda *a, **k: None
        states = sim.run_direct(sc)
    finally:
        sim.check_chunk = saved
    bad = ~np.isfinite(states.shared).all(axis=1) | ~np.isfinite(states.members[0]).all(axis=1)
    assert bad.any()
    assert exc.value.t_s == pytest.approx(states.t[np.argmax(bad)])


def test_blow_up_exits_3_and_writes_nothing(tmp_path, capsys):
    """A scenario inside the config's bounds whose step is far too large for the motion:
    7.8 km/s with 1000 s steps (the trihedron turns 1.2 rad per step)."""
    cfg = _write(tmp_path, """
        [run]
        duration = "100 h"
        step = "1000 s"
        output_interval = "1000 s"
        [motion]
        kind = "cruise"
        speed = "7800 m/s"
    """)
    out = tmp_path / "res"
    out.mkdir()
    (out / "keep.txt").write_text("previous")
    code, stdout, err = _cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 3
    assert "not a finite number" in err and "t = " in err and "run.step = 1000 s is too large" in err
    assert "Traceback" not in err
    assert _tree(out) == {"keep.txt": b"previous"} and _no_staging_left(tmp_path)


def test_finding_3_runaway_step_is_announced_and_interruptible(tmp_path):
    """`step = 1e-9 s`, `duration = 1 s`: 10^9 steps. The CLI says so before the work (steps,
    expected time) and Ctrl-C stops it cleanly; the old code ran for minutes in silence."""
    import signal

    cfg = _write(tmp_path, '[run]\nduration = "1 s"\nstep = "1e-9 s"\noutput_interval = "1 s"\n')
    out = tmp_path / "res"
    p = subprocess.Popen([sys.executable, "-m", "inslab.cli", "run", str(cfg), "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=child_env(),
                         preexec_fn=sigint_default)
    try:
        line = ""
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = p.stderr.readline()
            if line.startswith("this run:") or not line:
                break
        assert line.startswith("this run:"), line
        assert "1e+09 steps" in line and "expected to take about" in line
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
        _, rest = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, rest
    assert "interrupted" in rest and "Traceback" not in rest
    assert not out.exists() and _no_staging_left(tmp_path)


# -- finding 4: validity warnings --------------------------------------------------------------
def test_finding_4_large_tilt_warns_in_summary_and_on_screen(tmp_path, capsys):
    cfg = _write(tmp_path, '[run]\nduration = "10 min"\nstep = "1 s"\noutput_interval = "60 s"\n'
                           '[errors]\ntilt = ["30 deg", "30 deg"]\n')
    out = tmp_path / "res"
    code, stdout, _ = _cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["warnings"] and "platform angles reach" in summary["warnings"][0]
    assert "warning: platform angles reach" in " ".join(stdout.split())


def test_validity_threshold_is_inside_the_1_percent_range():
    """The dropped term of the platform matrix I + [a x] + [a x]^2/2 relative to the kept one,
    from the exact rotation about one axis: (1 - cos a) / a. At the threshold it is below 1 %,
    and 1 % is reached at 0.02 rad, not far above it (the threshold is not needlessly strict)."""
    def ratio(a):
        return (1.0 - math.cos(a)) / a

    assert ratio(SMALL_ANGLE_LIMIT_RAD) <= 0.01
    assert ratio(0.02) == pytest.approx(0.01, rel=1e-3)
    assert SMALL_ANGLE_LIMIT_RAD > 0.8 * 0.02


def test_validity_warnings_only_beyond_the_threshold():
    sc = load_scenario({})
    inside = (SMALL_ANGLE_LIMIT_RAD * 0.99) * RAD2ARCMIN
    cols = {"t_s": np.array([0.0, 10.0, 20.0]), "alpha_x_arcmin": np.array([0.0, inside, -inside]),
            "alpha_y_arcmin": np.zeros(3), "alpha_z_arcmin": np.zeros(3)}
    assert validity_warnings(sc, cols) == []
    cols["alpha_z_arcmin"] = np.array([0.0, 0.0, -1.5 * SMALL_ANGLE_LIMIT_RAD * RAD2ARCMIN])
    assert len(validity_warnings(sc, cols)) == 1
    # batch columns (members, n_out) too
    cols["alpha_z_arcmin"] = np.array([[0.0, 0.0, 0.0], [0.0, 2 * SMALL_ANGLE_LIMIT_RAD * RAD2ARCMIN, 0.0]])
    assert len(validity_warnings(sc, cols)) == 1


def test_batch_warnings(tmp_path, capsys):
    cfg = _write(tmp_path, SHORT)
    code, stdout, _ = _cli(["sweep", str(cfg), "--factor", "tilt[0]", "--values", "0 deg,5 deg",
                            "--out", str(tmp_path / "sw")], capsys)
    assert code == 0 and "warning: platform angles reach" in " ".join(stdout.split())


def test_default_scenario_has_no_warnings():
    from inslab.config import load_default

    r = simulate(load_default())
    assert r.warnings == []


# -- physical bounds ----------------------------------------------------------------------------
@pytest.mark.parametrize("data,key,needle", [
    ({"motion": {"kind": "cruise", "speed": "8 km/s"}}, "motion.speed", "orbital velocity"),
    ({"motion": {"kind": "legs", "initial_speed": "9000 m/s", "legs": [{"duration": "1 h"}]}},
     "motion.initial_speed", "orbital velocity"),
    ({"motion": {"kind": "legs", "legs": [{"duration": "1 h", "speed": "1e5 m/s"}]}},
     "motion.legs[0].speed", "orbital velocity"),
    ({"start": {"altitude": "200 km"}}, "start.altitude", "Karman"),
    ({"start": {"altitude": "-20 km"}}, "start.altitude", "ocean"),
    ({"motion": {"kind": "legs", "legs": [{"duration": "1 h", "climb_rate": "100 m/s"}]}},
     "motion.legs[0].climb_rate", "end of the leg"),
    ({"motion": {"kind": "legs", "legs": [{"duration": "1 s", "speed": "500 m/s"}]}},
     "motion.legs[0].speed", "10 g"),
    ({"motion": {"kind": "legs", "initial_speed": "250 m/s", "legs": [{"duration": "1 s", "turn": "90 deg"}]}},
     "motion.legs[0].turn", "lateral acceleration"),
    ({"earth": {"model": "sphere", "radius": "1 m"}}, "earth.radius", "within 10 %"),
    ({"earth": {"gravity": "1 m/s^2"}}, "earth.gravity", "within 10 %"),
    ({"model": {"earth": "sphere", "sphere_radius": "100 km"}}, "model.sphere_radius", "within 10 %"),
])
def test_physical_bounds(data, key, needle):
    with pytest.raises(ConfigError) as exc:
        load_scenario(data)
    assert exc.value.key == key and needle in str(exc.value)


def test_bounds_admit_ordinary_flights():
    """An airliner (250 m/s, a 90 deg turn in 5 min, climbing 10 km) and a hypersonic 3 km/s
    cruise at 30 km pass the bounds."""
    load_scenario({"start": {"altitude": "30 km"}, "motion": {"kind": "cruise", "speed": "3 km/s"}})
    load_scenario({"motion": {"kind": "legs", "initial_speed": "250 m/s", "legs": [
        {"duration": "5 min", "turn": "90 deg"}, {"duration": "20 min", "climb_rate": "8 m/s"}]}})


# -- staged output folders ------------------------------------------------------------------------
def test_staged_dir_commits_only_on_success(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a")
    (out / "mine.txt").write_text("user file")
    with pytest.raises(RuntimeError):
        with io.staged_dir(out) as stage:
            io.write_text(stage / "a.txt", "new a")
            io.write_text(stage / "sub" / "b.txt", "new b")
            raise RuntimeError("fails half-way")
    assert _tree(out) == {"a.txt": b"old a", "mine.txt": b"user file"}
    assert _no_staging_left(tmp_path)
    with io.staged_dir(out) as stage:
        io.write_text(stage / "a.txt", "new a")
        io.write_text(stage / "sub" / "b.txt", "new b")
        assert not (out / "sub").exists()  # nothing visible before the end
    assert _tree(out) == {"a.txt": b"new a", "mine.txt": b"user file", "sub/b.txt": b"new b"}
    assert _no_staging_left(tmp_path)
    # a new folder appears in one rename, with ordinary permissions
    fresh = tmp_path / "fresh"
    with io.staged_dir(fresh) as stage:
        io.write_text(stage / "x.txt", "x")
    assert _tree(fresh) == {"x.txt": b"x"}
    umask = os.umask(0)
    os.umask(umask)
    assert (fresh.stat().st_mode & 0o777) == (0o777 & ~umask)


def test_out_is_a_file_is_a_usage_error(tmp_path, capsys):
    cfg = _write(tmp_path, SHORT)
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = _cli(["run", str(cfg), "--out", str(f)], capsys)
    assert code == 2 and "expected a folder" in err and f.read_text() == "x"


def test_unwritable_out_is_a_usage_error(tmp_path, capsys):
    if os.geteuid() == 0:
        pytest.skip("root can write anywhere")
    cfg = _write(tmp_path, SHORT)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code, _, err = _cli(["run", str(cfg), "--out", str(locked / "res")], capsys)
    finally:
        locked.chmod(0o700)
    assert code == 2 and "Permission denied" in err and "Traceback" not in err


def test_csv_streams_in_blocks_and_reads_back(tmp_path):
    n = io.CSV_BLOCK_ROWS * 2 + 7
    cols = {"t_s": np.arange(n, dtype=float), "x": np.linspace(-1, 1, n), "nan": np.full(n, np.nan)}
    io.write_csv(tmp_path / "a.csv", cols)
    lines = (tmp_path / "a.csv").read_text().splitlines()
    assert lines[0] == "t_s,x,nan" and len(lines) == n + 1
    data = np.genfromtxt(tmp_path / "a.csv", delimiter=",", skip_header=1)
    np.testing.assert_allclose(data[:, 0], cols["t_s"])
    np.testing.assert_allclose(data[:, 1], cols["x"], rtol=1e-9, atol=1e-12)
    assert np.isnan(data[:, 2]).all()


# -- the wrapper ------------------------------------------------------------------------------------
def test_internal_errors_are_one_line_exit_1(monkeypatch, capsys):
    def boom(*a, **k):
        raise TypeError("a bug")

    monkeypatch.setattr("inslab.config.load_default", boom)
    code, _, err = _cli(["demo", "--out", "x"], capsys)
    assert code == 1 and "internal error" in err and "TypeError: a bug" in err and "Traceback" not in err


def test_help_and_no_arguments_exit_0(capsys):
    code, out, _ = _cli([], capsys)
    assert code == 0 and "run" in out
    code, out, _ = _cli(["run", "--help"], capsys)
    assert code == 0 and "--out" in out


def test_hoist_common_options():
    h = cli.hoist_common_options
    assert h(["run", "a.toml", "--max-memory", "8GiB", "--out", "o"]) == ["--max-memory", "8GiB", "run", "a.toml", "--out", "o"]
    assert h(["run", "--max-steps=5"]) == ["--max-steps=5", "run"]
    assert h(["run", "--", "--max-steps", "5"]) == ["run", "--", "--max-steps", "5"]
    assert h(["run", "--max-memory"]) == ["--max-memory", "run"]


@pytest.mark.parametrize("text,value", [("16GiB", 16 * 2**30), ("500 MB", 5e8), ("2e9", 2e9), ("1.5kib", 1536)])
def test_parse_bytes(text, value):
    assert cli.parse_bytes(text) == value


@pytest.mark.parametrize("text", ["", "lots", "-1GB", "0", "1 parsec", "inf"])
def test_parse_bytes_rejects(text):
    with pytest.raises(ValueError):
        cli.parse_bytes(text)


# -- a fresh machine ------------------------------------------------------------------------------
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_readme_quick_start_is_two_venv_commands_and_ci_runs_the_second():
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = [b.split("```", 1)[0].strip() for b in quick.split("```sh\n")[1:]]
    assert len(blocks) == 2 and all("\n" not in b for b in blocks)
    demo, tests = blocks
    for cmd in blocks:
        assert cmd.startswith("python3 -m venv .venv && . .venv/bin/activate && pip install ")
    assert demo.endswith("inslab demo") and "pytest" in tests and "[test]" in tests
    ci = open(os.path.join(ROOT, ".ci", "run"), encoding="utf-8").read()
    assert "grep -m1 -E '^python3 -m venv .*pytest' README.md" in ci and "system packages" in ci


def _third_party_imports():
    """Top-level names of the modules src/inslab imports outside ``try: ... except ImportError``."""
    import ast

    names = set()
    for dirpath, _, files in os.walk(os.path.join(ROOT, "src", "inslab")):
        for f in files:
            if not f.endswith(".py"):
                continue
            tree = ast.parse(open(os.path.join(dirpath, f), encoding="utf-8").read())
            guarded = set()
            for node in ast.walk(tree):
                if isinstance(node, ast.Try) and any(
                        isinstance(h.type, ast.Name) and h.type.id in ("ImportError", "ModuleNotFoundError")
                        for h in node.handlers):
                    guarded.update(id(n) for b in node.body for n in ast.walk(b))
            for node in ast.walk(tree):
                if id(node) in guarded:
                    continue
                if isinstance(node, ast.Import):
                    names.update(a.name.split(".")[0] for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "inslab"}


def test_every_import_is_a_declared_dependency():
    """What a fresh `pip install .` provides: every module the package imports comes from a
    distribution named in pyproject.toml's dependencies (or from the standard library)."""
    import importlib.metadata as md
    import tomllib

    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as fh:
        project = tomllib.load(fh)["project"]

    def norm(req):
        return re.split(r"[<>=!~\[; ]", req, maxsplit=1)[0].lower().replace("_", "-")

    declared = {norm(r) for r in project["dependencies"]}
    dists = md.packages_distributions()
    missing = {}
    for mod in sorted(_third_party_imports()):
        provided_by = {d.lower().replace("_", "-") for d in dists.get(mod, [mod])}
        if not provided_by & declared:
            missing[mod] = sorted(provided_by)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
