"""What the lab's API computes, as plain functions (no web framework here).

Every function takes the scenario as the TOML's structure (a dict; quantities as strings with
units), builds it with :func:`inslab.config.load_scenario` (so a bad value gets exactly the
message the CLI prints), sizes the run against :class:`~inslab.lab.limits.Limits` before
running it, and returns JSON-able dicts. :class:`LabError` carries the HTTP status and the
message of anything the user can fix.
"""
from __future__ import annotations

import json
import math
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from inslab.lab.core import (  # noqa: F401  (re-exported: the service's one namespace)
    LabError, _check_finite, _finite_or_none, _json_type, _jsonable, _per_si, _run_warnings, check_align_size,
    check_size, load, series)
from inslab.lab.limits import DEFAULT_LIMITS, Limits
from inslab.lab.scenario_io import (  # noqa: F401  (re-exported: the routes and tests use S.<name>)
    _q, default_raw, scenario_from_toml, scenario_to_raw, scenario_toml, to_toml)


# --------------------------------------------------------------------------------------------
# 802M limits along a run
# --------------------------------------------------------------------------------------------
#: quantity of a spec figure -> (derived series name, plot unit, plot id)
_FIGURE_SERIES = {
    "position": ("radial_m", "m", "position"),
    "speed": ("speed_err_mps", "m/s", "velocity"),
    "tilt": ("tilt_arcmin", "arcmin", "angles"),
    "heading": ("heading_arcmin", "arcmin", "angles"),
    "heading_drift": ("heading_change_arcmin", "arcmin", "angles"),
    "attitude": ("attitude_arcmin", "arcmin", "angles"),
}


def spec_lines(t, cols, spec=None) -> dict:
    """The accuracy figures of ``spec`` (default the built-in 802M) along one run.

    Returns ``{"name", "series": {name: [...]}, "figures": [...]}``: the derived quantities the
    figures limit (radial position error, ground-speed error, tilt, |heading error|, its change,
    attitude output) and the signed heading error ``heading_error_arcmin``, in plot units; and per figure its limit on the run's time grid (null
    outside the figure's window) and the largest ratio quantity/limit over the window (the
    figure is met when it is <= 1). The definitions are those of
    :mod:`inslab.studies.requirements`.
    """
    from inslab.studies import requirements as R

    spec = R.SPEC_802M if spec is None else spec
    t = np.asarray(t, dtype=float)
    derived = {}
    for q, (name, unit, _) in _FIGURE_SERIES.items():
        derived[name] = R.quantity_value(cols, q) * _per_si(unit)
    # the heading error H = d_chi + alpha_z itself (signed), for drawing it and the drift band about H(0)
    derived["heading_error_arcmin"] = R.components(cols, "heading")[0] * _per_si("arcmin")
    figures = []
    for f in spec.figures:
        name, unit, plot = _FIGURE_SERIES[f.quantity]
        w = f.window(t)
        limit = np.where(w, f.limit_at(t), np.nan) * _per_si(unit)
        figures.append({"key": f.key, "quantity": f.quantity, "series": name, "unit": unit, "plot": plot,
                        "title_en": f.title_en, "title_ru": f.title_ru, "mapping_en": f.mapping_en,
                        "mapping_ru": f.mapping_ru, "at_start": f.t_to == 0.0, "limit": series(limit),
                        "ratio": _finite_or_none(R.figure_ratio(f, t, cols))})
    return {"name": spec.name, "sigma": spec.sigma, "duration_s": spec.duration,
            "series": {k: series(v) for k, v in derived.items()}, "figures": figures,
            "notes_en": list(spec.notes_en), "notes_ru": list(spec.notes_ru)}


# --------------------------------------------------------------------------------------------
# the computations
# --------------------------------------------------------------------------------------------
def simulate(raw: Any, limits: Limits = DEFAULT_LIMITS, progress=None) -> dict:
    """``POST /api/simulate``: the direct simulation of a scenario.

    Returns
    -------
    dict
        ``columns`` (every column of the run, as in ``timeseries.csv``; units in the names),
        ``summary`` (:meth:`inslab.simulation.Result.summary`), ``warnings``, ``spec`` (the
        802M figures along the run, :func:`spec_lines`), ``steps`` and ``rows``.
    """
    from inslab.simulation import ERROR_COLUMNS, simulate as run

    sc = load(raw)
    steps, rows = check_size(sc, limits)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run(sc, progress=progress)
    _check_finite(res.t_s, res.columns, ERROR_COLUMNS)
    notes = list(getattr(res, "warnings", [])) + _run_warnings(caught)
    return {"columns": {n: series(v) for n, v in res.columns.items()}, "summary": res.summary(),
            "warnings": notes, "spec": spec_lines(res.t_s, res.columns),
            "steps": steps, "rows": rows, "duration_s": float(res.t_s[-1])}


def simulate_csv(raw: Any, limits: Limits = DEFAULT_LIMITS) -> str:
    """The run's ``timeseries.csv`` (the file ``inslab run`` writes) as text."""
    from inslab import io
    from inslab.simulation import simulate as run

    sc = load(raw)
    check_size(sc, limits)
    res = run(sc)
    with tempfile.TemporaryDirectory(prefix="inslab-lab-") as tmp:
        path = io.write_csv(Path(tmp) / "timeseries.csv", res.columns)
        return path.read_text(encoding="utf-8")


def compare(raw: Any, limits: Limits = DEFAULT_LIMITS, kind: str = "auto") -> dict:
    """``POST /api/compare``: direct vs linear error equations vs closed form
    (:func:`inslab.errormodel.comparison.compare`).

    Returns ``columns`` (``t_s`` and ``<quantity>.direct|linear|closed``), ``closed_kind``
    (null when no closed form applies), ``metrics`` (max|method - direct| / max|direct|),
    ``info`` and ``warnings``.
    """
    from inslab.errormodel.comparison import QUANTITIES, compare as run, unit_of

    compare_kind(kind)
    sc = load(raw)
    check_size(sc, limits)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            cmp = run(sc, kind=kind)
        except ValueError as exc:  # a closed form asked for where it does not apply
            raise LabError(f"compare: {exc}") from None
    _check_finite(cmp.columns["t_s"], cmp.columns, [f"{q}.direct" for q in QUANTITIES])
    notes = _run_warnings(caught)
    if cmp.closed_kind is None:
        notes.append("no closed form applies to this scenario (the closed forms are for a parked INS); "
                     "direct and linear only")
    metrics = {q: {m: _finite_or_none(v) for m, v in row.items()} for q, row in cmp.metrics().items()}
    return {"columns": {n: series(v) for n, v in cmp.columns.items()}, "closed_kind": cmp.closed_kind,
            "metrics": metrics, "units": {q: unit_of(q) for q in QUANTITIES},
            "info": json.loads(json.dumps(cmp.info, default=_jsonable)), "warnings": notes}


def compare_kind(kind: str) -> str:
    """``kind`` if it is a closed-form kind of :func:`compare` (or "auto"), else LabError (422)."""
    from inslab.errormodel.closed_forms import KINDS

    if kind not in ("auto", *KINDS):
        raise LabError(f"kind = {json.dumps(kind)}: expected one of " + ", ".join(f'"{k}"' for k in ("auto", *KINDS)),
                       key="kind")
    return kind


def sigmas(raw_errors: Any):
    """1-sigma factors from an ``[errors]``-shaped dict, read like a sigma file
    (:func:`inslab.config.load_sigmas`)."""
    if not isinstance(raw_errors, dict):
        raise LabError(f"sigmas: expected a JSON object with [errors] keys (e.g. {{\"gyro_drift\": "
                       f"[\"0.01 deg/h\", \"0.01 deg/h\", \"0 deg/h\"]}}), got {_json_type(raw_errors)}")
    return load({"errors": raw_errors}, "sigmas").errors


def montecarlo(raw: Any, raw_sigmas: Any, members: int, seed: int | None,
               limits: Limits = DEFAULT_LIMITS, progress=None) -> dict:
    """``POST /api/montecarlo``: a Monte Carlo set (:func:`inslab.batch.monte_carlo`).

    Returns ``t_s``, ``stats`` (per error column: ``mean``, ``std``, ``two_sigma``),
    ``final`` (per error column, every member's final value), ``members``, ``seed``,
    ``warnings``.
    """
    from inslab.batch import monte_carlo as run
    from inslab.simulation import ERROR_COLUMNS

    if not 1 <= members <= limits.max_members:
        raise LabError(f"members = {members}: expected 1 to {limits.max_members} (the lab's bound)", key="members")
    sc = load(raw)
    sig = sigmas(raw_sigmas)
    if not sig.nonzero():
        raise LabError("sigmas: every sigma is zero; give at least one 1-sigma value", key="sigmas")
    check_size(sc, limits, members)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        b = run(sc, sig, members, seed, progress=progress)
    _check_finite(b.t_s, {n: b.columns[n] for n in ERROR_COLUMNS}, ERROR_COLUMNS)
    st = b.stats()
    return {"t_s": series(b.t_s), "members": members, "seed": seed,
            "stats": {n: {k: series(st[n][k]) for k in ("mean", "std", "two_sigma")} for n in ERROR_COLUMNS},
            "final": {n: series(b.columns[n][:, -1]) for n in ERROR_COLUMNS},
            "warnings": _run_warnings(caught)}


def _with_mode(raw: Any, mode: str | None) -> Any:
    """The scenario with ``mode`` as its ``[alignment] mode`` (what ``inslab align --mode`` does;
    the same refusals, naming the request's ``mode``)."""
    if mode is None or not isinstance(raw, dict):
        return raw
    from inslab.alignment import MODES

    if mode not in MODES:
        import difflib

        near = difflib.get_close_matches(mode, list(MODES), n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise LabError(f"mode {mode!r}: unknown alignment mode{hint} (expected one of {', '.join(MODES)})",
                       key="mode")
    table = raw.get("alignment")
    if table is None:
        table = {}
    if not isinstance(table, dict):
        return raw  # the config's own message for a wrong type
    current = table.get("mode", "normal_15")
    if table.get("stages") and mode != current:
        raise LabError(f"mode {mode!r}: the [alignment] table overrides stages of mode {current!r}; "
                       "remove mode or the stage overrides", key="mode")
    out = dict(raw)
    out["alignment"] = {**table, "mode": mode}
    return out


def align(raw: Any, limits: Limits = DEFAULT_LIMITS, mode: str | None = None) -> dict:
    """``POST /api/align``: the scenario's ``[alignment]`` (:func:`inslab.alignment.run.align`,
    what ``inslab align`` runs); ``mode`` overrides its mode like ``inslab align --mode``.

    Returns
    -------
    dict
        ``columns`` (the columns of ``alignment.csv``: t_s, stage, the platform angles
        alpha_x/y/z [arcmin], the loop states and signals; units in the names), ``final`` (the
        three angles at the end and the heading error [arcmin]), ``summary``
        (:meth:`~inslab.alignment.run.AlignmentResult.summary`), ``warnings``, ``mode``
        (name and titles), ``steps`` and ``rows``; with ``[noise]``, ``band``: per angle column
        and the heading [arcmin] the noise-free alignment's values (``mean``), the alignment
        covariance's 2 sigma with the noise (``two_sigma``) and ``lo``/``hi`` = mean -+ 2 sigma
        (:func:`inslab.alignment.covariance.alignment_covariance`); else None.
    """
    from inslab.alignment.run import align as run

    sc = load(_with_mode(raw, mode))
    if sc.alignment is None:
        raise LabError('no [alignment] table; add one (e.g. "alignment": {"mode": "normal_15"}) or give mode',
                       key="alignment")
    steps, rows = check_align_size(sc, limits)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = run(sc)
        except ValueError as exc:  # what `inslab align` reports as a usage error
            raise LabError(str(exc)) from None
    _check_finite(res.columns["t_s"], res.columns, ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"))
    summary = json.loads(json.dumps(res.summary(), default=_jsonable))
    band = _align_band(sc, run) if sc.noise.enabled else None
    return {"band": band, "columns": {n: series(v) for n, v in res.columns.items()},
            "final": {k: float(v) for k, v in res.final.items()}, "summary": summary,
            "warnings": _run_warnings(caught),
            "mode": {"name": res.mode.name, "title_en": res.mode.title_en, "title_ru": res.mode.title_ru,
                     "duration_s": float(res.mode.duration)},
            "steps": steps, "rows": rows}


def _align_band(sc, run) -> dict:
    """The +-2 sigma band of the alignment with the noise (see :func:`align`)."""
    from inslab.alignment.covariance import alignment_covariance
    from inslab.scenario import NoiseSettings

    quiet = run(sc.replace(noise=NoiseSettings()))
    cov = alignment_covariance(sc)
    track_input = sc.errors.track_input * (180.0 * 60.0 / math.pi)
    means = {c: np.asarray(quiet.columns[c]) for c in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")}
    means["heading_arcmin"] = means["alpha_z_arcmin"] + track_input
    out = {}
    for c, mean in means.items():
        s2 = cov.two_sigma(c)
        out[c] = {"mean": series(mean), "lo": series(mean - s2), "hi": series(mean + s2), "two_sigma": series(s2)}
    return out


# --------------------------------------------------------------------------------------------
# covariance analysis
# --------------------------------------------------------------------------------------------
#: the page's display unit of each ``[noise]`` key (:data:`inslab.config.NOISE_KEYS`)
NOISE_UNITS = {"gyro_arw": "deg/h**0.5", "gyro_bias_instability": "deg/h", "gyro_correlation_time": "s",
               "gyro_rrw": "deg/h**1.5", "accel_vrw": "ug/Hz**0.5", "accel_bias_instability": "ug",
               "accel_correlation_time": "s"}


def noise_meta() -> list[dict]:
    """The ``[noise]`` keys for the page: key, number of axes, display unit, the default of each
    axis written in that unit (:class:`inslab.scenario.NoiseSettings`)."""
    from inslab.config import NOISE_KEYS
    from inslab.scenario import NoiseSettings

    dflt = NoiseSettings()
    out = []
    for key, (size, kind, _si, _ex) in NOISE_KEYS.items():
        unit = NOISE_UNITS[key]
        values = getattr(dflt, key)
        out.append({"key": key, "size": size, "kind": kind, "unit": unit,
                    "default": [_q(v, unit) if kind == "time" else f"0 {unit}" for v in values]})
    return out


def covariance_sigmas(raw: Any):
    """The 1-sigma constants of a covariance request, read like ``inslab covariance
    --sigma-file`` (:func:`inslab.config.load_sigmas`): either the sigma file's structure
    (``{"errors": {...}}``, no other table) or its ``[errors]`` table itself (as
    ``/api/montecarlo`` takes it); ``None``: no random constants."""
    if raw is None:
        return None
    if isinstance(raw, dict) and "errors" in raw:
        from inslab.config import SIGMA_TABLES

        extra = [k for k in raw if k not in SIGMA_TABLES]
        if extra:  # the message of load_sigmas (without a file's path)
            raise LabError(f"unknown table {extra[0]!r} in a sigma file: expected only an [errors] and an "
                           "[attitude] table", key=f"sigmas.{extra[0]}")
        raw = raw["errors"]
    return sigmas(raw)


def covariance_size(scenario, limits: Limits) -> tuple[int, int, int]:
    """(integration steps, output rows, covariance samples) of a covariance request; refuses
    (LabError 422) one above the bounds. The reference trajectory of a moving scenario is a
    direct run (bounded like ``/api/simulate``) sampled every h/stride of
    :func:`inslab.errormodel.covariance.covariance_grid`; each sample holds F and B (about
    4 kB), hence ``limits.max_covariance_samples``. A parked scenario has no reference
    (matrix exponentials on the output grid)."""
    from inslab.errormodel.covariance import covariance_grid
    from inslab.errormodel.linear import _is_parked
    from inslab.motion import plan_motion

    steps, rows = check_size(scenario, limits)
    if _is_parked(plan_motion(scenario)):
        return steps, rows, 0
    h, stride = covariance_grid(scenario)
    samples = int(round(steps * scenario.run.step / (h / stride))) + 1
    if samples > limits.max_covariance_samples:
        raise LabError(f"covariance too large: {samples:,} reference samples (one every {h / stride:g} s over "
                       f"{steps * scenario.run.step:g} s: the propagation step follows run.output_interval = "
                       f"{scenario.run.output_interval:g} s, at most 10 s and a tenth of the shortest correlation "
                       f"time); the lab propagates at most {limits.max_covariance_samples:,}: lengthen "
                       f"run.output_interval, a correlation time, or shorten run.duration")
    return steps, rows, samples


def warm_covariance_kernel() -> None:
    """Load (or compile) :func:`inslab.errormodel.covariance.propagate_moving` for the argument
    types :func:`inslab.covariance` gives it, on a 3-sample dummy problem (a first moving
    covariance otherwise waits for it)."""
    from inslab.errormodel.covariance import propagate_moving

    n, ne = 3, 1
    F3 = np.zeros((n, 8, 8))
    B3 = np.zeros((n, 8, ne))
    one = np.ones(1, dtype=np.int64)
    propagate_moving(F3, F3, B3, B3, 1.0, 1, np.zeros((8, ne)), 8 * one, 0 * one, 3 * one,
                     np.zeros((1, 3), dtype=np.int64), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 8, 8)), 1,
                     np.empty((n, 8, ne)), np.empty((n, 1, 8, 8)))


def covariance(raw: Any, raw_sigmas: Any = None, limits: Limits = DEFAULT_LIMITS) -> dict:
    """``POST /api/covariance``: the covariance analysis of the linear error model
    (:func:`inslab.covariance`, what ``inslab covariance`` runs) of a scenario with its
    ``[noise]`` table and the 1-sigma random constants ``raw_sigmas``.

    Returns
    -------
    dict
        ``columns`` (``covariance.csv``: ``t_s``, ``<column>.std``, ``<column>.two_sigma``,
        the columns' own units), ``budget`` (``{column: {source: share}}``, each source's
        share 0..1 of the column's variance; the shares of a column add up to 1 where it is
        not zero: ``budget.csv``), ``sources``, ``method`` ("expm" parked, "rk4" moving),
        ``units``, ``warnings``, ``steps``, ``rows``, ``samples``.
    """
    from inslab import covariance as run
    from inslab.errormodel.comparison import unit_of
    from inslab.errormodel.covariance import COLUMNS, covariance_grid

    sc = load(raw)
    sig = covariance_sigmas(raw_sigmas)
    if (sig is None or not sig.nonzero()) and not sc.noise.enabled:
        # what `inslab covariance` says (naming the request's fields instead of the files)
        raise LabError("nothing random: the scenario has no [noise] table and no sigmas value is non-zero; "
                       "give one of them", key="sigmas")
    steps, rows, samples = covariance_size(sc, limits)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = run(sc, sig)
        except (ValueError, NotImplementedError) as exc:  # a capability the error model does not have
            raise LabError(f"covariance: {exc}") from None
    cols = res.columns()
    if res.method == "rk4":
        h, _ = covariance_grid(sc)
        hint = (f"the RK4 propagation (step {h:g} s) is unstable: a correlation time (noise.*_correlation_time) "
                f"shorter than about {h / 2:g} s, or values too large for the linear error model")
    else:
        hint = "the values are too large for the linear error model"
    _check_finite(res.t_s, cols, [f"{c}.std" for c in COLUMNS], hint)
    budget = {c: {s: series(res.share(s, c)) for s in res.sources} for c in COLUMNS}
    units = {c: unit_of(c) for c in COLUMNS}
    return {"columns": {n: series(v) for n, v in cols.items()}, "budget": budget, "sources": res.sources,
            "method": res.method, "units": units, "warnings": _run_warnings(caught),
            "steps": steps, "rows": rows, "samples": samples}
