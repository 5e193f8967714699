"""The tests mirror the package: every module of solver/ and stviz/ has a test
module of its own, named for its path (issue 18), beside the suites named for a
promise (test_write_safety.py, test_fuzz.py, ...), which stay.

The scheme: solver/<a>/<b>.py and stviz/<a>/<b>.py are tested by
tests/test_<a>_<b>.py; a top-level module <m>.py by tests/test_<m>.py; a
package's __init__.py with code of its own by tests/test_<package path>.py
(solver/io/__init__.py: test_io.py; solver/__init__.py: test_solver.py).

EXEMPT: __main__ and modules that only re-export (checked: their body is
imports, a docstring and __all__).  PENDING: modules without a mirror module
yet, each with the promise suite that exercises it today (None: only through
the commands and the suites at large); an entry must go once its mirror
exists, and no module may join the list.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
PACKAGES = ("solver", "stviz")

EXEMPT = {
    "stviz/__main__.py": "python -m stviz: calls stviz.cli.main",
    "solver/dev/__init__.py": "re-exports",
    "solver/edit/__init__.py": "re-exports",
    "solver/post/__init__.py": "re-exports",
    "solver/post/collisions/__init__.py": "re-exports",
    "stviz/app/__init__.py": "re-exports",
    "stviz/commands/__init__.py": "re-exports",
    "stviz/session.py": "re-exports stviz.app (the README's old address)",
    "stviz/spacetime/__init__.py": "re-exports",
}

PENDING = {
}


def modules():
    return sorted(p.relative_to(ROOT).as_posix() for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                  if "__pycache__" not in p.parts)


def mirror_name(module: str) -> str:
    """solver/io/csv.py -> test_io_csv.py; solver/io/__init__.py -> test_io.py;
    solver/__init__.py -> test_solver.py."""
    parts = list(Path(module).with_suffix("").parts)
    rest = parts[1:]
    if rest and rest[-1] == "__init__":
        rest = rest[:-1]
    return "test_" + "_".join(rest or parts[:1]) + ".py"


def dotted(module: str) -> str:
    return ".".join(Path(module).with_suffix("").parts).removesuffix(".__init__")


def only_reexports(module: str) -> bool:
    tree = ast.parse((ROOT / module).read_text("utf-8"))
    for node in tree.body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            continue
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue
        if isinstance(node, ast.Assign) and all(isinstance(t, ast.Name) and t.id == "__all__"
                                                for t in node.targets):
            continue
        return False
    return True


def test_the_scheme_names_one_test_module_per_module():
    names = {}
    for m in modules():
        names.setdefault(mirror_name(m), []).append(m)
    assert {n: ms for n, ms in names.items() if len(ms) > 1} == {}
    assert mirror_name("solver/post/collisions/qp.py") == "test_post_collisions_qp.py"
    assert mirror_name("stviz/spacetime/meshes.py") == "test_spacetime_meshes.py"
    assert mirror_name("solver/io/__init__.py") == "test_io.py"
    assert mirror_name("stviz/__init__.py") == "test_stviz.py"


def test_every_module_has_its_test_module():
    missing = [f"{m}: tests/{mirror_name(m)}" for m in modules()
               if m not in EXEMPT and m not in PENDING and not (TESTS / mirror_name(m)).exists()]
    assert missing == [], "modules without a test module of their own (add it; PENDING takes no new names)"


def test_the_lists_name_only_modules_that_exist_and_pending_shrinks():
    have = set(modules())
    assert sorted(set(EXEMPT) - have) == [] and sorted(set(PENDING) - have) == []
    assert set(EXEMPT).isdisjoint(PENDING)
    done = [m for m in PENDING if (TESTS / mirror_name(m)).exists()]
    assert done == [], "these have their mirror test module now: take them off PENDING"
    for m, suite in PENDING.items():
        assert suite is None or (TESTS / suite).exists(), (m, suite)


@pytest.mark.parametrize("module", sorted(EXEMPT))
def test_exempt_modules_hold_no_code_of_their_own(module):
    if module.endswith("__main__.py"):
        assert len((ROOT / module).read_text("utf-8").splitlines()) <= 10
    else:
        assert only_reexports(module), f"{module} has code of its own: give it tests/{mirror_name(module)}"


def test_each_mirror_module_exercises_its_module():
    """A mirror module names what it tests: the dotted module, its path, or an
    import from its package (a module of a package tested through its package)."""
    wrong = []
    for m in modules():
        t = TESTS / mirror_name(m)
        if m in EXEMPT or not t.exists():
            continue
        text = t.read_text("utf-8")
        name = dotted(m)
        package = name.rsplit(".", 1)[0]
        if not (re.search(r"\b" + re.escape(name) + r"\b", text) or m in text
                or re.search(r"\bfrom " + re.escape(package) + r" import\b", text)):
            wrong.append(f"{t.name} does not import {name}")
    assert wrong == []
