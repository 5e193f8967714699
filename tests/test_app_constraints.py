"""stviz.app.constraints: the session hands its editor one Constraints value per
change (issue 18: it used to clear the editor and re-add every constraint).
Measured: the value equals what re-adding one by one gave (same structure,
targets, kinds and rows, in the same order); a change calls
Editor.set_constraints once and never pin/drag/clear; errors still name the
constraint."""
from __future__ import annotations

import numpy as np
import pytest

from solver import Editor
from solver.errors import StvizError
from solver.scene.layer import Constraint, Layer, constrain
from solver.dev.synth import marching_group
from stviz.app.constraints import constraints_of
from stviz.app.session import Session


@pytest.fixture
def ses():
    s = Session.for_motion(marching_group(8, 61, fps=10, path="s"), sample_every=3)
    g = s.graph
    s.set_constraints([("pin", int(g.vid[0, 0]), None), ("drag", int(g.vid[-1, 1]), (2.0, 3.0))])
    f = int(g.sample_frames[4])
    s.add_constraint({"op": "velocity", "agent": str(g.ids[2]), "frame": f, "velocity": [1.2, 0.1]})
    s.add_constraint({"op": "relative", "agent": str(g.ids[3]), "other": str(g.ids[4]), "frame": f})
    s.add_constraint({"op": "line", "agent": str(g.ids[5]), "frame": f, "point": [0, 0],
                      "direction": [1, 1]})
    return s


def test_the_value_is_what_adding_one_by_one_gave(ses):
    ed = Editor(ses.graph)
    constrain(ed, ses.layer, ses.stage.resolver)
    one_by_one = ed.constraints
    bulk = constraints_of(ses.layer, ses.stage.resolver)
    assert bulk.same(one_by_one) and bulk.key == one_by_one.key
    assert list(bulk.points.items()) == list(one_by_one.points.items())
    assert [c.label for c in bulk.general] == [c.label for c in one_by_one.general]
    assert all(np.array_equal(a.coeffs, b.coeffs) for a, b in zip(bulk.general, one_by_one.general))
    assert len(bulk.general) == 3 and len(bulk.points) == 2


def test_a_change_hands_the_editor_one_value(ses, monkeypatch):
    calls = []
    for name in ("set_constraints", "pin", "drag", "release", "clear", "constrain_velocity",
                 "constrain_relative", "constrain_line"):
        real = getattr(Editor, name)
        monkeypatch.setattr(Editor, name, lambda self, *a, _n=name, _r=real, **k:
                            calls.append(_n) or _r(self, *a, **k))
    g = ses.graph
    ses.set_constraints([("pin", int(v), None) for v in g.vid[2] if v >= 0])
    assert calls == ["set_constraints"]
    calls.clear()
    ses.undo()
    ses.redo()
    assert calls == ["set_constraints", "set_constraints"]


def test_an_unplaceable_constraint_is_named(ses):
    g = ses.graph
    layer = Layer(ses.layer)
    tid, frame = ses.vertex_key(int(g.vid[1, 0]))
    layer.put(Constraint("drag", tid, frame, (float("inf"), 0.0), None))
    with pytest.raises(StvizError, match=f"drag of individual {tid}"):
        constraints_of(layer, ses.stage.resolver)
    # the same relative constraint again with another offset replaces it (one key)
    f = int(g.sample_frames[4])
    ses.add_constraint({"op": "relative", "agent": str(g.ids[3]), "other": str(g.ids[4]),
                        "frame": f, "offset": [5.0, 5.0]})
    rel = [c for c in ses.editor.constraints.general if "relative" in c.label]
    assert len(ses.editor.constraints.general) == 3 and len(rel) == 1
    assert np.allclose(rel[0].rhs, [5.0, 5.0]) or np.allclose(rel[0].rhs, [-5.0, -5.0])
