"""stviz.view.commands: what the editor's keys do on the session, headless (no
VTK).  Each command's effect on the session and the selection is measured,
and its return value (True only when the graph changed)."""
from __future__ import annotations

import numpy as np
import pytest

from solver.dev.synth import marching_group
from solver.errors import StvizError
from stviz.app.session import Session
from stviz.view.commands import DUPLICATE_GAP, Commands, Selection


@pytest.fixture
def cmd():
    ses = Session.for_motion(marching_group(4, 41, fps=10, path="s", spacing=2.0), sample_every=10)
    return Commands(ses, Selection())


def test_selection_targets_the_selected_then_the_picked_else_refuses():
    s = Selection()
    with pytest.raises(StvizError, match="pick a vertex first"):
        s.targets()
    s.picked = 5
    assert s.targets() == [5]
    s.vertices = {9, 2}
    assert s.targets() == [2, 9]
    s.clear()
    assert s.picked is None and s.vertices == set()


def test_p_pins_where_drawn_and_again_unpins(cmd):
    ses = cmd.session
    cmd.sel.vertices = {0, 3}
    drawn = ses.positions.copy()
    drawn[3] += 0.5 + 0.25j                      # pinned where drawn, not where solved
    assert cmd.toggle_pin(drawn) is False
    assert sorted(ses.pinned()) == [0, 3] and cmd.message == "pinned 2"
    assert abs(ses.positions[3] - drawn[3]) < 1e-6 and abs(ses.positions[0] - drawn[0]) < 1e-6
    cmd.toggle_pin(ses.positions)
    assert ses.pinned() == [] and cmd.message == "unpinned 2"


def test_p_on_a_partly_pinned_selection_pins_the_rest(cmd):
    ses = cmd.session
    cmd.sel.picked = 1
    cmd.toggle_pin(ses.positions)
    cmd.sel.vertices = {1, 2}
    cmd.toggle_pin(ses.positions)
    assert sorted(ses.pinned()) == [1, 2]


def test_release_frees_only_the_held_targets_and_counts_them(cmd):
    ses = cmd.session
    ses.set_constraints([("pin", 0, None), ("drag", 4, (1.0, 2.0))])
    cmd.sel.vertices = {0, 1, 4}
    cmd.release()
    assert ses.constrained() == set() and cmd.message == "released 2"


def test_undo_and_redo_restore_the_constraints_and_say_when_there_is_nothing(cmd):
    ses = cmd.session
    assert cmd.undo() is False and cmd.message == "nothing to undo"
    ses.set_constraints([("drag", 2, (3.0, -1.0))])
    moved = ses.positions.copy()
    assert cmd.undo() is False and ses.constrained() == set() and cmd.message == "undone"
    assert cmd.redo() is False and ses.constrained() == {2} and cmd.message == "redone"
    assert np.allclose(ses.positions, moved)
    assert cmd.redo() is False and cmd.message == "nothing to redo"


def test_i_and_l_select_the_individual_and_the_plane(cmd):
    g = cmd.graph
    v = int(g.vid[1, 2])
    cmd.sel.picked = v
    cmd.select_individual()
    col = g.vid[:, 2]
    assert cmd.sel.vertices == set(col[col >= 0].tolist())
    cmd.clear_selection()
    cmd.sel.picked = v
    cmd.select_plane()
    row = g.vid[1]
    assert cmd.sel.vertices == set(row[row >= 0].tolist())
    assert cmd.message == f"{len(row[row >= 0])} selected"


def test_find_selects_the_individual_and_picks_its_middle_vertex(cmd):
    g = cmd.graph
    ident = g.ids[3]
    v = cmd.find(f"  {ident} ")
    col = g.vid[:, 3]
    col = col[col >= 0]
    assert cmd.sel.vertices == set(col.tolist()) and v == cmd.sel.picked == int(col[len(col) // 2])
    with pytest.raises(StvizError, match="no individual 'nobody'"):
        cmd.find("nobody")


def test_split_group_makes_a_clip_of_the_selection_and_refuses_an_empty_one(cmd):
    ses, g = cmd.session, cmd.graph
    with pytest.raises(StvizError, match="select individuals first"):
        cmd.split_group()
    cmd.sel.picked = int(g.vid[0, 0])
    cmd.select_individual()
    assert cmd.split_group() is True
    assert len(ses.clip_names) == 2 and cmd.sel.vertices == set()
    sizes = sorted(ses.timeline().clip(n).placed().positions.shape[1] for n in ses.clip_names)
    assert sizes == [1, g.N - 1]


def test_duplicate_places_the_copy_beside_by_the_clips_width_and_gap(cmd):
    ses = cmd.session
    z = ses.timeline().clip("motion").placed().positions
    assert cmd.duplicate_clip() is True
    (new,) = [n for n in ses.clip_names if n != "motion"]
    copy = ses.timeline().clip(new).placed().positions
    width = np.nanmax(z[..., 0]) - np.nanmin(z[..., 0])
    assert np.allclose(copy[..., 0] - z[..., 0], width + DUPLICATE_GAP)
    assert np.allclose(copy[..., 1], z[..., 1])


def test_move_merge_and_stitch(cmd):
    ses = cmd.session
    with pytest.raises(StvizError, match="only one clip"):
        cmd.merge_clips()
    before = ses.timeline().clip("motion").placed().positions.copy()
    assert cmd.move_clip("motion", 1.5 - 2j) is True
    after = ses.timeline().clip("motion").placed().positions
    assert np.allclose(after - before, [1.5, -2.0])
    cmd.duplicate_clip()
    assert cmd.merge_clips() is True and len(ses.clip_names) == 1


def test_split_in_time_cuts_at_the_planes_frame_and_refuses_outside_every_clip(cmd):
    ses, g = cmd.session, cmd.graph
    with pytest.raises(StvizError, match="no clip plays across frame"):
        cmd.split_time(0)
    s = g.T // 2
    frame = int(g.motion.frame0 + g.sample_frames[s])
    assert cmd.split_time(s) is True
    clips = sorted(ses.timeline_before.clips, key=lambda c: c.start)
    assert len(clips) == 2 and clips[1].start == frame


def test_stitch_needs_two_clips(cmd):
    with pytest.raises(StvizError, match="exactly two clips"):
        cmd.stitch_clips()


def test_save_needs_a_path_then_writes_the_constraints(cmd, tmp_path):
    ses = cmd.session
    ses.set_constraints([("pin", 0, None)])
    with pytest.raises(StvizError, match="no file to save to"):
        cmd.save()
    ses.save_path = tmp_path / "s.toml"
    with pytest.raises(StvizError, match="a motion in memory"):      # nothing to name as its source
        cmd.save()
    assert not (tmp_path / "s.toml").exists()
    from solver.io import write_csv
    write_csv(marching_group(4, 41, fps=10, path="s", spacing=2.0), tmp_path / "walk.csv")
    cmd.session = ses = Session.open(tmp_path / "walk.csv", fps=10, sample_every=10)
    ses.set_constraints([("pin", 0, None)])
    ses.save_path = tmp_path / "s.toml"
    cmd.save()
    assert (tmp_path / "s.toml").exists() and str(tmp_path / "s.toml") in cmd.message
    assert 'op = "pin"' in (tmp_path / "s.toml").read_text()
