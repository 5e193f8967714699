"""The window and the 3D scene talk to the session, never to the solver's editor
behind it (issue 18: 18 call sites reached through `session.editor.` for a
string-keyed stats["state"]).  Measured with ast: no attribute `.editor` and no
`stats[...]` in stviz/view, stviz/spacetime and the drawing modules, and the
session answers what they used to read from the editor."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from solver.dev.synth import marching_group
from stviz.app.session import Session

ROOT = Path(__file__).resolve().parents[1] / "stviz"
FILES = sorted([*(ROOT / "view").rglob("*.py"), *(ROOT / "spacetime").rglob("*.py"),
                ROOT / "shot.py", ROOT / "movie.py", ROOT / "vtk_export.py"])


def reaches(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text("utf-8"))):
        if isinstance(node, ast.Attribute) and node.attr in ("editor", "stats"):
            out.append(f"{path.name}:{node.lineno} .{node.attr}")
    return out


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_reach_through_the_session(path):
    assert reaches(path) == []


def test_the_check_sees_a_reach(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("def f(self):\n    return self.session.editor.stats['state']\n")
    assert reaches(p) == ["m.py:2 .stats", "m.py:2 .editor"] or len(reaches(p)) == 2


def test_the_session_answers_what_the_view_reads():
    ses = Session.for_motion(marching_group(6, 61, fps=10, path="s"), sample_every=3)
    g = ses.graph
    p, d = int(g.vid[0, 0]), int(g.vid[-1, 1])
    ses.set_constraints([("pin", p, None), ("drag", d, (4.0, 1.0))])
    ed = ses.stage.editor
    assert ses.pinned() == [p] and ses.dragged() == [d] and ses.constrained() == {p, d}
    assert ses.n_constraints == 2 and ses.state == "exact" == ed.stats.state
    assert ses.solve_stats is ed.stats and ses.solve_stats.mode in ("schur", "eliminate")
    assert np.array_equal(ses.positions, ed.positions) and np.isclose(ses.positions[d], 4 + 1j)
