"""The mutation runner resolves an anchor whose code moved (tests/mutation/runner.py).

A mutant names (file, function, text). When the file is gone or no longer defines the
function, the runner follows the old module's re-export of that name, else looks for the
unique function of that name under ``inslab/`` whose body holds the text exactly once; none
or several such functions leave the mutant stale.
"""
import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent / "mutation"


def _runner():
    sys.path.insert(0, str(HERE))
    spec = importlib.util.spec_from_file_location("inslab_mutation_runner_resolve", HERE / "runner.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def _tree(tmp_path, files):
    src = tmp_path / "src"
    for rel, text in files.items():
        p = src / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return src


BODY = "def zz_gain(x):\n    return 3.0 * x\n"


def test_a_module_split_into_a_package_is_followed_through_its_reexport(tmp_path):
    r = _runner()
    # inslab/zz_old.py became the package inslab/zz_old/ (its __init__ re-exports zz_gain); a
    # decoy with the same function and text elsewhere does not make it ambiguous
    src = _tree(tmp_path, {"inslab/__init__.py": "", "inslab/zz_old/__init__.py": "from inslab.zz_old.core import zz_gain\n",
                           "inslab/zz_old/core.py": BODY, "inslab/zz_decoy.py": BODY})
    moved = []
    assert r.apply_edit(src, "inslab/zz_old.py", "zz_gain", "3.0 * x", "2.0 * x", moved) is None
    assert moved == [("inslab/zz_old.py", "zz_gain", "inslab/zz_old/core.py")]
    assert "2.0 * x" in (src / "inslab/zz_old/core.py").read_text()
    assert "3.0 * x" in (src / "inslab/zz_decoy.py").read_text()


def test_a_function_moved_to_a_sibling_is_found_by_the_search(tmp_path):
    r = _runner()
    # the old file still exists but holds neither the function nor an import of it
    src = _tree(tmp_path, {"inslab/__init__.py": "", "inslab/zz_old.py": "X = 1\n",
                           "inslab/sub/zz_new.py": "class K:\n    pass\n\n\n" + BODY})
    moved = []
    assert r.apply_edit(src, "inslab/zz_old.py", "zz_gain", "3.0 * x", "-3.0 * x", moved) is None
    assert moved == [("inslab/zz_old.py", "zz_gain", "inslab/sub/zz_new.py")]
    assert "return -3.0 * x" in (src / "inslab/sub/zz_new.py").read_text()
    # Class.method anchors move the same way
    src2 = _tree(tmp_path / "b", {"inslab/__init__.py": "", "inslab/m2.py": "class K:\n    def g(self):\n        return 7\n"})
    assert r.apply_edit(src2, "inslab/m1.py", "K.g", "return 7", "return 8") is None
    assert "return 8" in (src2 / "inslab/m2.py").read_text()


def test_none_or_several_matches_leave_the_mutant_stale(tmp_path):
    r = _runner()
    src = _tree(tmp_path, {"inslab/__init__.py": "", "inslab/a.py": BODY, "inslab/b.py": BODY})
    why = r.apply_edit(src, "inslab/gone.py", "zz_gain", "3.0 * x", "x")
    assert "matches in 2 files" in why and "inslab/a.py" in why and "inslab/b.py" in why
    assert "3.0 * x" in (src / "inslab/a.py").read_text() and "3.0 * x" in (src / "inslab/b.py").read_text()
    why = r.apply_edit(src, "inslab/gone.py", "zz_gain", "4.0 * x", "x")
    assert "file inslab/gone.py not found" in why and "nor with" in why
    # the anchor is still where it was but the text changed: stale, no search
    why = r.apply_edit(src, "inslab/a.py", "zz_gain", "5.0 * x", "x")
    assert "found 0 times" in why


def test_numba_caches_are_cleared_for_a_constant_that_a_kernel_imports(tmp_path):
    r = _runner()
    src = _tree(tmp_path, {"inslab/__init__.py": "", "inslab/k/__init__.py": "",
                           "inslab/k/layout.py": "N = 3\n",
                           "inslab/k/kern.py": "from numba import njit\nfrom inslab.k.layout import N\n\n\n"
                                               "@njit(cache=True)\ndef f(x):\n    return N * x\n",
                           "inslab/k/plain.py": "M = 2\n"})
    m = r.Mutant("zz", "sign", (("inslab/k/layout.py", None, "N = 3", "N = 4"),), ("t",))
    assert r._touches_numba(m, src)
    m2 = r.Mutant("zz2", "sign", (("inslab/k/plain.py", None, "M = 2", "M = 3"),), ("t",))
    assert not r._touches_numba(m2, src)
