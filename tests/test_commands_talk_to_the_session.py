"""Outside stviz/app nothing in stviz reaches through the session to its editor
(issue 18; `stviz demo` read `ses.editor`): measured with ast over every module,
and the session answers what demo read there (the constraint residual)."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from solver.dev.synth import marching_group
from stviz.app.session import Session

ROOT = Path(__file__).resolve().parents[1] / "stviz"
FILES = sorted(p for p in ROOT.rglob("*.py") if (ROOT / "app") not in p.parents)


def editor_reaches(path: Path) -> list[str]:
    return [f"{path.name}:{node.lineno}" for node in ast.walk(ast.parse(path.read_text("utf-8")))
            if isinstance(node, ast.Attribute) and node.attr == "editor"]


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_outside_the_app_reads_session_editor(path):
    assert editor_reaches(path) == []


def test_the_check_sees_a_reach(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("def f(ses):\n    return ses.editor.constraint_residual()\n")
    assert editor_reaches(p) == ["m.py:2"]


def test_the_session_reports_the_constraint_residual():
    ses = Session.for_motion(marching_group(6, 61, fps=10, path="s"), sample_every=3)
    g = ses.graph
    p, d = int(g.vid[0, 0]), int(g.vid[-1, 1])
    assert ses.constraint_residual() == 0.0                     # nothing to hold
    ses.set_constraints([("pin", p, None), ("drag", d, (4.0, 1.0))])
    assert ses.constraint_residual() < 1e-9                     # an exact solve holds them
    assert np.isclose(ses.positions[d], 4 + 1j)
    ses.drag_to({d: 9 + 9j}, preview=True)                      # the largest violation, at least
    assert ses.constraint_residual() >= abs(ses.positions[d] - (9 + 9j)) - 1e-12   # this one's
    ses.end_drag({d: 9 + 9j})
    assert ses.constraint_residual() < 1e-9 and np.isclose(ses.positions[d], 9 + 9j)
