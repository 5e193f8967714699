"""stviz.app.undo: one immutable undo history whose steps hold only what a change
replaced.  Measured: a gesture is one entry; undo and redo give back exactly
the state before and after it; the history's memory grows with the changes,
not with the number of constraints times the changes (issue 18)."""
from __future__ import annotations

import gc
import sys

import numpy as np
import pytest

from solver.scene.layer import Layer
from solver.dev.synth import marching_group
from stviz.app.session import Session
from stviz.app.undo import History, Step


def session(n_agents=40, frames=121):
    return Session.for_motion(marching_group(n_agents, frames, fps=10, path="s"), sample_every=3)


def state(ses):
    """What undo promises to give back, compared exactly."""
    return (dict(ses.layer), [dict(e) for e in ses.operations], ses.positions.copy(),
            sorted(ses.pinned()), sorted(ses.dragged()), ses.stage)


def same(a, b):
    return a[0] == b[0] and a[1] == b[1] and np.array_equal(a[2], b[2]) and a[3:] == b[3:]


# -- the History value ------------------------------------------------------------------------
def test_a_history_is_a_value_shared_below_the_top():
    h0 = History()
    h1 = h0.push(Step({"n": 1}))
    h2 = h1.push(Step({"n": 2}))
    top, h3 = h2.pop_undo()
    assert (h0.depth, h1.depth, h2.depth, h3.depth) == (0, 1, 2, 1)
    assert top.fields["n"] == 2 and h3.undo is h1.undo              # shared, not copied
    h4 = h3.push_redo(top)
    assert h4.redo_depth == 1 and h3.redo_depth == 0                 # h3 unchanged
    assert h4.push(Step({"n": 3})).redo_depth == 0                   # a new change forgets redo
    with pytest.raises(IndexError):
        History().pop_undo()
    with pytest.raises(IndexError):
        History().pop_redo()
    with pytest.raises(TypeError):
        top.fields["n"] = 5                                          # steps are read-only


# -- a gesture is one entry ---------------------------------------------------------------------
def test_each_gesture_is_one_undo_entry():
    ses = session()
    g = ses.graph
    first = [int(v) for v in g.vid[0] if v >= 0]
    ses.set_constraints([("pin", v, None) for v in first])          # 40 pins: one gesture
    assert ses.history.depth == 1
    last = int(g.vid[-1, 3])
    ses.drag_to({last: g.pos[last] + 0.5j}, preview=True)           # moves are not entries
    ses.drag_to({last: g.pos[last] + 1j}, preview=True)
    assert ses.history.depth == 1
    ses.end_drag({last: g.pos[last] + 1j})
    assert ses.history.depth == 2
    ses.set_constraints([("release", v, None) for v in first[:5]])
    assert ses.history.depth == 3


def test_undo_and_redo_restore_exactly_through_mixed_gestures():
    ses = session()
    g = ses.graph
    seen = [state(ses)]
    first = [int(v) for v in g.vid[0] if v >= 0]
    mid = [int(v) for v in g.vid[g.T // 2] if v >= 0]
    last = [int(v) for v in g.vid[-1] if v >= 0]
    ses.set_constraints([("pin", v, None) for v in first])
    seen.append(state(ses))
    ses.end_drag({last[2]: g.pos[last[2]] + 2j, last[3]: g.pos[last[3]] + 2j})
    seen.append(state(ses))
    ses.end_drag({last[2]: g.pos[last[2]] - 1})                     # re-drag one of them
    seen.append(state(ses))
    ses.set_constraints([("release", first[0], None), ("pin", mid[4], (1.0, 2.0))])
    seen.append(state(ses))
    ses.add_constraint({"op": "velocity", "agent": str(g.ids[7]), "frame": int(g.sample_frames[2]),
                        "velocity": [1.5, 0.0]})
    seen.append(state(ses))
    for k in range(len(seen) - 1, 0, -1):
        assert same(state(ses), seen[k])
        assert ses.undo()
    assert same(state(ses), seen[0]) and not ses.undo()
    for k in range(1, len(seen)):
        assert ses.redo() and same(state(ses), seen[k])
    assert not ses.redo()
    ses.undo(); ses.undo()
    ses.set_constraints([("pin", mid[0], None)])                      # a new change: redo gone
    assert not ses.redo()
    ses.undo()
    assert same(state(ses), seen[-3])


def test_undo_crosses_a_composition_and_a_save(tmp_path):
    from solver.io import write_csv
    src = tmp_path / "walk.csv"                       # a saved scene must name a file to reopen
    write_csv(marching_group(40, 121, fps=10, path="s"), src)
    ses = Session.open(src, fps=10, sample_every=3)
    g = ses.graph
    ses.set_constraints([("pin", int(g.vid[0, 0]), None), ("drag", int(g.vid[-1, 1]), (3.0, 4.0))])
    before = state(ses)
    ses.apply_compose([{"op": "split_time", "clip": "walk", "frame": 60}])
    after = state(ses)
    assert len(ses.clip_names) == 2
    ses.save(tmp_path / "s.scene.toml")
    v = int(ses.graph.vid[-1, 2])
    ses.set_constraints([("pin", v, None)])
    ses.undo()
    assert dict(ses.layer).keys() == after[0].keys()
    ses.undo()
    assert same(state(ses), before) and len(ses.clip_names) == 1
    ses.redo()
    assert len(ses.clip_names) == 2 and dict(ses.layer).keys() == after[0].keys()


def test_a_refused_gesture_leaves_no_entry_and_nothing_changed():
    ses = session()
    v = int(ses.graph.vid[0, 0])
    ses.set_constraints([("pin", v, None)])
    before, depth = state(ses), ses.history.depth
    with pytest.raises(Exception):
        ses.set_constraints([("pin", int(ses.graph.vid[0, 1]), None), ("glue", v, None)])
    assert ses.history.depth == depth and same(state(ses), before)
    with pytest.raises(Exception):
        ses.set_constraints([("drag", v, (float("nan"), 0.0))])
    assert ses.history.depth == depth and same(state(ses), before)


# -- memory: O(changes) ---------------------------------------------------------------------------
def _retained(history) -> int:
    """Bytes of the containers the history holds that the live session does not:
    every object reachable from the history's steps, stopping at objects the
    live state also reaches (the stage, the current constraints)."""
    seen, size = set(), 0
    todo = [history]
    while todo:
        o = todo.pop()
        if id(o) in seen or isinstance(o, (type, type(sys))):
            continue
        seen.add(id(o))
        size += sys.getsizeof(o)
        if type(o).__name__ in ("Stage", "Session", "Editor", "MotionGraph", "Timeline"):
            continue                                              # shared with the live state
        todo.extend(gc.get_referents(o))
    return size


@pytest.mark.parametrize("pins", [400])
def test_undo_memory_grows_with_the_changes_not_with_the_constraints(pins):
    """400 pins, then 50 drags: the 50 drag steps cost about what 50 drags cost
    with 10 pins, not 50 copies of 400 constraints."""
    grown = {}
    for n in (10, pins):
        ses = Session.for_motion(marching_group(n, 21, fps=10, path="line"), sample_every=10)
        g = ses.graph
        ses.set_constraints([("pin", int(v), None) for v in g.vid[0] if v >= 0])
        assert len(ses.layer) == n and ses.history.depth == 1
        base = _retained(ses.history)
        for k in range(50):
            v = int(g.vid[-1, k % 10])
            ses.end_drag({v: g.pos[v] + (k + 1) * 0.01j})
        assert ses.history.depth == 51
        grown[n] = _retained(ses.history) - base
    assert grown[pins] < 1.5 * grown[10], grown
    # and in absolute terms: far below one copy of the layer per step
    one_layer = sys.getsizeof(dict.fromkeys(range(pins)))
    assert grown[pins] < 50 * one_layer / 4, (grown, one_layer)


def test_steps_never_copy_the_layer():
    """A point step holds the touched keys only; a whole-layer step holds the
    replaced layer object itself, which is not the live one."""
    ses = session()
    g = ses.graph
    ses.set_constraints([("pin", int(v), None) for v in g.vid[0] if v >= 0])
    ses.end_drag({int(g.vid[-1, 0]): 1 + 1j})
    top = next(ses.history.steps())
    assert top.layer is None and len(top.points) == 1
    old = ses.layer
    ses.apply_compose([{"op": "rename", "clip": "motion", "name": "walk"}])
    top = next(ses.history.steps())
    assert top.layer is old and ses.layer is not old and isinstance(top.layer, Layer)


def test_undo_and_redo_across_a_save_restore_consistent_state(tmp_path):
    """Saving re-reads the layer from what it wrote (new entries, new origins);
    undoing a gesture made before the save gives back the state before it,
    and saving again writes exactly that."""
    from solver.io import write_csv
    src = tmp_path / "walk.csv"
    write_csv(marching_group(8, 61, fps=10, path="s"), src)
    ses = Session.open(src, fps=10)
    g = ses.graph
    a, b = int(g.vid[0, 0]), int(g.vid[-1, 1])
    ses.set_constraints([("pin", a, None)])
    s0 = state(ses)
    ses.set_constraints([("drag", b, (3.0, 1.0))])
    s1 = state(ses)
    ses.save(tmp_path / "one.scene.toml")
    ses.undo()
    assert same(state(ses), s0) or (dict(ses.layer).keys() == s0[0].keys() and ses.operations == s0[1])
    again = ses.save(tmp_path / "two.scene.toml")
    reopened = Session.open(again)
    assert sorted(reopened.layer) == sorted(s0[0])
    assert np.allclose(reopened.positions, s0[2])
    ses.redo()
    assert dict(ses.layer).keys() == s1[0].keys() and np.allclose(ses.positions, s1[2])
    ses.undo(); ses.undo()
    assert len(ses.layer) == 0 and not ses.undo()
    # undone, saved, then redone
    ses.redo()
    ses.save(tmp_path / "three.scene.toml")
    assert ses.redo() and sorted(ses.layer) == sorted(s1[0])
    assert sorted(Session.open(ses.save(tmp_path / "four.scene.toml")).layer) == sorted(s1[0])
