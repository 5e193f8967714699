"""The solver's layers: the numerical core imports nothing of the scene
layer, of the file formats or of the developers' tools, and no module of the
package sits in an import cycle hidden by a local (in-function) import.

Each core module is imported in a fresh interpreter and sys.modules is read
afterwards, so an import made anywhere below it (at module level) counts.
"""
import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CORE = ["solver.motion", "solver.graph", "solver.features", "solver.linsolve", "solver.subspace",
        "solver.clip", "solver.compose", "solver.stitching", "solver.metrics", "solver.editor",
        "solver.post", "solver.post.collisions", "solver.post.obstacles", "solver.post.timewarp",
        "solver.post.resample", "solver.post.postprocess",
        "solver.edit", *sorted(f"solver.edit.{p.stem}" for p in (ROOT / "solver/edit").glob("*.py")
                               if p.stem != "__init__")]
ABOVE = ("solver.scene", "solver.io", "solver.dev")


def loaded_after(module: str) -> list:
    """The solver modules in sys.modules after importing `module` alone."""
    code = (f"import sys, json; import {module}; "
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('solver'))))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=ROOT, check=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("module", CORE)
def test_core_module_imports_nothing_above_it(module):
    loaded = loaded_after(module)
    assert module in loaded
    assert [m for m in loaded if m.startswith(ABOVE)] == []


def test_the_check_sees_an_import_of_the_scene_layer():
    """The same measure on a module of the scene layer finds it (the check can fail)."""
    loaded = loaded_after("solver.scene.replay")
    assert "solver.scene.schema" in loaded and "solver.io" in loaded


def _imports(path: Path, package: str):
    """(imported solver module, at module level?) for each import in `path`."""
    tree = ast.parse(path.read_text())
    top = set(map(id, tree.body))
    here = package.split(".")
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[:len(here) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names = [mod] + [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for n in names:
            if n.startswith("solver"):
                yield n, id(node) in top


def _module_of(name: str, files: dict):
    while name and name not in files:
        name = name.rpartition(".")[0]
    return name or None


def import_graph(local: bool) -> dict:
    """{module: set of solver modules it imports} (with `local`, in-function imports too)."""
    files = {}
    for p in (ROOT / "solver").rglob("*.py"):
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        files[".".join(parts)] = p
    graph = {}
    for mod, p in files.items():
        pkg = mod if p.name == "__init__.py" else mod.rpartition(".")[0]
        deps = {m for n, top in _imports(p, pkg) if top or local
                if (m := _module_of(n, files)) and m != mod}
        # importing a.b.c first runs the package a.b's __init__ (which may import
        # more), unless the importer is inside a.b already
        graph[mod] = deps | {q for m in deps for q in _parents(m) if not mod.startswith(q + ".")}
    return graph


def _parents(name: str):
    parts = name.split(".")
    return {".".join(parts[:k]) for k in range(1, len(parts))}


def cycles(graph: dict) -> list:
    """The strongly connected groups of more than one module (Tarjan's)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_even_through_local_imports():
    assert cycles(import_graph(local=True)) == []


def test_walkable_and_the_jupedsim_writer_are_one_way():
    g = import_graph(local=True)
    assert "solver.io.walkable" in g["solver.io.jupedsim"]
    assert "solver.io.jupedsim" not in g["solver.io.walkable"]


def test_metrics_does_not_import_the_replay():
    g = import_graph(local=True)
    assert not any(m.startswith("solver.scene") for m in g["solver.metrics"])


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_a_cycle_through_a_package_init_is_found(tmp_path, monkeypatch):
    """The hidden cycle of before: a module importing p.x (whose package p's
    __init__ imports p.y, which imports the module back, in a function)."""
    for name, text in {"solver/__init__.py": "", "solver/w.py": "def f():\n    from .p.x import A\n",
                       "solver/p/__init__.py": "from . import y\n", "solver/p/x.py": "A = 1\n",
                       "solver/p/y.py": "def g():\n    from ..w import f\n"}.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert cycles(import_graph(local=True)) == [["solver.p", "solver.p.y", "solver.w"]]
    assert cycles(import_graph(local=False)) == []
