"""Mutation testing (tests/mutation): the anchors of the mutant list, and the CI subset.

``python tests/mutation/runner.py`` runs every mutant (docs/testing.md has the results); the
test below runs the marked CI subset (``fast=True``: six mutants of plain-Python modules, so no
numba recompilation; a few minutes on 2 cores, most of it the baseline run that also warms
the copy's numba caches). Deselect with ``-m "not mutation"``.
"""
import importlib.util
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent / "mutation"


def _runner():
    sys.path.insert(0, str(HERE))
    spec = importlib.util.spec_from_file_location("inslab_mutation_runner", HERE / "runner.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def test_anchor_region_and_stale_mutants(tmp_path):
    r = _runner()
    src = tmp_path / "src"
    (src / "pkg").mkdir(parents=True)
    code = ("def f(x):\n    y = x + 1\n    return y\n\n\n"
            "class K:\n    def g(self):\n        return 2 * 3\n\n    def h(self):\n        return 2 * 3\n")
    (src / "pkg" / "m.py").write_text(code)
    s, e = r.anchor_region(code, "f")
    assert code[s:e].startswith("def f") and "class" not in code[s:e]
    s, e = r.anchor_region(code, "K.g")
    assert "return 2 * 3" in code[s:e] and "def h" not in code[s:e]
    assert r.anchor_region(code, "nope") is None
    # the text must occur exactly once in the anchor's body
    assert r.apply_edit(src, "pkg/m.py", "K.h", "2 * 3", "2 + 3") is None
    assert "return 2 + 3" in (src / "pkg" / "m.py").read_text()
    assert "found 0 times" in r.apply_edit(src, "pkg/m.py", "f", "x * 2", "x")
    assert "not found" in r.apply_edit(src, "pkg/m.py", "gone", "x", "y")
    assert "not found" in r.apply_edit(src, "pkg/other.py", None, "x", "y")


def test_every_mutant_anchor_is_found_in_the_source():
    """A stale mutant is reported by the runner, not run; here every one must still match
    (update tests/mutation/mutants.py when the code it targets changes)."""
    r = _runner()
    import shutil
    import tempfile

    stale = []
    with tempfile.TemporaryDirectory() as d:
        for m in r.MUTANTS:
            for file in {e[0] for e in m.edits}:
                dst = Path(d) / m.name / file
                dst.parent.mkdir(parents=True, exist_ok=True)
                if (r.ROOT / "src" / file).exists():  # a moved file: the runner resolves it
                    shutil.copy2(r.ROOT / "src" / file, dst)
            why = r.apply(m, Path(d) / m.name)
            if why:
                stale.append((m.name, why))
    assert not stale, stale
    cats = {m.category for m in r.MUTANTS}
    assert {"sign", "deg for rad", "missing cos phi", "factor of 2", "swapped axis", "off-by-one stage",
            "turn sign", "unit in the report"} <= cats


@pytest.mark.mutation
def test_ci_subset_of_mutants_is_killed():
    r = _runner()
    mutants = r.select(fast=True)
    assert 4 <= len(mutants) <= 10  # about 35 s each on the CI machine
    res = r.run(mutants, timeout=600.0, log=lambda *a: None)
    s = r.summary(res)
    assert s["stale"] == 0, [x for x in res if x.status == "stale"]
    assert s["killed"] == s["mutants"], [(x.name, x.status, x.detail) for x in res if x.status != "killed"]
