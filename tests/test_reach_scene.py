"""An edit's reach in scenes, sessions and the review (issue 20 item 5), measured
on the raw UCY zara file (148 people; the issue's case: one drag moved 86 of
them rigidly by 3 m).

* one drag with a reach of 10 s and 5 m moves only individuals inside it, and
  everyone never inside keeps every frame bit for bit;
* [scene] reach and a constraint's own reach are read, replayed and saved
  (save, reopen: the same layer and the same positions bit for bit);
* bad reaches in a file are named by section and entry;
* the review's metrics say how far the edit reached, within the reach.
"""
from pathlib import Path

import numpy as np
import pytest

from solver.edit.reach import Spec, held_vertices
from solver.errors import StvizError
from solver.scene.document import load_scene
from solver.scene.measures import scene_metrics
from solver.scene.replay import run_scene
from stviz.app.session import Session

ZARA = (Path(__file__).resolve().parent.parent / "scenes" / "data" / "crowds_zara01.txt").as_posix()


def scene_file(tmp_path, head="", drag_extra="", name="z.toml"):
    p = tmp_path / name
    p.write_text(f"""[scene]
name = "zara raw"
sample_every = 2
{head}

[[clips]]
name = "zara"
source = "{ZARA}"
fps = 2.5

[[constraints]]
op = "drag"
agent = 61
sample = 200
by = [0.0, 3.0]
{drag_extra}
""")
    return p


def moved_individuals(ses, tol=1e-9):
    g = ses.graph
    return set(np.unique(g.vagent[np.abs(ses.editor.d) > tol]).tolist())


def test_one_drag_with_a_reach_moves_only_the_people_inside_it(tmp_path):
    free = Session.open(scene_file(tmp_path, name="a.toml"))
    held = Session.open(scene_file(tmp_path, drag_extra="reach = {seconds = 10, metres = 5}",
                                   name="b.toml"))
    g = held.graph
    assert len(moved_individuals(free)) > 50                   # the issue: most of the crowd slides
    out = held_vertices(g, held.editor.constraints)
    inside_people = set(np.unique(g.vagent[~out & (g.component == g.component[
        list(held.editor.constraints.points)[0]])]).tolist())
    moved = moved_individuals(held)
    assert 1 < len(moved) <= len(inside_people) < 20
    assert np.abs(held.editor.d[out]).max() <= 1e-9
    # everyone never inside keeps every frame of their trajectory, bit for bit
    before, after = held.timeline_before.motion(), held.motion()
    keep = [n for n in range(g.N) if n not in inside_people]
    a, b = before.positions[:, keep], after.positions[:, keep]
    assert np.array_equal(np.isnan(a), np.isnan(b)) and np.array_equal(a[~np.isnan(a)], b[~np.isnan(b)])


def test_the_scene_reach_is_every_constraints_default_and_replays(tmp_path):
    p = scene_file(tmp_path, head="reach = {seconds = 8, metres = 4}")
    scene = load_scene(p)
    assert scene.reach == Spec(8, 4)
    res = run_scene(scene)
    ses = Session.open(p)
    assert np.array_equal(res.stage.editor.positions, ses.positions)    # the replay is the session
    m = scene_metrics(res)["stages"][0]["reach"]
    assert 0 < m["seconds"] <= 8 + 1e-9 and 0 < m["metres"] <= 4 and m["individuals"] < 20
    # a constraint's own reach wins over the scene's
    own = run_scene(load_scene(scene_file(tmp_path, head="reach = {seconds = 8, metres = 4}",
                                          drag_extra="reach = {seconds = 2}", name="c.toml")))
    assert scene_metrics(own)["stages"][0]["reach"]["seconds"] <= 2 + 1e-9


def test_a_gestures_reach_is_saved_and_replayed(tmp_path):
    p = scene_file(tmp_path, drag_extra="reach = {seconds = 4}")    # (without, it reaches all its piece)
    ses = Session.open(p)
    g = ses.graph
    v = int(g.vertex(99, 300))
    ses.set_reach({"seconds": 6, "metres": 3})
    ses.end_drag({v: g.pos[v] + 2j})
    ses.set_reach(None)                                 # the next gesture reaches its piece
    w = int(g.vertex(33, 100))
    ses.set_constraints([("pin", w, None)])
    out = ses.save(tmp_path / "saved.toml")
    text = out.read_text()
    assert "reach" in text and "seconds = 6" in text
    again = Session.open(out)
    assert np.array_equal(again.positions, ses.positions)
    c = again.layer.point(99, int(g.sample_frames[300] + g.motion.frame0))
    assert c.reach == Spec(6, 3)
    # a reach changed on a held vertex re-solves it, one undo step
    before = ses.positions.copy()
    ses.set_reach({"seconds": 1, "metres": 1}, vertices=[v])
    assert not np.array_equal(before, ses.positions)
    ses.undo()
    assert np.array_equal(before, ses.positions)


@pytest.mark.parametrize("head,extra,where", [
    ("reach = {seconds = -1}", "", "[scene] reach"),
    ("reach = {metres = 0}", "", "[scene] reach"),
    ("reach = 10", "", "[scene] reach"),
    ("", "reach = {seconds = nan}", "constraints[0] reach"),
    ("", "reach = {minutes = 3}", "constraints[0] reach"),
    ("", "reach = {}", "constraints[0] reach"),
])
def test_a_bad_reach_in_a_file_is_named(tmp_path, head, extra, where):
    with pytest.raises(StvizError) as e:
        load_scene(scene_file(tmp_path, head=head, drag_extra=extra))
    assert where in str(e.value)


def test_no_reach_is_the_paper_solve(tmp_path):
    """Without a reach, and with one that covers the whole piece, the same numbers."""
    a = run_scene(load_scene(scene_file(tmp_path, name="a.toml")))
    b = run_scene(load_scene(scene_file(tmp_path, head="reach = {seconds = inf}", name="b.toml")))
    assert a.stage.editor.stats.mode == b.stage.editor.stats.mode != "reach"
    assert np.array_equal(a.stage.editor.positions, b.stage.editor.positions)


def test_a_gesture_without_reach_in_a_scene_with_one_is_saved_unlimited(tmp_path):
    ses = Session.open(scene_file(tmp_path, head="reach = {seconds = 3, metres = 2}"))
    g = ses.graph
    ses.set_reach(None)                         # 'n' off: this gesture reaches its whole piece
    v = int(g.vertex(99, 300))
    ses.end_drag({v: g.pos[v] + 1j})
    out = ses.save(tmp_path / "saved.toml")
    again = Session.open(out)
    assert again.layer[again.point_key(v)].reach == Spec()
    assert np.array_equal(again.positions, ses.positions)


def test_a_reach_survives_composition(tmp_path):
    """A split in time carries each constraint with its reach onto the new clips."""
    ses = Session.open(scene_file(tmp_path, drag_extra="reach = {seconds = 4, metres = 3}"))
    (key, c), = ses.layer.items()
    ses.apply_compose([{"op": "split_time", "clip": "zara", "frame": 300}])
    (key2, c2), = ses.layer.items()
    assert c2.reach == Spec(4, 3) and c2.frame == c.frame
    held = held_vertices(ses.graph, ses.editor.constraints)
    assert held.sum() > 0 and np.abs(ses.editor.d[held]).max() == 0


def test_a_general_constraints_reach_in_a_file(tmp_path):
    p = scene_file(tmp_path, drag_extra="""reach = {seconds = 4, metres = 3}

[[constraints]]
op = "velocity"
agent = 99
sample = 300
velocity = [1.0, 0.0]
reach = {seconds = 2, metres = 2}
""")
    res = run_scene(load_scene(p))
    ed, g = res.stage.editor, res.stage.graph
    assert ed.stats.mode == "reach" and ed.constraint_residual() < 1e-9
    held = held_vertices(g, ed.constraints)
    assert np.abs(ed.d[held]).max() <= 1e-9
    c = ed.constraints.general[0]
    assert ed.constraints.reach.general[c.key()] == Spec(2, 2)
    saved = Session.open(p).save(tmp_path / "again.toml")
    assert "reach = {seconds = 2.0, metres = 2.0}" in saved.read_text() or \
        "reach = {seconds = 2, metres = 2}" in saved.read_text()
