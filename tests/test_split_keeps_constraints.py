"""Composition carries the constraint layer: splitting a clip (in time, by
group), duplicating it or renaming it keeps every pin and drag on the
individual it held, in the clip that holds that individual's frame now
(issue 21: 'K' on bumping dropped all of them)."""
from pathlib import Path

import numpy as np
import pytest

from solver.scene.replay import run_scene
from solver.scene.document import load_scene
from stviz.session import Session
from stviz.view.commands import Commands

ROOT = Path(__file__).resolve().parents[1]
BUMPING = ROOT / "scenes" / "bumping.toml"


def held(ses):
    """{(kind, clip, the clip's own id, frame): value} of the live layer, and where
    the solve puts each of those vertices."""
    g = ses.graph
    tl = ses.timeline_before
    own = {str(t): (name, str(a)) for name, tids in tl.ids().items()
           for a, t in zip(tl.clip(name).motion.ids, tids)}
    out = {}
    for c in ses.layer.values():
        clip, a = own[str(c.agent)]
        v = ses.stage.resolver.vertex(c.agent, c.frame, "test")
        out[(c.kind, clip, a, c.frame)] = (c.value, complex(ses.editor.positions[v]))
    return out


def as_frames(h):
    return {(k, a, f): v for (k, _clip, a, f), v in h.items()}


@pytest.fixture(scope="module")
def bumping():
    return Session.open(BUMPING)


def test_split_in_time_keeps_every_constraint_in_its_half(tmp_path):
    ses = Session.open(BUMPING)
    before = held(ses)
    assert len(before) == 8
    cmd = Commands(ses)
    cmd.split_time(7)                                 # frame 210: pins at 0, drags at 420
    assert "dropped" not in cmd.message
    after = held(ses)
    assert as_frames(after).keys() == as_frames(before).keys()
    for (kind, clip, a, f), (value, z) in after.items():
        assert clip == ("bumping.1" if f < 210 else "bumping.2")
        v0, z0 = before[(kind, "bumping", a, f)]
        assert value == v0
        # the solve still meets them: pins where the source was, drags at their targets
        assert abs(z - z0) < 1e-6
    # undo restores the one clip and its layer, redo the split
    assert ses.undo()
    assert held(ses) == before and ses.timeline_before.names == ["bumping"]
    assert ses.redo()
    assert as_frames(held(ses)).keys() == as_frames(before).keys()
    # saved and replayed: the same constraints, met
    out = ses.save(tmp_path / "split.toml")
    res = run_scene(load_scene(out))
    assert len(res.stage.layer) == 8
    m = res.stage.motion()
    for (kind, clip, a, f), (value, z) in after.items():
        tid = dict(zip(res.composed.ids()[clip], res.composed.clip(clip).motion.ids))
        tid = next(t for t, own in tid.items() if str(own) == a)
        n = m.index_of(tid)
        assert abs(complex(*m.positions[f - m.frame0, n]) - z) < 1e-6


def test_a_constraint_at_the_cut_frame_holds_both_halves():
    ses = Session.open(BUMPING)
    g = ses.graph
    v = int(g.vid[7, 3])                              # plane 7 = frame 210
    ses.set_constraints([("pin", v, (1.5, -2.0))])
    Commands(ses).split_time(7)
    h = held(ses)
    at_cut = {k: val for k, val in h.items() if k[3] == 210}
    assert {k[1] for k in at_cut} == {"bumping.1", "bumping.2"}
    assert all(val[0] == (1.5, -2.0) and abs(val[1] - complex(1.5, -2.0)) < 1e-6
               for val in at_cut.values())
    assert len(h) == 10                               # 8 + the pin on both sides


def test_split_in_time_of_a_picked_clip_at_another_frame():
    ses = Session.open(BUMPING)
    before = held(ses)
    cmd = Commands(ses)
    cmd.sel.picked = int(ses.graph.vid[3, 0])
    cmd.split_time(3)                                 # frame 90
    cmd.split_time(11)                                # the second half again, at frame 330
    assert ses.timeline_before.names == ["bumping.1", "bumping.2.1", "bumping.2.2"]
    after = held(ses)
    assert as_frames(after).keys() == as_frames(before).keys()
    assert {k[1] for k in after if k[3] == 420} == {"bumping.2.2"}


def test_split_group_duplicate_and_rename_keep_them():
    ses = Session.open(BUMPING)
    before = held(ses)
    cmd = Commands(ses)
    g = ses.graph
    group = [n for n, a in enumerate(g.ids) if int(a) <= 15]       # the first group
    cmd.sel.vertices = {int(v) for n in group for v in g.vid[:, n] if v >= 0}
    cmd.split_group()
    assert "dropped" not in cmd.message
    after = held(ses)
    assert as_frames(after) == {k: v for k, v in as_frames(after).items()}
    assert as_frames(after).keys() == as_frames(before).keys()
    assert {k[1] for k in after if int(k[2]) <= 15} == {"bumping.1"}
    assert {k[1] for k in after if int(k[2]) > 15} == {"bumping.2"}
    # a duplicate makes the ids clash (prefixed): the constraints stay on the source
    cmd.sel.clear()
    cmd.sel.picked = int(ses.graph.vid[0, 0])
    note = ses.apply_compose([{"op": "duplicate", "clip": "bumping.1", "name": "copy"},
                              {"op": "rename", "clip": "bumping.2", "name": "other"}])
    assert note == ""
    h = held(ses)
    assert as_frames(h).keys() == as_frames(before).keys()
    assert "copy" not in {k[1] for k in h} and "other" in {k[1] for k in h}


def test_removing_a_clip_says_how_many_constraints_went():
    ses = Session.open(BUMPING)
    Commands(ses).split_time(7)
    note = ses.apply_compose([{"op": "remove", "clip": "bumping.2"}])
    assert "4 constraints dropped" in note              # the drags at frame 420
    assert len(held(ses)) == 4
    ses.undo()
    assert len(held(ses)) == 8
