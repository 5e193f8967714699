"""Size limits of the package's layout: no module over 500 lines, no class
over 300, no function over 80 (docstrings excluded), walked with ast.

The limits are measured on the source, so a module that grows past one fails
here, naming the file, the definition and its size.  PACKAGES lists what is
held to them; stviz/ is to join later.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ["solver"]
MAX_MODULE, MAX_CLASS, MAX_FUNCTION = 500, 300, 80


def _docstring_lines(node) -> int:
    """Lines of the docstring that opens `node`'s body (0 without one)."""
    body = getattr(node, "body", None)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        return body[0].end_lineno - body[0].lineno + 1
    return 0


def _docstrings_within(node) -> int:
    """Lines of every docstring inside `node` (its own and its definitions')."""
    return sum(_docstring_lines(n) for n in ast.walk(node)
               if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)))


def sizes(path: Path):
    """(what, name, lines without docstrings) for the module and each of its
    classes and functions (nested ones too)."""
    text = path.read_text()
    tree = ast.parse(text)
    lines = len(text.splitlines()) - _docstrings_within(tree)
    yield "module", str(path.relative_to(ROOT)), lines
    for node in ast.walk(tree):
        if isinstance(node, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1 - _docstrings_within(node)
            what = "class" if isinstance(node, ast.ClassDef) else "function"
            yield what, f"{path.relative_to(ROOT)}:{node.lineno} {node.name}", n


def too_big(package: str) -> list:
    limit = {"module": MAX_MODULE, "class": MAX_CLASS, "function": MAX_FUNCTION}
    return [f"{what} {name}: {n} lines (limit {limit[what]})"
            for path in sorted((ROOT / package).rglob("*.py"))
            for what, name, n in sizes(path) if n > limit[what]]


@pytest.mark.parametrize("package", PACKAGES)
def test_no_definition_over_its_limit(package):
    assert too_big(package) == []


def test_the_measure_counts_code_and_not_docstrings(tmp_path, monkeypatch):
    """A function of 81 code lines fails, one of 80 with a long docstring passes."""
    body = "".join(f"    x{i} = {i}\n" for i in range(80))
    doc = '    """' + "\n" * 200 + '    """\n'
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "ok.py").write_text("def f():\n" + doc + body[:-len("    x79 = 79\n")])
    (pkg / "big.py").write_text("def g():\n" + body)
    monkeypatch.setattr(__import__(__name__), "ROOT", tmp_path)
    assert [m.split(":")[0] for m in too_big("pkg")] == ["function pkg/big.py"]
