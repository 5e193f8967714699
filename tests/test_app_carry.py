"""stviz/app/carry.py: a constraint carried across a recomposition lands on
the same individual and frame (in the clip that holds them now); what
composition cannot say (merge) matches by id; what is gone is counted."""
from __future__ import annotations

import numpy as np
import pytest

from solver.dev.synth import two_rows
from solver.scene.layer import entries_of, resolve
from stviz.app.carry import Carry
from stviz.app.session import Session


def session():
    return Session.for_motion(two_rows(61, fps=30.0), sample_every=10)    # planes at frames 0, 10, ..., 60


def _carry(ses, ops):
    return Carry(ses.stage.resolver, ses.timeline_before, ops)


@pytest.mark.parametrize("op,frame,want", [
    ({"op": "rename", "clip": "motion", "name": "walk"}, 20, ["walk"]),
    ({"op": "split_time", "clip": "motion", "frame": 30}, 20, ["motion.1"]),
    ({"op": "split_time", "clip": "motion", "frame": 30}, 40, ["motion.2"]),
    ({"op": "split_time", "clip": "motion", "frame": 30}, 30, ["motion.1", "motion.2"]),  # the cut: both halves
    ({"op": "split_group", "clip": "motion", "agents": [0, 1]}, 20, ["motion.2"]),
    ({"op": "duplicate", "clip": "motion", "name": "copy"}, 20, ["motion"]),              # stays on the original
])
def test_targets_keep_the_individual_and_the_frame(op, frame, want):
    ses = session()
    c = _carry(ses, [op])
    out = c.targets(2, frame)
    assert [clip for clip, *_ in out] == want
    for clip, local, tid, f in out:
        assert local == 2 and f == frame
        tl = c.tls[-1]
        assert dict(zip(tl.ids()[clip], tl.clip(clip).motion.ids))[tid] == 2   # the new id names individual 2


def test_targets_through_several_ops_compose():
    ses = session()
    ops = [{"op": "split_time", "clip": "motion", "frame": 30},
           {"op": "rename", "clip": "motion.2", "name": "later"}]
    c = _carry(ses, ops)
    assert [(clip, f) for clip, _l, _t, f in c.targets(4, 50)] == [("later", 50)]
    assert [(clip, f) for clip, _l, _t, f in c.targets(4, 10)] == [("motion.1", 10)]


def test_an_unknown_individual_has_no_target():
    c = _carry(session(), [{"op": "rename", "clip": "motion", "name": "w"}])
    assert c.targets(99, 20) is None
    assert c.targets("2 ", 20) is None


def test_a_merge_is_not_mapped_and_matches_by_id():
    ses = session()
    ses.apply_compose([{"op": "split_group", "clip": "motion", "agents": [0, 1]}])
    g = ses.graph
    ses.set_constraints([("pin", int(g.vid[2, 3]), (1.0, 2.0))])
    (entry,) = entries_of(ses.layer, ses.entries)
    c = _carry(ses, [{"op": "merge", "clips": ["motion.1", "motion.2"], "name": "all"}])
    assert c.mapped(entry) is None
    before = {(k.kind, k.frame, k.value) for k in ses.layer.values()}
    assert ses.apply_compose([{"op": "merge", "clips": ["motion.1", "motion.2"], "name": "all"}]) == ""
    assert {(k.kind, k.frame, k.value) for k in ses.layer.values()} == before
    (c,) = ses.layer.values()
    w = ses.stage.resolver.vertex(c.agent, c.frame, "test")
    assert ses.positions[w] == pytest.approx(1.0 + 2.0j)


def test_a_carried_pin_lands_on_the_same_individual_and_frame_and_holds():
    ses = session()
    g = ses.graph
    pin, drag = int(g.vid[4, 3]), int(g.vid[1, 0])            # individual 3 at frame 40, 0 at 10
    ses.set_constraints([("pin", pin, (5.0, 2.0)), ("drag", drag, (0.5, 1.5))])
    note = ses.apply_compose([{"op": "split_time", "clip": "motion", "frame": 30}])
    assert note == ""                                          # nothing dropped
    g = ses.graph
    clips = np.asarray(g.motion.clip, dtype=object)
    seen = {}
    for c in ses.layer.values():
        w = ses.stage.resolver.vertex(c.agent, c.frame, "test")
        n = int(g.vagent[w])
        local = ses.local_ids(clips[n], [g.ids[n]])[0]
        seen[c.kind] = (clips[n], local, int(g.sample_frames[g.vsample[w]] + g.motion.frame0), w)
    assert seen["pin"][:3] == ("motion.2", 3, 40) and seen["drag"][:3] == ("motion.1", 0, 10)
    assert ses.positions[seen["pin"][3]] == pytest.approx(5.0 + 2.0j)   # the solve still holds it there
    assert ses.positions[seen["drag"][3]] == pytest.approx(0.5 + 1.5j)


def test_entry_counts_what_is_gone():
    ses = session()
    g = ses.graph
    ses.set_constraints([("pin", int(g.vid[4, 3]), (5.0, 2.0)), ("pin", int(g.vid[1, 0]), None)])
    ses.apply_compose([{"op": "split_time", "clip": "motion", "frame": 30}])
    before = len(ses.layer)
    note = ses.apply_compose([{"op": "remove", "clip": "motion.2"}])
    assert len(ses.layer) == before - 1
    assert "1" in note                                        # says how many were dropped
    (c,) = ses.layer.values()
    assert c.frame == 10


def test_an_entry_carried_unchanged_is_kept_as_written():
    ses = session()
    ses.set_constraints([("pin", int(ses.graph.vid[2, 1]), (0.0, 0.0))])
    (e,) = entries_of(ses.layer, ses.entries)
    c = _carry(ses, [{"op": "move", "clip": "motion", "by": [0.0, 0.0]}])
    new = ses.stage.resolver                                   # same ids, same frames
    out, lost = c.entry(e, new)
    assert lost == 0 and out == [e]
    assert set(resolve(out, new)) == set(ses.layer)
