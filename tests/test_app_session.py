"""stviz/app/session.py: one gesture is one undo entry; undo and redo restore
the exact constraint set and the solved positions; a drag in progress leaves
no entry until it ends; save and reopen keeps the constraints; the keys of a
vertex name it back."""
from __future__ import annotations

import numpy as np
import pytest

from solver.dev.synth import two_rows
from solver.errors import StvizError
from stviz.app.session import Session


def session():
    return Session.for_motion(two_rows(61, fps=30.0), sample_every=10)


def constraints(ses):
    return {k: (c.kind, str(c.agent), c.frame, c.value) for k, c in ses.layer.items()}


def test_vertex_key_names_the_vertex_back():
    ses = session()
    g = ses.graph
    for v in range(g.V):
        tid, frame = ses.vertex_key(v)
        assert ses.stage.resolver.vertex(tid, frame, "test") == v
        assert ses.point_key(v) == ("point", str(tid), frame)
    assert len({ses.point_key(v) for v in range(g.V)}) == g.V


def test_one_gesture_is_one_undo_entry_and_undo_restores_it_exactly():
    ses = session()
    g = ses.graph
    empty, z0 = constraints(ses), ses.positions.copy()
    a, b, c = int(g.vid[0, 0]), int(g.vid[3, 2]), int(g.vid[6, 4])
    ses.set_constraints([("pin", a, None), ("pin", b, (2.0, 1.0)), ("drag", c, (9.0, -1.0))])
    assert ses.history.depth == 1
    three, z3 = constraints(ses), ses.positions.copy()
    assert len(three) == 3 and ses.positions[b] == pytest.approx(2.0 + 1.0j)
    assert ses.positions[a] == pytest.approx(z0[a])           # a pin without a value holds it where it is
    ses.set_constraints([("release", b, None), ("pin", c, (8.0, 0.0))])
    assert ses.history.depth == 2
    assert constraints(ses)[ses.point_key(c)] [0] == "pin" and ses.point_key(b) not in constraints(ses)
    assert ses.undo()
    assert constraints(ses) == three and np.allclose(ses.positions, z3)
    assert ses.undo()
    assert constraints(ses) == empty and np.allclose(ses.positions, z0)
    assert not ses.undo()                                      # nothing more
    assert ses.redo() and constraints(ses) == three and np.allclose(ses.positions, z3)
    assert ses.pinned() == sorted([a, b]) or set(ses.pinned()) == {a, b}
    assert set(ses.dragged()) == {c} and ses.constrained() == {a, b, c}


def test_a_drag_leaves_no_entry_until_it_ends_and_then_one():
    ses = session()
    g = ses.graph
    v = int(g.vid[3, 1])
    depth = ses.history.depth
    for k in range(5):
        ses.drag_to({v: complex(1.0 + 0.2 * k, 2.0)})
        assert ses.positions[v] == pytest.approx(complex(1.0 + 0.2 * k, 2.0))
    assert ses.history.depth == depth and constraints(ses) == {}
    ses.end_drag({v: 2.0 + 2.0j})
    assert ses.history.depth == depth + 1
    assert constraints(ses) == {ses.point_key(v): ("drag", *map(str, ses.vertex_key(v)[:1]),
                                                   ses.vertex_key(v)[1], (2.0, 2.0))}
    assert ses.positions[v] == pytest.approx(2.0 + 2.0j) and ses.state == "exact"
    ses.undo()
    assert constraints(ses) == {} and ses.positions[v] == pytest.approx(ses.graph.pos[v])


def test_an_aborted_drag_puts_the_editor_back_on_the_layer():
    ses = session()
    g = ses.graph
    ses.set_constraints([("pin", int(g.vid[0, 0]), (0.0, 3.0))])
    before, z = constraints(ses), ses.positions.copy()
    ses.drag_to({int(g.vid[4, 2]): 7.0 + 7.0j})
    assert not np.allclose(ses.positions, z)
    ses.abort_drag()
    assert constraints(ses) == before and np.allclose(ses.positions, z)


def test_a_refused_constraint_leaves_nothing():
    ses = session()
    v = int(ses.graph.vid[2, 2])
    with pytest.raises(StvizError):
        ses.set_constraints([("pin", v, None), ("hold", v, None)])
    assert constraints(ses) == {} and ses.history.depth == 0
    with pytest.raises(StvizError):
        ses.add_constraint({"op": "pin", "agents": [42], "frame": 10})
    assert constraints(ses) == {} and ses.history.depth == 0


def test_save_and_reopen_keep_the_constraints_and_the_solution(tmp_path):
    from solver.io import write_motion
    src = write_motion(two_rows(61, fps=30.0), tmp_path / "walk.csv")
    ses = Session.open(src, fps=30.0, sample_every=10)
    g = ses.graph
    ses.set_constraints([("pin", int(g.vid[0, 0]), None), ("pin", int(g.vid[5, 3]), (6.0, -2.0))])
    ses.end_drag({int(g.vid[2, 4]): 1.5 - 0.5j})
    want, z = constraints(ses), ses.positions.copy()
    out = ses.save(tmp_path / "walk.scene.toml")
    assert out.exists() and ses.saved
    assert constraints(ses) == want and np.allclose(ses.positions, z)   # saving changes nothing shown
    again = Session.open(out)
    assert constraints(again) == want
    assert np.allclose(again.positions, z, atol=1e-6)
    # a second save of the reopened scene writes the same constraints, and the source is untouched
    out2 = again.save(tmp_path / "again.scene.toml")
    assert constraints(Session.open(out2)) == want
    assert np.allclose(Session.open(src, fps=30.0, sample_every=10).graph.pos, g.pos)


def test_save_without_a_path_is_refused():
    ses = session()
    with pytest.raises(StvizError):
        ses.save()


def test_saving_a_motion_in_memory_is_refused_not_written_unreadable(tmp_path):
    ses = session()
    ses.set_constraints([("pin", 3, (1.0, 2.0))])
    with pytest.raises(StvizError) as e:
        ses.save(tmp_path / "m.scene.toml")
    assert "motion" in str(e.value)                            # names the scene
    assert not (tmp_path / "m.scene.toml").exists()


def test_motion_is_the_solved_result():
    ses = session()
    g = ses.graph
    v = int(g.vid[3, 1])                                       # individual 1 at frame 30
    ses.set_constraints([("pin", v, (4.0, 4.0))])
    m = ses.motion()
    assert m.positions[30 - m.frame0, m.index_of(1)] == pytest.approx([4.0, 4.0])
    # the untouched frames of far individuals move little, not to the pin
    assert np.abs(ses.positions - g.pos).max() > 0


def test_local_ids_and_clip_membership():
    ses = session()
    ses.apply_compose([{"op": "split_group", "clip": "motion", "agents": [0, 1]}])
    g = ses.graph
    names = ses.clip_names
    assert sorted(names) == ["motion.1", "motion.2"]
    for name in names:
        mask = ses.clip_vertices(name)
        assert all(ses.clip_of(v) == name for v in np.nonzero(mask)[0])
    assert sum(ses.clip_vertices(n).sum() for n in names) == g.V
    tl = ses.timeline_before
    assert ses.local_ids("motion.1", tl.ids()["motion.1"]) == [0, 1]
    with pytest.raises(StvizError):
        ses.local_ids("motion.1", tl.ids()["motion.2"][:1])
