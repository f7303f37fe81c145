"""The instructor's commands: ``inslab variants`` and ``inslab check`` (docs/instructor.md).

:func:`register` adds them to :data:`inslab.cli.app` (this module never imports ``inslab.cli``:
no import circle); the wrapper :func:`inslab.cli.run_cli` turns an
:class:`~inslab.instructor.InstructorError` (a ``ConfigError``) into one message and exit code 2.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from inslab.cli_common import _console, staged_output


def variants(students: int = typer.Option(..., "--students", "-n", help="number of students (1-500)"),
             seed: int = typer.Option(..., "--seed", help="seed of the drawing (the same seed, the same variants)"),
             out: Path = typer.Option(..., "--out", "-o", help="class folder to write"),
             ranges: Optional[Path] = typer.Option(None, "--ranges", help="instructor's TOML with a [ranges] table"),
             lang: Optional[str] = typer.Option(None, "--lang", help="language of every sheet: en or ru "
                                                                       "(default: the ranges' languages in turn)"),
             pdf: bool = typer.Option(True, "--pdf/--no-pdf", help="also print each sheet to PDF (Chromium)")):
    """Make one variant per student: scenario TOML, sheets (HTML EN/RU, PDF), answer key, tokens."""
    from inslab.instructor import InstructorError, sheets, store
    from inslab.instructor.variants import DEFAULT_RANGES, draw_class, load_ranges

    if lang is not None and lang not in ("en", "ru"):
        raise InstructorError(f"--lang {lang!r}: expected 'en' or 'ru'")
    with staged_output(out) as stage:  # --out an existing file: exit 2 before anything else is read
        r = load_ranges(ranges) if ranges is not None else dict(DEFAULT_RANGES)
        draw = draw_class(students, seed, r, lang)
        secret = store.read_secret(out) if out.is_dir() else None  # a class made again keeps its tokens
        done = sheets.build_class(stage, draw, seed=seed, ranges=r, secret=secret or store.new_secret(), pdf=pdf)
    con = _console()
    con.print(f"wrote {len(draw.variants)} variants to {out}/ (scenario.toml, sheet_en.html, sheet_ru.html"
              f"{', sheet.pdf' if pdf else ''} per student; key.json, tokens.csv, class.json)", markup=False, soft_wrap=True)
    con.print(("note: " if draw.shared else "") + draw.note, markup=False, soft_wrap=True)
    con.print(f"instructor token: {done['tokens']['instructor']} (students' tokens: {out / store.TOKENS_FILE})",
              markup=False, soft_wrap=True)


def check(answers: Path = typer.Argument(..., help="answers TOML: [answers] quantity = \"value unit\""),
          variant: Optional[str] = typer.Option(None, "--variant", "-v", help="student id (default: the file's "
                                                                              "'variant' key)"),
          klass: Path = typer.Option(Path("."), "--class", help="class folder (written by 'inslab variants')"),
          lang: str = typer.Option("en", "--lang", help="language of the verdicts: en or ru"),
          record: bool = typer.Option(True, "--record/--no-record", help="store the check in the class's SQLite file")):
    """Check a student's answers against the key: exit 0 all right, 1 some wrong, 2 a user mistake."""
    from rich.markup import escape

    from inslab.instructor import InstructorError
    from inslab.instructor.answers import QUANTITIES
    from inslab.instructor.checking import check_answers, load_answers
    from inslab.instructor.store import ClassFolder

    if lang not in ("en", "ru"):
        raise InstructorError(f"--lang {lang!r}: expected 'en' or 'ru'")
    file_variant, given = load_answers(answers)
    sid = variant or file_variant
    if sid is None:
        raise InstructorError(f"{answers}: which variant? give --variant (e.g. --variant s03) or variant = \"s03\" in the file")
    folder = ClassFolder(klass)
    v = folder.variant(sid)
    verdicts = check_answers(v, folder.key()[sid], given, lang)
    if record:
        folder.record(sid, verdicts, "cli")
    con = _console()
    for d in verdicts:
        title = QUANTITIES[d.quantity].title(lang)
        mark = ("[green]верно[/green]" if lang == "ru" else "[green]right[/green]") if d.ok else \
            ("[red]неверно[/red]" if lang == "ru" else "[red]wrong[/red]")
        con.print(f"{mark}  {d.quantity} ({escape(title)}) = {escape(d.answer)}" +
                  ("" if d.ok else f": {escape(d.reason)}"), soft_wrap=True)
    wrong = sum(1 for d in verdicts if not d.ok)
    con.print(f"{len(verdicts) - wrong} of {len(verdicts)} right" if lang == "en" else
              f"верно {len(verdicts) - wrong} из {len(verdicts)}", soft_wrap=True)
    return 1 if wrong else 0


def register(app: typer.Typer) -> None:
    """Add ``variants`` and ``check`` to the ``inslab`` app."""
    app.command("variants")(variants)
    app.command("check")(check)
