"""Issue 18's size rule for stviz/: no module over 500 lines, no class over 300,
no function over 80 (docstrings excluded), measured with ast on every file."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "stviz"
MODULE, CLASS, FUNCTION = 500, 300, 80


def _docstring_lines(node) -> set[int]:
    """Line numbers of the docstrings of `node` and of everything inside it."""
    out = set()
    for n in ast.walk(node):
        if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = n.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.update(range(body[0].lineno, body[0].end_lineno + 1))
    return out


def _size(node, doc: set[int]) -> int:
    return sum(1 for k in range(node.lineno, node.end_lineno + 1) if k not in doc)


def measure(path: Path) -> list[str]:
    """What in one file breaks the rule, as 'path:line kind name N lines'."""
    src = path.read_text("utf-8")
    tree = ast.parse(src)
    doc = _docstring_lines(tree)
    rel = path.relative_to(ROOT.parent)
    bad = []
    n = sum(1 for k in range(1, len(src.splitlines()) + 1) if k not in doc)
    if n > MODULE:
        bad.append(f"{rel}: module {n} lines > {MODULE}")
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef) and _size(node, doc) > CLASS:
            bad.append(f"{rel}:{node.lineno} class {node.name} {_size(node, doc)} lines > {CLASS}")
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _size(node, doc) > FUNCTION:
            bad.append(f"{rel}:{node.lineno} function {node.name} {_size(node, doc)} lines > {FUNCTION}")
    return bad


FILES = sorted(ROOT.rglob("*.py"))


def test_every_stviz_module_is_measured():
    assert len(FILES) > 40 and ROOT / "app" / "session.py" in FILES


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_sizes_within_the_rule(path):
    assert measure(path) == []


def test_the_measure_counts_what_it_should(tmp_path):
    """A 90-line function is caught, the same function is not when 20 of its
    lines are its docstring."""
    long = "def f():\n" + "".join(f"    x{k} = {k}\n" for k in range(90))
    p = tmp_path / "m.py"
    p.write_text(long)
    global ROOT
    old, ROOT = ROOT, tmp_path
    try:
        assert any("function f 91 lines" in b for b in measure(p))
        doc = '    """' + "\n" * 20 + '    """\n'
        p.write_text("def f():\n" + doc + "".join(f"    x{k} = {k}\n" for k in range(70)))
        assert measure(p) == []
    finally:
        ROOT = old
