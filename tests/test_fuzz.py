"""Property-based fuzzing (hypothesis) of scenario dicts, scenario files and CLI argument lists.

The properties (docs/robustness.md):

- a scenario dict either loads or raises :class:`ConfigError` (nothing else); one that loads
  either simulates to finite results (with warnings where due) or raises
  :class:`BudgetError` / :class:`NumericalError`, within the small limits set here;
- any bytes in a scenario file: a Scenario or a ConfigError;
- any argument list: exit 0, or exit 2/3 with an ``error:`` message; never a traceback, never
  exit 1 (an internal error), never a hang (every run is bounded by ``--max-steps``);
- numbers beyond double precision (``10**400``, ``1e400``, ``-10**400``, ``1e-400`` with the
  key's unit) in every quantity key of every table (the keys from the loader's own models):
  ``inslab run`` exits 2 with one message naming the key.

Examples and deadlines are bounded so that CI stays fast; INSLAB_FUZZ=N multiplies the
numbers of examples by N for a longer session.
"""
import contextlib
import io as _io
import os
import subprocess
import sys

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from inslab import cli  # noqa: E402
from inslab._exceptions import BudgetError, ConfigError, NumericalError  # noqa: E402
from inslab.config import load_scenario  # noqa: E402
from inslab.errors import FACTORS  # noqa: E402
from inslab.simulation import limits, simulate  # noqa: E402

from conftest import child_env

SCALE = max(1, int(os.environ.get("INSLAB_FUZZ", "1")))
#: the bounds every fuzzed run works within: at most 2e5 steps (well under a second)
FUZZ_MAX_STEPS = 2e5
FUZZ_MAX_MEMORY = 64 * 2**20


def _settings(n):
    return settings(max_examples=n * SCALE, deadline=None, derandomize=False,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])


# -- values ------------------------------------------------------------------------------------
UNITS = ["s", "min", "h", "ms", "m", "km", "ft", "m/s", "km/h", "kn", "deg", "rad", "arcmin", "arcsec",
         "deg/h", "rad/s", "ug", "mg", "g", "m/s^2", "ppm", "%", "Hz", "kg", "", "furlong", "°", "µg",
         "deg/s", "mrad", "nmi", "J", "1/s", "m**2"]
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 1e9, -1, 0.1, 1, 10, 100, 3600, 1e-9, 7.9e3, 91, 360]),
    st.integers(min_value=-10**30, max_value=10**30),
)


def _qty(x, unit):
    return f"{x} {unit}".strip()


QUANTITY = st.builds(_qty, NUMBERS, st.sampled_from(UNITS))
GARBAGE = st.one_of(
    st.text(max_size=12),                                       # unicode, empty, control characters
    st.sampled_from(["nan s", "inf m/s", "-inf deg", "1e999 h", "--1 s", "1 s s", "1/0 s", "(", "1 +",
                     "0x10 m", "1_000 m", "١ s", "1\u2212 m", "\u22121 m", "1e-400 s", "2**1000 m"]),
    st.booleans(), NUMBERS, st.none(),
)
LEAF = st.one_of(QUANTITY, QUANTITY, GARBAGE)
VALUE = st.recursive(LEAF, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                   st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                     max_leaves=8)

SECTIONS = {
    "run": {"duration": LEAF, "step": LEAF, "output_interval": LEAF,
            "integrator": st.sampled_from(["rectangle", "heun", "rk4", "RK4", "euler", 4, ""])},
    "earth": {"model": st.sampled_from(["WGS84", "PZ90", "Krasovsky", "sphere", "mars", 1]),
              "radius": LEAF, "gravity": st.one_of(LEAF, st.just("normal"))},
    "start": {"latitude": LEAF, "longitude": LEAF, "track": LEAF, "altitude": LEAF},
    "motion": {"kind": st.sampled_from(["parked", "cruise", "route", "legs", "orbit", None]),
               "speed": LEAF, "initial_speed": LEAF,
               "to": st.one_of(st.fixed_dictionaries({"latitude": LEAF, "longitude": LEAF}), VALUE),
               "legs": st.one_of(st.lists(st.fixed_dictionaries(
                   {"duration": LEAF}, optional={"speed": LEAF, "turn": LEAF, "climb_rate": LEAF}),
                   max_size=3), VALUE)},
    "errors": {key: st.one_of(LEAF, st.lists(LEAF, min_size=info.size, max_size=info.size),
                              st.lists(LEAF, max_size=4))
               for key, info in FACTORS.items()},
    "model": {"earth": st.sampled_from(["same", "sphere", "flat", True]), "sphere_radius": LEAF,
              "coriolis": st.sampled_from([True, False, "transport_only", "none", 0]),
              "gravity_projection": st.sampled_from([True, False, "yes"]),
              "inverse_radii": st.sampled_from(["exact", "first_order", "second"])},
}


@st.composite
def scenario_dicts(draw):
    """A dict shaped like a scenario: known sections and keys with values from anywhere
    (quantities in every unit, wrong types, NaN/inf, huge and tiny numbers, unicode,
    nested garbage), now and then an unknown section or key."""
    out = {}
    for name in draw(st.lists(st.sampled_from(list(SECTIONS)), unique=True, max_size=len(SECTIONS))):
        keys = SECTIONS[name]
        chosen = draw(st.lists(st.sampled_from(list(keys)), unique=True, max_size=4))
        out[name] = {k: draw(keys[k]) for k in chosen}
        if draw(st.integers(0, 9)) == 0:
            out[name][draw(st.text(min_size=1, max_size=6))] = draw(LEAF)
        if draw(st.integers(0, 19)) == 0:
            out[name] = draw(VALUE)  # a section that is not a table
    if draw(st.integers(0, 14)) == 0:
        out[draw(st.text(min_size=1, max_size=6))] = draw(VALUE)
    return out


#: a short grid, so that most loadable scenarios actually run
SMALL_RUN = {"duration": "10 min", "step": "1 s", "output_interval": "60 s"}


@st.composite
def runnable_dicts(draw):
    """Scenario dicts that often load: a small grid, plausible motions, any errors."""
    d = {"run": dict(SMALL_RUN)}
    kind = draw(st.sampled_from(["parked", "cruise", "route", "legs"]))
    speeds = st.sampled_from(["250 m/s", "0.1 m/s", "7.8 km/s", "3 km/s", "1e7 m/s", "900 km/h"])
    speed = draw(st.one_of(speeds, speeds, speeds, QUANTITY))
    if kind == "cruise":
        d["motion"] = {"kind": kind, "speed": speed}
    elif kind == "route":
        d["motion"] = {"kind": kind, "speed": speed,
                       "to": {"latitude": draw(st.sampled_from(["55 deg", "-10 deg", "89.9 deg"])),
                              "longitude": draw(st.sampled_from(["82 deg", "0 deg", "-170 deg"]))}}
    elif kind == "legs":
        legs = draw(st.lists(st.fixed_dictionaries(
            {"duration": st.sampled_from(["1 min", "5 min", "1 s", "10 min"])},
            optional={"speed": st.one_of(st.just(speed), QUANTITY), "turn": st.one_of(st.just("90 deg"), QUANTITY),
                      "climb_rate": st.one_of(st.just("5 m/s"), QUANTITY)}), min_size=1, max_size=3))
        d["motion"] = {"kind": kind, "legs": legs, "initial_speed": speed}
    angles = st.sampled_from(["90 deg", "-90 deg", "0 deg", "45 deg", "179.999 deg", "-1e-12 rad", "1 rad"])
    start = {k: draw(st.one_of(angles, angles, angles, QUANTITY))
             for k in draw(st.lists(st.sampled_from(["latitude", "longitude", "track"]), unique=True, max_size=3))}
    if draw(st.booleans()):
        start["altitude"] = draw(st.one_of(st.sampled_from(["10 km", "-5 km", "0 m", "99 km"]), QUANTITY))
    if start:
        d["start"] = start
    errs = {}
    for key in draw(st.lists(st.sampled_from(list(FACTORS)), unique=True, max_size=5)):
        info = FACTORS[key]
        unit = {"angle": "arcmin", "angle_or_length": "m", "angular_rate": "deg/h", "acceleration": "ug",
                "speed": "m/s", "ratio": "ppm"}.get(info.dimension, "")
        mags = st.sampled_from([0, 1, 100, -5, 1e4, 1e6, 3000, 1e-3])
        vals = [f"{draw(mags)} {unit}".strip() for _ in range(info.size)]
        errs[key] = vals[0] if info.size == 1 else vals
    if errs:
        d["errors"] = errs
    if draw(st.booleans()):
        d["run"]["integrator"] = draw(st.sampled_from(["rectangle", "heun", "rk4"]))
    if draw(st.integers(0, 4)) == 0:
        d["earth"] = {"model": "sphere", "gravity": "9.81 m/s^2"}
    return d


def _check_run(data):
    try:
        sc = load_scenario(data)
    except ConfigError as exc:
        assert str(exc)  # one message
        return "config"
    with limits(max_steps=FUZZ_MAX_STEPS, max_memory=FUZZ_MAX_MEMORY):
        try:
            r = simulate(sc)
        except (BudgetError, NumericalError) as exc:
            assert str(exc)
            return type(exc).__name__
    for name, col in r.columns.items():
        assert np.isfinite(col).all(), name
    assert isinstance(r.warnings, list)
    return "ok"


OUTCOMES = {"load": {}, "run": {}}


@_settings(400)
@given(scenario_dicts())
def test_fuzz_scenario_dicts_load_or_config_error(data):
    """Any scenario-shaped dict: a Scenario or one ConfigError, nothing else."""
    try:
        load_scenario(data)
        kind = "ok"
    except ConfigError as exc:
        assert str(exc) and "Traceback" not in str(exc)
        kind = "config"
    OUTCOMES["load"][kind] = OUTCOMES["load"].get(kind, 0) + 1


@_settings(120)
@given(runnable_dicts())
def test_fuzz_scenarios_run_finite_or_fail_cleanly(data):
    """Scenarios that load run to finite results or fail with BudgetError/NumericalError."""
    kind = _check_run(data)
    OUTCOMES["run"][kind] = OUTCOMES["run"].get(kind, 0) + 1


@_settings(60)
@given(st.one_of(st.binary(max_size=200), st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")),
                 st.sampled_from([b"[run]\nstep = \"1 s\"\n", b"\xff\xfe[run]", b"[[run]]\n", b"run = 5\n",
                                  b"[run]\nstep = 1e999\n", b"[errors]\ntilt = [\"1 deg\"]\n"])))
def test_fuzz_scenario_files(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("f") / "sc.toml"
    path.write_bytes(content)
    try:
        load_scenario(path)
    except ConfigError as exc:
        assert str(path) in str(exc)


# -- the command line, in process --------------------------------------------------------------
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    (d / "ok.toml").write_text('[run]\nduration = "5 min"\nstep = "1 s"\noutput_interval = "60 s"\n'
                               '[errors]\naccel_bias = ["100 ug", "0 ug"]\n', encoding="utf-8")
    (d / "sig.toml").write_text('[errors]\naccel_bias = ["100 ug", "100 ug"]\n', encoding="utf-8")
    (d / "bad.toml").write_text("[run\n", encoding="utf-8")
    (d / "tilt.toml").write_text('[run]\nduration = "5 min"\nstep = "1 s"\noutput_interval = "60 s"\n'
                                 '[errors]\ntilt = ["30 deg", "30 deg"]\n', encoding="utf-8")
    (d / "dir").mkdir()
    (d / "afile").write_text("x")
    return d


def _cli_tokens(files):
    paths = [str(files / n) for n in ("ok.toml", "sig.toml", "bad.toml", "tilt.toml", "dir", "afile", "nope.toml")]
    options = ["--out", "-o", "--members", "--factor", "--values", "--seed", "--sigma-file", "--max-memory",
               "--max-steps", "--lang", "--quick", "--spec", "--bogus", "--help", "--", "-x", "--out="]
    values = ["0", "-5", "1", "3", "1e3", "nan", "inf", "-inf", "99999999999999999999999", "0.5", "ru", "en", "xx",
              "gyro_drift[1]", "gyro_drift", "gyro_drift[9]", "azimuth", "tilt[0]", "position[1]",
              "0 deg/h,0.01 deg/h", "1 m", "", ",", "nan deg/h", "1e999 deg/h", "802M", "☃", "\x00", "8GiB", "1kB",
              "10 km"]
    return st.one_of(st.sampled_from(paths), st.sampled_from(options), st.sampled_from(values),
                     st.text(max_size=6))


COMMANDS = ["run", "sweep", "montecarlo", "compare", "demo", "study", "nope", ""]


@st.composite
def argv_lists(draw, files):
    cmd = draw(st.sampled_from(COMMANDS))
    rest = draw(st.lists(_cli_tokens(files), max_size=8))
    argv = ([cmd] if cmd else []) + rest
    if cmd == "study":  # only names that are not studies (a real study takes minutes)
        argv.insert(1, draw(st.sampled_from(["nope", "factorz", "", "☃", "--quick"])))
    if draw(st.booleans()) and cmd in ("run", "sweep", "montecarlo", "compare"):
        argv.insert(1, str(files / "ok.toml"))
    # every run bounded: at most FUZZ_MAX_STEPS steps, outputs into a scratch folder
    return ["--max-steps", str(int(FUZZ_MAX_STEPS))] + argv + ["--out", str(files / "out")]


def run_in_process(argv):
    out, err = _io.StringIO(), _io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.run_cli(argv)
    return code, out.getvalue(), err.getvalue()


CLI_CODES = {}


@_settings(80)
@given(st.data())
def test_fuzz_cli_argument_lists(files, data):
    argv = data.draw(argv_lists(files))
    if "study" in argv and any(a in ("factors", "requirements", "sphere", "day", "coriolis", "gravity", "i21", "refined")
                               for a in argv):
        return
    code, out, err = run_in_process(argv)
    CLI_CODES[code] = CLI_CODES.get(code, 0) + 1
    assert code in (0, 2, 3), (argv, err)
    assert "Traceback" not in err and "Traceback" not in out
    if code:
        assert "error:" in err, (argv, err)


def test_fuzz_counts_are_reported(capsys):
    """Print what the fuzzers saw (run with -s to read it; docs/robustness.md)."""
    with capsys.disabled():
        print(f"\nfuzz outcomes: scenario dicts {OUTCOMES['load']}, runs {OUTCOMES['run']}, "
              f"CLI exit codes {CLI_CODES}")


# -- a few in real processes --------------------------------------------------------------------
@pytest.mark.parametrize("args", [
    ["run", "☃.toml"],
    ["montecarlo", "{ok}", "--members", "1e3", "--sigma-file", "{sig}"],
    ["sweep", "{ok}", "--factor", "gyro_drift[9]", "--values", "nan deg/h"],
    ["run", "{ok}", "--max-memory", "-1GB"],
    ["run", "{tilt}", "--out", "{dir}/o"],
])
def test_fuzz_cases_in_a_fresh_process(files, args):
    args = [a.format(ok=files / "ok.toml", sig=files / "sig.toml", tilt=files / "tilt.toml", dir=files / "dir")
            for a in args]
    env = child_env()
    p = subprocess.run([sys.executable, "-m", "inslab.cli", *args], capture_output=True, text=True,
                       env=env, timeout=300, cwd=files)
    assert p.returncode in (0, 2, 3), p.stderr
    assert "Traceback" not in p.stderr
    if p.returncode:
        assert p.stderr.startswith("error:")
    else:
        assert "warning: platform angles" in " ".join(p.stdout.split())


# -- numbers beyond double precision in every quantity key of every table ----------------------------
#: numbers that overflow, underflow or are huge integers, as a person may write them in a file
EXTREMES = ("10**400", "1e400", "-10**400", "1e-400")


def _nest(dotted: str, value):
    """``{"a": {"b": value}}`` for ``"a.b"`` (``motion.legs.x``: a one-leg list;
    ``alignment.stages.*.x``: the level stage of normal_15)."""
    parts = dotted.split(".")
    if parts[:2] == ["motion", "legs"]:
        leg = {"duration": "1 min"}
        leg[parts[2]] = value
        return {"motion": {"kind": "legs", "initial_speed": "100 m/s", "legs": [leg]}}
    if parts[:2] == ["alignment", "stages"]:
        return {"alignment": {"mode": "normal_15", "stages": {"level": {parts[3]: value}}}}
    out = node = {}
    for p in parts[:-1]:
        node[p] = {}
        node = node[p]
    node[parts[-1]] = value
    return out


#: what each key needs around it to be read at all (the motion kind, the sphere, ...)
CONTEXT = {"motion.speed": {"kind": "cruise"}, "motion.to": {"kind": "route", "speed": "250 m/s"},
           "motion.initial_speed": {"kind": "legs", "legs": [{"duration": "1 min"}]},
           "earth.radius": {"model": "sphere"}, "model.sphere_radius": {"earth": "sphere"}}


def _extreme_cases():
    from inslab.config import _FLIGHT_KEYS
    from inslab.config.noise_tables import FLOOR_TIME_KEYS
    from inslab.lab.schema import DIMENSION_UNITS, quantity_keys

    cases = []
    for key, q in quantity_keys().items():
        unit = DIMENSION_UNITS[q.dimension]
        for number in EXTREMES:
            bad = f"{number} {unit}"
            good = f"1 {unit}"
            if q.size is None:
                value, named = bad, key
            else:
                value, named = [good] * (q.size - 1) + [bad], f"{key}[{q.size - 1}]"
            named = named.replace("motion.legs.", "motion.legs[0].")
            data = _nest(key, value)
            section, _, rest = key.partition(".")
            for prefix, extra in CONTEXT.items():
                if key.startswith(prefix):
                    for k, v in extra.items():
                        data[section].setdefault(k, v)
            if key.startswith("motion.to."):  # the point's other coordinate is required
                for k in ("latitude", "longitude"):
                    data["motion"]["to"].setdefault(k, "10 deg")
            if section == "noise" and rest.endswith("_psd"):  # a PSD says which side it is
                data["noise"]["psd_sided"] = "one"
            floor_of = {t: f for f, t in FLOOR_TIME_KEYS.items()}
            if section == "noise" and rest in floor_of:  # the time an Allan floor is read at
                floor = quantity_keys()[f"noise.{floor_of[rest]}"]
                data["noise"][floor_of[rest]] = f"1 {DIMENSION_UNITS[floor.dimension]}"
            if section == "motion" and rest in _FLIGHT_KEYS:
                data["motion"]["kind"] = "flight"
            cases.append(pytest.param(data, named.replace("*", "level"), id=f"{named}={number}"))
    return cases


def _toml(data, prefix=""):
    """A TOML text of nested tables whose leaves are strings, lists of strings and lists of
    tables (written here so the test does not depend on the lab's TOML writer)."""
    def value(v):
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return '"' + v + '"'
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("data, key", _extreme_cases())
def test_numbers_beyond_double_precision_are_a_user_mistake(tmp_path, data, key):
    """``inslab run`` on a file with 10**400, 1e400, -10**400 or 1e-400 (with the key's unit) in
    any quantity key of any table: exit 2, one message naming the key, no traceback (before:
    ``OverflowError: int too large to convert`` and exit 1 for the integers)."""
    path = tmp_path / "sc.toml"
    path.write_text(_toml(data), encoding="utf-8")
    code, out, err = run_in_process(["run", str(path), "--out", str(tmp_path / "out")])
    assert code == 2, (data, err)
    assert "Traceback" not in err and err.startswith("error:"), err
    assert key in err, (key, err)


def _noise_underflow_cases():
    """Every [noise] density and PSD key with a number that is a double as written but whose SI
    value is below the smallest one (5e-324 times a unit factor < 0.5 is 0.0)."""
    from inslab.config.noise_tables import DATASHEET_KEYS, NOISE_KEYS
    from inslab.lab.schema import DIMENSION_UNITS

    keys = {k: (kind, "") for k, (_n, kind, si, _e) in NOISE_KEYS.items() if si}  # the densities
    keys.update({k: (kind, "_psd") for k, (_n, kind, si, _e, _t) in DATASHEET_KEYS.items() if si})
    return [pytest.param(k, f"5e-324 {DIMENSION_UNITS[kind + suffix]}", id=k) for k, (kind, suffix) in keys.items()]


@pytest.mark.parametrize("key, value", _noise_underflow_cases())
def test_a_noise_figure_that_underflows_in_si_is_refused(key, value):
    """A [noise] figure such as "5e-324 ug**2/Hz" is a non-zero double as written, but 0.0 once in
    SI: refused naming the key, as "1e-320 ug" is in [errors] (before: silently read as 0)."""
    raw = {"noise": {key: value}}
    if key.endswith("_psd"):
        raw["noise"]["psd_sided"] = "one"
    with pytest.raises(ConfigError, match="too small for double precision") as exc:
        load_scenario(raw)
    assert f"noise.{key}" in str(exc.value)
    with pytest.raises(ConfigError, match="too small for double precision"):
        load_scenario({"errors": {"accel_bias": ["1e-320 ug", "0 ug"]}})


def test_every_quantity_key_is_fuzzed_with_extremes():
    """The cases above cover every quantity key the loader reads (from its own models)."""
    from inslab.lab.schema import loader_keys, quantity_keys

    covered = {k for k in quantity_keys()}
    wanted = {k for k, ann in loader_keys().items() if ann is __import__("typing").Any and k != "alignment.stages"}
    assert wanted <= covered, sorted(wanted - covered)


def test_huge_integers_in_a_ratio_and_the_issues_file(tmp_path):
    """The issue's case, ``errors.accel_scale = ["100 ppm", "10**400 %"]``, in a fresh process;
    and bare huge integers in a ratio (TOML integers have no size limit in Python's reader)."""
    path = tmp_path / "sc.toml"
    path.write_text('[errors]\naccel_scale = ["100 ppm", "10**400 %"]\n', encoding="utf-8")
    p = subprocess.run([sys.executable, "-m", "inslab.cli", "run", str(path), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, env=child_env(), timeout=300)
    assert p.returncode == 2 and "errors.accel_scale[1]" in p.stderr and "Traceback" not in p.stderr, p.stderr
    for number in ("1" + "0" * 400, "-1" + "0" * 400):
        path.write_text(f"[errors]\ncorrection_gain = [0, 0, {number}]\n", encoding="utf-8")
        code, out, err = run_in_process(["run", str(path), "--out", str(tmp_path / "o")])
        assert code == 2 and "errors.correction_gain[2]" in err, err


def test_a_tower_of_powers_does_not_hang_the_parser():
    """``9**9**9`` would build an integer of 370 million digits; read as floats it overflows at
    once (bounded: the whole load well under a second)."""
    import time

    t0 = time.monotonic()
    with pytest.raises(ConfigError, match="too large"):
        load_scenario({"run": {"duration": "9**9**9 s"}})
    assert time.monotonic() - t0 < 5.0
