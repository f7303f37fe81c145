"""No import circle inside the package (docs/architecture.md, "Import graph").

Every module of ``src/inslab`` is parsed with :mod:`ast`; every import statement counts,
at module level and inside functions, classes and ``if`` blocks (a lazy import inside a
function is still a circle: it only moves the failure to run time), absolute
(``from inslab.x import y``) and relative (``from .x import y``, ``from .. import x``).
An import of ``pkg.mod`` is an edge to that module; ``from pkg import name`` is an edge to
``pkg.name`` when that is a module, else to ``pkg``'s ``__init__``. Importing a submodule also
runs its parents' ``__init__``, but that is not counted as an edge (otherwise every package
that re-exports its submodules would be a circle). The test fails on any strongly connected
component of more than one module and names a circle in it.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def module_names(src: Path, package: str) -> dict[str, Path]:
    """{dotted module name: file} of every ``.py`` under ``src / package``."""
    out = {}
    for p in sorted((src / package).rglob("*.py")):
        parts = list(p.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _resolve_relative(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute dotted name of ``from <level dots><name> import ...`` in ``module``."""
    base = module.split(".") if is_package else module.split(".")[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def import_edges(src: Path, package: str) -> dict[str, set[str]]:
    """{module: set of package modules it imports, anywhere in its body}."""
    mods = module_names(src, package)
    edges: dict[str, set[str]] = {m: set() for m in mods}

    def target(name: str) -> str | None:
        """The longest prefix of ``name`` that is a module of the package."""
        parts = name.split(".")
        for k in range(len(parts), 0, -1):
            cand = ".".join(parts[:k])
            if cand in mods:
                return cand
        return None

    for mod, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            found = []
            if isinstance(node, ast.Import):
                found = [target(a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = (node.module or "") if node.level == 0 else _resolve_relative(
                    mod, is_package, node.level, node.module)
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    found.append(sub if sub in mods else target(base))
            for t in found:
                if t is not None and t != mod:
                    edges[mod].add(t)
    return edges


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """One circle (a list of modules, the first repeated at the end) per strongly connected
    component of more than one module (Tarjan's algorithm, iterative)."""
    index, low, on_stack, stack, comps = {}, {}, set(), [], []
    counter = [0]

    def strongconnect(v):
        work = [(v, iter(sorted(edges.get(v, ()))))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        while work:
            node, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                    advanced = True
                    break
                if w in on_stack:
                    low[node] = min(low[node], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == node:
                        break
                if len(comp) > 1:
                    comps.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strongconnect(v)
    return [_circle_in(edges, set(comp), comp[0]) for comp in comps]


def components(edges: dict[str, set[str]]) -> list[list[str]]:
    """The modules of each circle's strongly connected component (sorted)."""
    out = []
    for c in circles(edges):
        reach = set(c)
        out.append(sorted(v for v in edges if v in reach or _on_circle_with(edges, v, c[0])))
    return out


def _on_circle_with(edges, v: str, u: str) -> bool:
    return _reaches(edges, u, v) and _reaches(edges, v, u)


def _reaches(edges, a: str, b: str) -> bool:
    seen, todo = {a}, [a]
    while todo:
        x = todo.pop()
        for y in edges.get(x, ()):
            if y == b:
                return True
            if y not in seen:
                seen.add(y)
                todo.append(y)
    return False


def _circle_in(edges, comp: set[str], start: str) -> list[str]:
    """A shortest circle through ``start`` inside the component ``comp`` (breadth first)."""
    prev = {start: None}
    queue = [start]
    while queue:
        nxt = []
        for v in queue:
            for w in sorted(edges[v] & comp):
                if w == start:  # v -> start closes the circle: walk back from v to start
                    path = [v]
                    while prev[path[-1]] is not None:
                        path.append(prev[path[-1]])
                    return path[::-1] + [start]
                if w not in prev:
                    prev[w] = v
                    nxt.append(w)
        queue = nxt
    raise AssertionError(f"no circle through {start}")  # pragma: no cover - comp is strongly connected


def test_no_import_circle_in_the_package():
    edges = import_edges(SRC, "inslab")
    assert len(edges) > 100 and sum(map(len, edges.values())) > 300  # the walk found the tree
    found = circles(edges)
    assert not found, "import circles inside inslab:\n" + "\n".join(
        " -> ".join(c) + f"   (all modules of this circle: {', '.join(comp)})"
        for c, comp in zip(found, components(edges)))


# -- the checker itself, on small packages written here ---------------------------------------
def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        p = tmp_path / "pkg" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


@pytest.mark.parametrize("files, circle", [
    # module level, absolute
    ({"__init__.py": "", "a.py": "import pkg.b\n", "b.py": "from pkg.a import x\n"},
     ["pkg.a", "pkg.b", "pkg.a"]),
    # lazy (inside a function), relative, through a third module
    ({"__init__.py": "", "a.py": "from .b import y\n", "b.py": "from . import c\n",
      "c.py": "def f():\n    from .a import z\n    return z\n"},
     ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]),
    # a subpackage importing its parent's __init__, which imports it back (re-export)
    ({"__init__.py": "from pkg.sub.m import q\n", "sub/__init__.py": "", "sub/m.py":
      "class K:\n    def g(self):\n        from .. import r\n        return r\n"},
     ["pkg", "pkg.sub.m", "pkg"]),
])
def test_the_checker_finds_and_names_a_circle(tmp_path, files, circle):
    src = _package(tmp_path, files)
    found = circles(import_edges(src, "pkg"))
    assert found == [circle]


def test_the_checker_passes_a_layered_package(tmp_path):
    """Re-exports from submodules, a submodule importing a sibling, a relative import of a
    name (not a module) from the parent package's sibling: no circle."""
    src = _package(tmp_path, {
        "__init__.py": "from pkg.sub import q\n",
        "base.py": "X = 1\n",
        "sub/__init__.py": "from pkg.sub.m import q\nfrom pkg.sub.n import r\n",
        "sub/m.py": "from ..base import X\nq = X\n",
        "sub/n.py": "from .m import q\ndef f():\n    import pkg.base\nr = q\n",
    })
    edges = import_edges(src, "pkg")
    assert edges["pkg.sub.n"] == {"pkg.sub.m", "pkg.base"}
    assert edges["pkg.sub.m"] == {"pkg.base"}
    assert circles(edges) == []
