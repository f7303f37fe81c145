"""The member-run commands of ``inslab``: ``sweep``, ``montecarlo`` and ``covariance``.

:func:`register` adds them to :data:`inslab.cli.app` (this module never imports
:mod:`inslab.cli`; what it shares with the other commands is in :mod:`inslab.cli_common`).
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from inslab.cli_common import (
    _CHUNK_HELP,
    _SCHEDULER_HELP,
    _TABLE_HELP,
    _WORKERS_HELP,
    UsageError,
    _console,
    _err_console,
    announce,
    member_executor,
    print_warnings,
    staged_output,
)


def _factor_values(scenario, factor: str, values: str):
    from inslab.batch import parse_factor
    from inslab.config import parse_factor_value

    try:
        key, index = parse_factor(factor)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    texts = [v.strip() for v in values.split(",") if v.strip()]
    if not texts:
        raise UsageError(f"--values {values!r}: expected a comma-separated list such as "
                         f'"0 deg/h,0.01 deg/h"')
    return key, index, texts, [parse_factor_value(v, key, index, scenario) for v in texts]


def _run_members_cli(scenario, source, out: Path, *, kind: str, title: str, description: str, labels, keep: int,
                     workers, scheduler, chunk, table: str):
    """Run members in-process (default), on a local cluster (--workers) or a scheduler
    (--scheduler); write members.csv|parquet, stats.csv and the plot; return the run."""
    import contextlib

    from inslab import io
    from inslab.batch import run_members, table_format
    from inslab.distributed import MemberProgress
    from inslab.plot import plot_batch

    if chunk is not None and chunk < 1:
        raise UsageError(f"--chunk {chunk}: expected a number of members >= 1")
    try:
        fmt = table_format(len(source), table)
    except ValueError:
        raise UsageError(f"--table {table!r}: expected auto, csv or parquet") from None
    from inslab.simulation import check_member_steps

    announce(check_member_steps(scenario, len(source)))
    console = _console()
    final_out = out
    with contextlib.ExitStack() as stack:
        out = stack.enter_context(staged_output(final_out))
        executor = stack.enter_context(member_executor(workers, scheduler, console))
        bar = MemberProgress(description, len(source), console=_err_console())
        try:
            run = run_members(scenario, source, executor=executor, chunk=chunk, table=out / "members", table_fmt=fmt,
                              keep=keep, labels=labels, progress=bar)
        finally:
            bar.close()
        io.write_csv(out / "stats.csv", run.stats_columns())
        plot_batch(run, out / "plots", kind=kind, title=title)
    print_warnings(run.warnings)
    console.print(f"{run.members} members in {run.seconds:.1f} s ({run.member_steps / run.seconds / 1e6:.1f} M "
                  f"member-steps/s, {len(run.tasks)} tasks of {run.chunk} members, {executor.description})")
    return run


def sweep(config: Path = typer.Argument(..., help="scenario TOML file"),
          factor: str = typer.Option(..., "--factor", help="factor to vary, KEY or KEY[INDEX], e.g. gyro_drift[1]"),
          values: str = typer.Option(..., "--values", help='comma-separated values with units, e.g. "0 deg/h,0.01 deg/h"'),
          out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder"),
          workers: Optional[int] = typer.Option(None, "--workers", help=_WORKERS_HELP),
          scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP),
          chunk: Optional[int] = typer.Option(None, "--chunk", help=_CHUNK_HELP),
          table: str = typer.Option("auto", "--table", help=_TABLE_HELP)):
    """Run one member per value of a factor on the same truth; write members.csv, stats.csv, plots/family.png."""
    from inslab.batch import sweep_members
    from inslab.config import load_scenario

    scenario = load_scenario(config)
    key, index, texts, vals = _factor_values(scenario, factor, values)
    source = sweep_members(scenario, key, index, vals)
    run = _run_members_cli(scenario, source, out, kind="family", title=f"sweep of {factor}",
                           description=f"sweeping {factor}", labels=[f"{factor} = {t}" for t in texts],
                           keep=min(len(texts), 200), workers=workers, scheduler=scheduler, chunk=chunk, table=table)
    _batch_table(run, f"sweep of {factor}")
    _console().print(f"wrote {out}/ ({run.table_path.name}, stats.csv, plots/family.png)")


def montecarlo(config: Path = typer.Argument(..., help="scenario TOML file"),
               members: int = typer.Option(1000, "--members", min=1, help="number of members"),
               sigma_file: Path = typer.Option(..., "--sigma-file", help="TOML with an [errors] table of 1-sigma values"),
               seed: Optional[int] = typer.Option(None, "--seed", min=0, help="seed of the random generator (default: fresh, printed)"),
               out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder"),
               workers: Optional[int] = typer.Option(None, "--workers", help=_WORKERS_HELP),
               scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP),
               chunk: Optional[int] = typer.Option(None, "--chunk", help=_CHUNK_HELP),
               table: str = typer.Option("auto", "--table", help=_TABLE_HELP)):
    """Monte Carlo set of random constant errors N(0, sigma^2) and, with a [noise] table, sensor noise; writes members.csv, stats.csv, plots/envelope.png.

    Member i draws its constants from SeedSequence(seed, spawn_key=(i,)) and its noise stream's
    key from SeedSequence(seed, spawn_key=(i, 0x6E6F6973)): the results do not depend on
    where or in which chunks the members ran.
    """
    from inslab.batch import monte_carlo_members
    from inslab.config import load_scenario, load_sigmas

    scenario = load_scenario(config)
    sigmas = load_sigmas(sigma_file)
    if not sigmas.nonzero() and not scenario.noise.enabled:
        raise UsageError(f"--sigma-file {sigma_file}: every sigma is zero (and {config.name} has no [noise]); "
                         "give at least one 1-sigma value")
    source = monte_carlo_members(scenario, sigmas, members, seed)
    run = _run_members_cli(scenario, source, out, kind="envelope",
                           title=f"Monte Carlo: {members} members, seed {source.seed}",
                           description=f"Monte Carlo, {members} members", labels=None,
                           keep=members if getattr(scenario, "aiding", None) is not None else 20,
                           workers=workers, scheduler=scheduler, chunk=chunk, table=table)
    _batch_table(run, f"Monte Carlo, {members} members (2σ at the end and its maximum over time)")
    if getattr(scenario, "aiding", None) is not None:  # [aiding]: the filter's consistency over the members
        from inslab.aiding.montecarlo import montecarlo_outputs

        _console().print(montecarlo_outputs(scenario, run, out)[1])
    if seed is None:
        _console().print(f"seed {source.seed} (pass --seed {source.seed} to repeat this run)")
    _console().print(f"wrote {out}/ ({run.table_path.name}, stats.csv, plots/envelope.png)")


def covariance(config: Path = typer.Argument(..., help="scenario TOML file (its [noise] table gives the sensor noise)"),
               sigma_file: Optional[Path] = typer.Option(None, "--sigma-file", help="TOML with an [errors] table of 1-sigma values"),
               out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder")):
    """Covariance analysis: 2σ of every error column and each source's share; writes covariance.csv, budget.csv, plots/
    (with [alignment] also alignment_covariance.csv, summary.json and plots/alignment_envelopes.png: the alignment,
    then navigation from its end)."""
    import numpy as np
    from rich.table import Table

    from inslab import io
    from inslab.config import load_scenario, load_sigmas
    from inslab.errormodel.covariance import COLUMNS
    from inslab.errormodel.covariance import covariance as run_covariance

    scenario = load_scenario(config)
    sigmas = load_sigmas(sigma_file) if sigma_file is not None else None
    if (sigmas is None or not sigmas.nonzero()) and not scenario.noise.enabled:
        raise UsageError(f"nothing random: {config.name} has no [noise] table and no --sigma-file sigma is "
                         "non-zero; give one of them")
    t0 = time.perf_counter()
    try:
        res = run_covariance(scenario, sigmas)
    except ValueError as exc:
        raise UsageError(f"{config}: {exc}") from None
    elapsed = time.perf_counter() - t0
    res.write(out)
    written = "covariance.csv, budget.csv, plots/envelopes.png, plots/budget.png"
    al = res.alignment
    if al is not None:
        io.write_json(out / "summary.json", {
            "alignment": al.summary(),
            "navigation": {"method": res.method, "duration_s": float(res.t_s[-1]),
                           "two_sigma_final": {c: float(res.two_sigma(c)[-1]) for c in COLUMNS}}})
        written += ", alignment_covariance.csv, summary.json, plots/alignment_envelopes.png"
        shares = sorted(al.heading_shares().items(), key=lambda kv: -kv[1])
        top = ", ".join(f"{k} {v:.0%}" for k, v in shares[:3]) or "—"
        _console().print(f"alignment {al.mode.name}: parking heading 2σ {al.heading_two_sigma_arcmin:.4g} arcmin "
                         f"at the end ({al.mode.duration:g} s; largest sources: {top})")
    table = Table(title=f"covariance analysis ({res.method}, {elapsed * 1e3:.0f} ms): 2σ and the largest source at the end")
    table.add_column("quantity")
    table.add_column("2σ (final)", justify="right")
    table.add_column("max 2σ", justify="right")
    table.add_column("largest source (final share)")
    for c in COLUMNS:
        s2 = res.two_sigma(c)
        shares = {src: float(res.share(src, c)[-1]) for src in res.sources}
        top = max(shares, key=shares.get) if shares else "—"
        table.add_row(c, f"{s2[-1]:.5g}", f"{np.max(s2):.5g}", f"{top} ({shares.get(top, 0.0):.0%})" if shares else "—")
    _console().print(table)
    _console().print(f"wrote {out}/ ({written})")


def _batch_table(batch, title):
    import numpy as np
    from rich.table import Table

    from inslab.simulation import ERROR_COLUMNS

    st = batch.stats()
    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("mean (final)", justify="right")
    table.add_column("2σ (final)", justify="right")
    table.add_column("max 2σ", justify="right")
    table.add_column("95.45 % |.| (final)", justify="right")
    for name in ERROR_COLUMNS:
        s = st[name]
        table.add_row(name, f"{s['mean'][-1] + 0.0:+.5g}", f"{s['two_sigma'][-1]:.5g}", f"{np.max(s['two_sigma']):.5g}",
                      f"{s['q9545'][-1]:.5g}")
    _console().print(table)



def register(app: typer.Typer) -> None:
    """Add ``sweep``, ``montecarlo`` and ``covariance`` to the ``inslab`` app."""
    app.command("sweep")(sweep)
    app.command("montecarlo")(montecarlo)
    app.command("covariance")(covariance)
