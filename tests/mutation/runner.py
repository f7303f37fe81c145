"""Mutation testing of inslab: plant one plausible bug at a time in a COPY of the source tree
and run the tests that are meant to catch it.

    python tests/mutation/runner.py                 # every mutant (docs/testing.md lists them)
    python tests/mutation/runner.py --fast          # the CI subset (no numba recompilation)
    python tests/mutation/runner.py --only turn_sign_motion,report_km_unit
    python tests/mutation/runner.py --check         # which anchors are found, nothing run
    python tests/mutation/runner.py --json out.json # also write the results as JSON

How a mutant is applied: the source tree ``src/`` is copied once into a temporary folder
(file times preserved, so numba's on-disk caches stay valid for unchanged files); for each
mutant that copy is copied again, the mutant's file is read, the body of its anchor function
is located (``def NAME`` up to the next line indented at most as much), and the exact text
``old`` must occur there exactly once; it is replaced by ``new``. When the file does not exist
or has no such anchor (the code moved), the anchor is looked for in every ``.py`` under
``src/inslab``: the unique function of that name whose body holds ``old`` exactly once is used
(``--check`` and the log name the file it resolved to). An anchor or a text that is not found
(or found in several files) marks the mutant **stale** (the code it was written for has changed: the list is
to be updated, the run goes on). When the mutated file holds numba kernels every numba cache
of the copy is removed (a kernel inlined from another file would otherwise stay cached).
The mutant's tests then run in a subprocess (``pytest -x``) with ``PYTHONPATH`` pointing at
the copy, under a timeout; the worktree itself is never modified.

Outcome per mutant: **killed** (a test failed), **survived** (all passed: the suite misses
this bug), **timeout**, **error** (pytest could not run: counted as killed only when the
mutant breaks the import), **stale**. Before the mutants the same tests run on the unmutated
copy and must pass (otherwise a "kill" would mean nothing). Kill rate = killed / (mutants -
stale).
"""
from __future__ import annotations

import argparse
import ast
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

from mutants import MUTANTS, Mutant  # noqa: E402

NUMBA_CACHE_SUFFIXES = (".nbi", ".nbc")


@dataclass
class Outcome:
    name: str
    category: str
    status: str
    seconds: float = 0.0
    detail: str = ""
    tests: list = field(default_factory=list)


def anchor_region(text: str, anchor: str | None) -> tuple[int, int] | None:
    """(start, end) character offsets of the body of ``def anchor`` (or class), the whole
    file when ``anchor`` is None; None when the anchor is not found. ``Class.method`` is
    accepted."""
    if anchor is None:
        return 0, len(text)
    start, end = 0, len(text)
    for part in anchor.split("."):
        sub = text[start:end]
        m = re.search(rf"^([ \t]*)(?:async\s+)?(?:def|class)\s+{re.escape(part)}\b", sub, re.M)
        if m is None:
            return None
        indent = len(m.group(1).expandtabs())
        s = start + m.start()
        # the body ends at the next non-blank line indented at most as much as the def
        pos = start + m.end()
        nl = text.find("\n", pos)
        e = end
        while nl != -1 and nl < end:
            line_end = text.find("\n", nl + 1)
            line = text[nl + 1: line_end if line_end != -1 else len(text)]
            if line.strip() and not line.lstrip().startswith("#"):
                ind = len(line) - len(line.lstrip())
                if ind <= indent and not line.lstrip().startswith((")", "]", "}")):
                    e = nl + 1
                    break
            nl = line_end
        start, end = s, e
    return start, end


def _edit_in(text: str, anchor, old: str):
    """(start, end) of the anchor's body in ``text`` and the count of ``old`` in it; None
    when the anchor is not there."""
    reg = anchor_region(text, anchor)
    if reg is None:
        return None
    return reg, text[reg[0]:reg[1]].count(old)


def _package_files(tree: Path) -> list[Path]:
    return sorted(p for p in (tree / "inslab").rglob("*.py") if "__pycache__" not in p.parts)


def resolve_anchor(src_root: Path, file: str, anchor, old: str) -> tuple[str | None, str]:
    """Where an edit's anchor is now: (file relative to ``src_root``, "") when it is found
    (in ``file`` itself, or, when ``file`` does not exist or holds no such anchor, in the
    unique ``.py`` under ``inslab/`` whose function ``anchor`` holds ``old`` exactly once),
    else (None, why it is stale). The search runs in ``src_root``'s tree, then, when
    ``src_root`` is a partial copy (the mutant's files only), in the worktree's ``src/``,
    whose resolved file is then copied into ``src_root``."""
    path = src_root / file
    if path.exists():
        found = _edit_in(path.read_text(encoding="utf-8"), anchor, old)
        if found is not None:
            n = found[1]
            if n != 1:
                return None, f"text {old!r} found {n} times in {anchor or file} (need exactly 1)"
            return file, ""
    where = f"anchor {anchor!r} not found in {file}" if path.exists() else f"file {file} not found"
    for tree in dict.fromkeys((src_root, ROOT / "src")):
        if not (tree / "inslab").is_dir():
            continue
        # first the module the old one re-exports the anchor from (code moved into a
        # package or a sibling module that the old name still imports it from)
        hit = _reexported(tree, file, anchor)
        if hit is not None:
            found = _edit_in((tree / hit).read_text(encoding="utf-8"), anchor, old)
            if found is not None and found[1] == 1:
                if tree != src_root and not (src_root / hit).exists():
                    (src_root / hit).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(tree / hit, src_root / hit)
                return hit, ""
        hits = []
        for f in _package_files(tree):
            found = _edit_in(f.read_text(encoding="utf-8"), anchor, old)
            if found is not None and found[1] == 1:
                hits.append(f.relative_to(tree).as_posix())
        if len(hits) > 1:
            return None, f"{where}; {anchor or 'the text'} with {old!r} matches in {len(hits)} files: {', '.join(hits)}"
        if hits:
            if tree != src_root:
                dst = src_root / hits[0]
                if not dst.exists():
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(tree / hits[0], dst)
            return hits[0], ""
    return None, f"{where}, nor with {old!r} in any module under inslab/"


def _module_file(tree: Path, module: str) -> str | None:
    base = Path(*module.split("."))
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if (tree / cand).is_file():
            return cand.as_posix()
    return None


def _reexported(tree: Path, file: str, anchor, hops: int = 3) -> str | None:
    """The file that defines ``anchor``'s top name when ``file`` (or the package that took
    its place, ``file`` without ``.py``) only imports it (a re-export), following up to
    ``hops`` imports; None when there is no such import."""
    if anchor is None:
        return None
    name = anchor.split(".")[0]
    cur = file
    for _ in range(hops):
        path = tree / cur
        if not path.is_file():
            pkg = Path(cur).with_suffix("") / "__init__.py"
            if not (tree / pkg).is_file():
                return None
            cur, path = pkg.as_posix(), tree / pkg
        try:
            mod_tree = ast.parse(path.read_text(encoding="utf-8"))
        except SyntaxError:
            return None
        if any(isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and n.name == name
               for n in mod_tree.body):
            return cur if cur != file else None
        src_mod = None
        for n in mod_tree.body:
            if isinstance(n, ast.ImportFrom) and any((a.asname or a.name) == name for a in n.names):
                if n.level:
                    parts = _module_name(cur).split(".")
                    if not cur.endswith("__init__.py"):
                        parts = parts[:-1]
                    parts = parts[: len(parts) - (n.level - 1)] + ([n.module] if n.module else [])
                    src_mod = ".".join(parts)
                else:
                    src_mod = n.module
        if src_mod is None:
            return None
        nxt = _module_file(tree, src_mod)
        if nxt is None:
            return None
        cur = nxt
    return None


def apply_edit(src_root: Path, file: str, anchor, old: str, new: str, resolved: list | None = None) -> str | None:
    """Apply one edit in place; None on success, else why it is stale. A moved anchor is
    resolved (:func:`resolve_anchor`); ``resolved`` gets (file, anchor, the file used)
    when it differs from ``file``."""
    target, why = resolve_anchor(src_root, file, anchor, old)
    if target is None:
        return why
    if target != file and resolved is not None:
        resolved.append((file, anchor, target))
    path = src_root / target
    text = path.read_text(encoding="utf-8")
    s, e = anchor_region(text, anchor)
    body = text[s:e]
    path.write_text(text[:s] + body.replace(old, new) + text[e:], encoding="utf-8")
    return None


def apply(mutant: Mutant, src_root: Path, resolved: list | None = None) -> str | None:
    """Apply every edit of ``mutant`` to the tree under ``src_root`` in place. Returns None on
    success, else why it is stale; ``resolved`` gets the moved anchors (:func:`apply_edit`)."""
    for file, anchor, old, new in mutant.edits:
        why = apply_edit(src_root, file, anchor, old, new, resolved)
        if why is not None:
            return why
    return None


def mutated_files(mutant: Mutant, src_root: Path) -> list[str]:
    """The files (relative to ``src_root``) the mutant's edits land in, moved anchors resolved."""
    out = []
    for file, anchor, old, _ in mutant.edits:
        target, _why = resolve_anchor(src_root, file, anchor, old)
        out.append(target or file)
    return out


_NUMBA_RE = re.compile(r"@njit|\bnjit\(|@jit\b|numba\.(?:njit|jit|vectorize)")


def _module_name(file: str) -> str:
    parts = list(Path(file).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _touches_numba(mutant: Mutant, src: Path, files: list[str] | None = None) -> bool:
    """Whether a mutated file holds numba kernels, or is imported by a file that does (numba
    caches are per file and do not see a changed constant of another module): their caches
    must then be rebuilt. ``files``: the mutated files (default: the edits' files)."""
    files = files if files is not None else [f for f, *_ in mutant.edits]
    texts = [(src / f).read_text(encoding="utf-8") for f in files if (src / f).exists()]
    if any(_NUMBA_RE.search(t) for t in texts):
        return True
    mods = [_module_name(f) for f in files]
    pats = [re.compile(rf"^\s*(?:from\s+{re.escape(m)}\s+import|import\s+{re.escape(m)}\b)", re.M) for m in mods]
    for p in _package_files(src) if (src / "inslab").is_dir() else []:
        t = p.read_text(encoding="utf-8")
        if _NUMBA_RE.search(t) and any(pat.search(t) for pat in pats):
            return True
    return False


def _clear_numba_caches(root: Path) -> None:
    for p in root.rglob("*"):
        if p.suffix in NUMBA_CACHE_SUFFIXES:
            p.unlink()


def _pytest(tests, src: Path, timeout: float, extra_env=None) -> tuple[str, float, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src)
    env.setdefault("MPLBACKEND", "Agg")
    env["INSLAB_MUTATION_SRC"] = str(src)
    for k in [k for k in env if k.startswith(("PYTEST_XDIST", "PYTEST_CURRENT_TEST"))]:
        env.pop(k)  # when run from inside a pytest session (tests/test_mutation.py)
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("NUMBA_DISABLE_JIT", None)
    if extra_env:
        env.update(extra_env)
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-p", "no:cacheprovider",
           "--no-header", "-o", "addopts=", *tests]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        return "timeout", time.monotonic() - t0, out[-2000:]
    dt = time.monotonic() - t0
    if proc.returncode == 0:
        return "passed", dt, out[-2000:]
    if proc.returncode == 1:
        return "failed", dt, out[-2000:]
    return f"error(rc={proc.returncode})", dt, out[-2000:]


def _copy_tree(src: Path, dst: Path) -> None:
    shutil.copytree(src, dst, copy_function=shutil.copy2,
                    ignore=shutil.ignore_patterns("*.egg-info"))


def run(mutants, *, timeout: float = 900.0, log=print, keep: bool = False) -> list[Outcome]:
    """Run ``mutants`` (a list of :class:`Mutant`); returns one :class:`Outcome` each."""
    tmp = Path(tempfile.mkdtemp(prefix="inslab-mutation-"))
    results = []
    try:
        base = tmp / "base" / "src"
        _copy_tree(ROOT / "src", base)
        # check the import really comes from the copy
        chk = subprocess.run([sys.executable, "-c", "import inslab; print(inslab.__file__)"],
                             env={**os.environ, "PYTHONPATH": str(base)}, capture_output=True, text=True)
        if not chk.stdout.strip().startswith(str(base)):
            raise RuntimeError(f"the copy is not imported: {chk.stdout} {chk.stderr}")
        runnable = []
        for m in mutants:
            probe = tmp / "probe"
            if probe.exists():
                shutil.rmtree(probe)
            probe.mkdir()
            for file in {e[0] for e in m.edits}:
                f = probe / file
                f.parent.mkdir(parents=True, exist_ok=True)
                if (base / file).exists():
                    shutil.copy2(base / file, f)
            moved = []
            why = apply(m, probe, moved)
            for file, anchor, target in moved:
                log(f"  moved    {m.name}: {anchor or 'text'} of {file} is in {target}")
            if why is not None:
                results.append(Outcome(m.name, m.category, "stale", 0.0, why, list(m.tests)))
                log(f"  STALE    {m.name}: {why}")
            else:
                runnable.append(m)
        # baseline: the tests of every runnable mutant pass on the unmutated copy (this also
        # warms the numba caches of the copy for the mutants that keep them)
        tests = sorted({t for m in runnable for t in m.tests})
        if tests:
            log(f"baseline: {len(tests)} test targets on the unmutated copy ...")
            st, dt, out = _pytest(tests, base, timeout * 2)
            log(f"baseline {st} in {dt:.0f} s")
            if st != "passed":
                raise RuntimeError(f"the tests fail without any mutant ({st}):\n{out}")
        for i, m in enumerate(runnable, 1):
            work = tmp / f"m{i}"
            _copy_tree(base, work / "src")
            src = work / "src"
            files = mutated_files(m, src)
            why = apply(m, src)
            assert why is None, why
            if _touches_numba(m, src, files):
                _clear_numba_caches(src)
            st, dt, out = _pytest(list(m.tests), src, timeout)
            status = {"failed": "killed", "passed": "survived"}.get(st, st)
            if st.startswith("error") and ("ImportError" in out or "SyntaxError" in out):
                status = "killed"
            tail = "\n".join(l for l in out.splitlines() if l.startswith(("FAILED", "ERROR", "E ")))[:600]
            results.append(Outcome(m.name, m.category, status, dt, tail, list(m.tests)))
            log(f"  {status.upper():8s} {m.name} ({dt:.0f} s)")
            if not keep:
                shutil.rmtree(work, ignore_errors=True)
    finally:
        if not keep:
            shutil.rmtree(tmp, ignore_errors=True)
    return results


def summary(results) -> dict:
    n = len(results)
    stale = sum(r.status == "stale" for r in results)
    killed = sum(r.status == "killed" for r in results)
    live = n - stale
    return {"mutants": n, "stale": stale, "killed": killed,
            "survived": [r.name for r in results if r.status == "survived"],
            "other": {r.name: r.status for r in results if r.status not in ("killed", "survived", "stale")},
            "kill_rate": killed / live if live else float("nan")}


def select(names=None, fast=False):
    ms = [m for m in MUTANTS if (not fast or m.fast)]
    if names:
        want = set(names)
        unknown = want - {m.name for m in MUTANTS}
        if unknown:
            raise SystemExit(f"unknown mutants: {', '.join(sorted(unknown))}")
        ms = [m for m in MUTANTS if m.name in want]
    return ms


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fast", action="store_true", help="only the CI subset")
    ap.add_argument("--only", default="", help="comma-separated mutant names")
    ap.add_argument("--check", action="store_true", help="only check that every anchor is found")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant")
    ap.add_argument("--json", default=None, help="write the results here")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copies")
    a = ap.parse_args(argv)
    ms = select([s for s in a.only.split(",") if s.strip()], a.fast)
    if a.check:
        bad = 0
        with tempfile.TemporaryDirectory() as d:
            for m in ms:
                for file in {e[0] for e in m.edits}:
                    dst = Path(d) / m.name / file
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    if (ROOT / "src" / file).exists():
                        shutil.copy2(ROOT / "src" / file, dst)
                moved = []
                why = apply(m, Path(d) / m.name, moved)
                where = "".join(f" (moved: {a or 'text'} of {f} -> {t})" for f, a, t in moved)
                print(f"{'stale' if why else 'ok':6s} {m.name}" + (f": {why}" if why else where))
                bad += why is not None
        return 1 if bad else 0
    print(f"{len(ms)} mutants")
    res = run(ms, timeout=a.timeout, keep=a.keep)
    s = summary(res)
    print()
    print(f"{'mutant':34s} {'category':22s} {'status':9s} {'s':>5s}")
    for r in res:
        print(f"{r.name:34s} {r.category:22s} {r.status:9s} {r.seconds:5.0f}")
    print(f"\nkilled {s['killed']} of {s['mutants'] - s['stale']} live mutants "
          f"(kill rate {100 * s['kill_rate']:.0f} %), {s['stale']} stale")
    if a.json:
        Path(a.json).write_text(json.dumps({"summary": s, "results": [asdict(r) for r in res]}, indent=1),
                                encoding="utf-8")
    return 0 if not s["survived"] and not s["other"] else 1


if __name__ == "__main__":
    sys.exit(main())
