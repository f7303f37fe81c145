"""The class folder: variants, answer key, access tokens and the SQLite file of the checks.

Layout (``inslab variants --out DIR``)::

    DIR/class.json            seed, ranges, the variants (no answers), the drawing's note
    DIR/key.json, key.csv     the answer key (instructor only)
    DIR/tokens.csv            who gets which token (instructor only)
    DIR/.secret               the class secret (32 random bytes, hex; mode 0600)
    DIR/class.sqlite          every check of an answer (written by `inslab check` and the lab)
    DIR/<student>/scenario.toml, sheet_en.html, sheet_ru.html, sheet.pdf

Tokens are HMAC-SHA256 of the class secret: the instructor's of ``"instructor"``, a student's of
``"student:<id>"``; :meth:`ClassFolder.role` compares in constant time
(:func:`hmac.compare_digest`).
"""
from __future__ import annotations

import csv
import hashlib
import hmac
import io
import json
import os
import secrets
import sqlite3
import time
from pathlib import Path

from inslab.instructor import InstructorError
from inslab.instructor.variants import Variant

SECRET_FILE, CLASS_FILE, KEY_FILE, TOKENS_FILE, DB_FILE = ".secret", "class.json", "key.json", "tokens.csv", "class.sqlite"
KEY_CSV = "key.csv"
INSTRUCTOR = "instructor"

_SCHEMA = """CREATE TABLE IF NOT EXISTS checks (
    id INTEGER PRIMARY KEY AUTOINCREMENT, at REAL NOT NULL, student TEXT NOT NULL, variant TEXT NOT NULL,
    source TEXT NOT NULL,
    quantity TEXT NOT NULL, answer TEXT NOT NULL, answer_si REAL, expected_si REAL NOT NULL,
    ok INTEGER NOT NULL, mistake TEXT, reason TEXT NOT NULL)"""


def new_secret() -> str:
    return secrets.token_hex(32)


def token_for(secret: str, who: str) -> str:
    """The token of ``who`` (``"instructor"`` or a student id) [32 hex digits]."""
    msg = INSTRUCTOR if who == INSTRUCTOR else f"student:{who}"
    return hmac.new(bytes.fromhex(secret), msg.encode(), hashlib.sha256).hexdigest()[:32]


def read_secret(folder: Path) -> str | None:
    p = Path(folder) / SECRET_FILE
    if not p.is_file():
        return None
    s = p.read_text(encoding="ascii").strip()
    try:
        bytes.fromhex(s)
    except ValueError:
        raise InstructorError(f"{p}: not a class secret (expected hex digits)") from None
    return s


def write_class(stage: Path, *, secret: str, meta: dict, variants: list, key: dict) -> dict:
    """Write the class files into ``stage``; returns {who: token}."""
    stage = Path(stage)
    p = stage / SECRET_FILE
    p.write_text(secret + "\n", encoding="ascii")
    os.chmod(p, 0o600)
    doc = dict(meta, variants=[v.to_dict() for v in variants])
    (stage / CLASS_FILE).write_text(json.dumps(doc, ensure_ascii=False, indent=1), encoding="utf-8")
    (stage / KEY_FILE).write_text(json.dumps(key, ensure_ascii=False, indent=1), encoding="utf-8")
    os.chmod(stage / KEY_FILE, 0o600)
    buf = io.StringIO()  # the same key for people: one row per student and quantity
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["student", "task", "quantity", "value", "unit", "tolerance_percent"])
    for sid, qs in key.items():
        w.writerows([sid, e["task"], q, f"{e['value']:.6g}", e["unit"], f"{100 * e['rel_tol']:g}"] for q, e in qs.items())
    k = stage / KEY_CSV
    k.write_text(buf.getvalue(), encoding="utf-8")
    os.chmod(k, 0o600)
    tokens = {INSTRUCTOR: token_for(secret, INSTRUCTOR)}
    tokens.update({v.student: token_for(secret, v.student) for v in variants})
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["who", "token"])
    w.writerows(tokens.items())
    t = stage / TOKENS_FILE
    t.write_text(buf.getvalue(), encoding="utf-8")
    os.chmod(t, 0o600)
    return tokens


def _identity(v: Variant) -> str:
    """What makes a variant (the language aside), as stored with each check."""
    return json.dumps(v.identity())


class ClassFolder:
    """An existing class folder (read on each use: a regenerated class is seen at once)."""

    def __init__(self, path):
        self.path = Path(path)
        if not (self.path / CLASS_FILE).is_file():
            raise InstructorError(f"{self.path}: not a class folder (no {CLASS_FILE}; make one with "
                                  f"'inslab variants --students N --seed S --out {self.path}')", status=404)
        self.secret = read_secret(self.path)
        if self.secret is None:
            raise InstructorError(f"{self.path}: the class secret {SECRET_FILE} is missing", status=404)
        self.meta = json.loads((self.path / CLASS_FILE).read_text(encoding="utf-8"))
        self.variants = {d["student"]: Variant.from_dict(d) for d in self.meta["variants"]}

    def key(self) -> dict:
        return json.loads((self.path / KEY_FILE).read_text(encoding="utf-8"))

    def variant(self, student: str) -> Variant:
        if student not in self.variants:
            raise InstructorError(f"variant {student!r}: no such student in {self.path} (expected one of "
                                  f"{', '.join(list(self.variants)[:5])}{', ...' if len(self.variants) > 5 else ''})",
                                  status=404)
        return self.variants[student]

    def role(self, token: str | None) -> tuple[str, str | None] | None:
        """("instructor", None), ("student", id) or None for a token; constant-time compare
        against every token of the class."""
        if not token:
            return None
        supplied = token.encode()
        found = None
        # compare with all of them so that the time does not tell which one came close
        for who in [INSTRUCTOR, *self.variants]:
            if hmac.compare_digest(supplied, token_for(self.secret, who).encode()) and found is None:
                found = who
        if found is None:
            return None
        return (INSTRUCTOR, None) if found == INSTRUCTOR else ("student", found)

    # -- the checks (SQLite) ---------------------------------------------------------------
    def _db(self) -> sqlite3.Connection:
        con = sqlite3.connect(self.path / DB_FILE, timeout=10.0)
        con.execute(_SCHEMA)
        return con

    def record(self, student: str, verdicts, source: str) -> None:
        """Store the verdicts of one check, with the student's variant as it is now (a class
        drawn again does not count checks of the old variants)."""
        now = time.time()
        ident = _identity(self.variant(student))
        con = self._db()
        try:
            with con:
                con.executemany(
                    "INSERT INTO checks (at, student, variant, source, quantity, answer, answer_si, expected_si, ok, "
                    "mistake, reason) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    [(now, student, ident, source, d.quantity, d.answer, d.answer_si, d.expected_si, int(d.ok),
                      d.mistake, d.reason) for d in verdicts])
        finally:
            con.close()

    def latest(self) -> dict:
        """{student: {quantity: (ok, answer, reason, at)}} of the latest check of each answer to
        the student's current variant."""
        con = self._db()
        try:
            rows = con.execute("SELECT student, variant, quantity, ok, answer, reason, at FROM checks "
                               "ORDER BY id").fetchall()
        finally:
            con.close()
        current = {sid: _identity(v) for sid, v in self.variants.items()}
        out: dict = {}
        for student, ident, quantity, ok, answer, reason, at in rows:
            if current.get(student) == ident:
                out.setdefault(student, {})[quantity] = (bool(ok), answer, reason, at)
        return out

    def overview(self) -> list[dict]:
        """One row per student: the variant and how many answers are checked and right."""
        latest = self.latest()
        rows = []
        for sid, v in self.variants.items():
            checks = latest.get(sid, {})
            rows.append({"student": sid, "factor": v.factor, "value": v.factor_text, "latitude_deg": v.latitude_deg,
                         "speed_mps": v.speed_mps, "figure": v.figure, "limit": v.limit_text, "lang": v.lang,
                         "checked": len(checks), "right": sum(1 for c in checks.values() if c[0]),
                         "results": {q: c[0] for q, c in checks.items()}})
        return rows

    def overview_csv(self) -> str:
        """The overview with one column per quantity (right / wrong / empty)."""
        from inslab.instructor.answers import QUANTITIES

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["student", "factor", "value", "latitude_deg", "speed_mps", "figure", "limit", "lang", "checked",
                    "right", *QUANTITIES])
        for r in self.overview():
            w.writerow([r["student"], r["factor"], r["value"], f"{r['latitude_deg']:g}", f"{r['speed_mps']:g}",
                        r["figure"], r["limit"], r["lang"], r["checked"], r["right"],
                        *[{True: "right", False: "wrong"}.get(r["results"].get(q), "") for q in QUANTITIES]])
        return buf.getvalue()
