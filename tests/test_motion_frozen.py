"""solver.motion.Motion is immutable (issue 18): fields cannot be assigned, the
positions array is read-only, meta is the Motion's own copy, and `clip` (each
individual's clip name) is a field that the paths carrying clips keep:
timeline, merge, split, stitch, the graph's displaced motion, resampling,
scene replay and a scene's save/load round trip.  The one `check_fps`
(solver.validate) refuses the same bad frame rates from the Motion
constructor and from the readers, naming the parameter."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from solver import Motion, MotionGraph
from solver.clip import Clip
from solver.compose import Timeline, apply_op, merge, split_group, split_time
from solver.dev.synth import marching_group, two_rows
from solver.errors import StvizError
from solver.io import read_motion, write_csv
from solver.post.resample import resample
from solver.scene.document import load_scene, save_scene
from solver.scene.replay import run_scene
from solver.stitching import stitch_motions
from solver.validate import check_fps


def small(n=4, frames=31, **kw):
    return marching_group(n, frames, fps=10, path="line", seed=1, **kw)


# -- immutability ------------------------------------------------------------------------
@pytest.mark.parametrize("name, value", [("positions", np.zeros((1, 1, 2))), ("ids", [9]),
                                         ("fps", 25.0), ("frame0", 3), ("source", "x"),
                                         ("meta", {}), ("clip", ("a",))])
def test_assigning_a_field_raises_and_changes_nothing(name, value):
    m = small()
    before = getattr(m, name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(m, name, value)
    assert getattr(m, name) is before


def test_positions_are_read_only_and_the_callers_array_keeps_its_flags():
    P = small().positions.copy()
    m = Motion(P, list(range(4)), 10)
    assert not m.positions.flags.writeable and P.flags.writeable   # the caller's own array untouched
    with pytest.raises(ValueError, match="read-only"):
        m.positions[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        m.positions += 1.0
    with pytest.raises(ValueError, match="read-only"):
        np.add(m.positions, 1.0, out=m.positions)
    for derived in (m.copy(), m.window(2, 9), m.select([2, 0]), m.present_throughout(), m.with_(frame0=5)):
        assert not derived.positions.flags.writeable
    c = m.copy()
    assert not np.shares_memory(c.positions, m.positions)           # copy() is its own array


def test_meta_is_the_motions_own_copy():
    meta = {"stride": 10, "format": "csv"}
    m = Motion(np.zeros((2, 1, 2)), [1], 10, meta=meta)
    meta["stride"] = 99
    meta["new"] = 1
    assert m.meta == {"stride": 10, "format": "csv"}
    n = m.with_(meta={**m.meta, "extra": True})
    assert m.meta == {"stride": 10, "format": "csv"} and n.meta["extra"] is True


def test_with_builds_a_new_checked_motion_and_leaves_the_old_one():
    m = small()
    n = m.with_(frame0=7, source="elsewhere")
    assert (n.frame0, n.source, m.frame0, m.source) == (7, "elsewhere", 0, m.source)
    assert n.xy is not m.xy and np.shares_memory(n.xy, m.xy)        # the samples are shared
    with pytest.raises(StvizError, match="fps"):
        m.with_(fps=0)
    with pytest.raises(StvizError, match="3 ids for 4 individuals"):
        m.with_(ids=[1, 2, 3])
    P = m.positions.copy()
    P[0, 0] = np.inf
    with pytest.raises(StvizError, match="infinite position"):
        m.with_(positions=P)


# -- the clip field ------------------------------------------------------------------------
def test_clip_is_a_field_checked_and_a_legacy_meta_clip_moves_to_it():
    P = np.zeros((2, 3, 2))
    assert Motion(P, [1, 2, 3], 10).clip is None
    assert Motion(P, [1, 2, 3], 10, clip="walk").clip == ("walk",) * 3      # one name for all
    m = Motion(P, [1, 2, 3], 10, meta={"clip": ["a", "b", "a"], "stride": 1})
    assert m.clip == ("a", "b", "a") and m.meta == {"stride": 1}
    with pytest.raises(StvizError, match="2 clip names for 3 individuals"):
        Motion(P, [1, 2, 3], 10, clip=["a", "b"])
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.clip = None


def test_window_select_and_with_keep_each_individuals_clip_name():
    P = np.full((4, 3, 2), np.nan)
    P[:, 0] = P[:, 2] = 0.0
    P[3, 1] = 1.0                                      # individual 2 only in the last frame
    m = Motion(P, [1, 2, 3], 10, clip=["a", "b", "c"])
    assert m.select([3, 1]).clip == ("c", "a")
    assert m.window(0, 3).ids == [1, 3] and m.window(0, 3).clip == ("a", "c")
    assert m.present_throughout().clip == ("a", "c")
    assert m.copy().clip == m.with_(frame0=2).clip == ("a", "b", "c")
    assert m.with_(ids=[7, 8, 9]).clip == ("a", "b", "c")            # same individuals: kept
    assert m.with_(positions=P[:, :2], ids=[1, 2]).clip is None       # others: dropped, not wrong


def test_the_timeline_names_each_columns_clip_through_split_merge_and_stitch():
    m = small(6, 61)
    tl = Timeline([Clip(m, "walk"), Clip(small(3, 31), "other", start=5)])
    assert tl.motion().clip == ("walk",) * 6 + ("other",) * 3
    tl = apply_op(tl, {"op": "split_group", "clip": "walk", "agents": [0, 1], "names": ["front", "rest"]})
    assert tl.motion().clip == ("front",) * 2 + ("rest",) * 4 + ("other",) * 3
    tl = apply_op(tl, {"op": "merge", "clips": ["front", "rest"], "name": "walk"})
    assert sorted(tl.motion().clip) == sorted(("walk",) * 6 + ("other",) * 3)
    tl = apply_op(tl, {"op": "split_time", "clip": "walk", "frame": 30})
    assert set(tl.motion().clip) == {"walk.1", "walk.2", "other"}
    tl = apply_op(tl, {"op": "stitch", "clips": ["walk.1", "walk.2"], "name": "walk"})
    tm = tl.motion()
    assert tm.clip.count("walk") == 6 and tm.clip.count("other") == 3
    # the graph of the timeline motion, and the motion it writes back, keep the names
    g = MotionGraph(tm, sample_every=5)
    assert g.motion.clip == tm.clip
    assert g.displaced_motion(g.pos + 0.5).clip == tm.clip
    assert resample(g, g.pos, g.times, fps=20).clip == tm.clip


def test_clip_names_on_a_clips_own_motion_survive_merge_split_and_stitch():
    a = small(4, 31)
    a = a.with_(clip=["x", "x", "y", "y"])
    c = Clip(a, "c")
    assert c.placed().clip == a.clip and c.duplicate().motion.clip == a.clip
    front, rest = split_group(c, [0, 1])
    assert front.motion.clip == ("x", "x") and rest.motion.clip == ("y", "y")
    assert merge([front, rest]).motion.clip == ("x", "x", "y", "y")
    assert merge([front, Clip(small(2, 31), "plain")]).motion.clip is None  # not made up
    first, second = split_time(c, 15)
    assert first.motion.clip == second.motion.clip == a.clip
    st = stitch_motions(first.motion, second.motion)
    assert st.motion.clip == st.intermediate.clip == a.clip
    lone = stitch_motions(first.motion, second.motion.with_(clip=None))
    assert lone.motion.clip is None                                    # half known: not made up


SCENE = """[scene]
name = "two clips"
sample_every = 5

[[clips]]
name = "a"
source = "m.csv"
fps = 10

[[clips]]
name = "b"
source = "m.csv"
fps = 10
translation = [0.0, 8.0]

[[compose]]
op = "duplicate"
clip = "b"
name = "c"

[[compose]]
op = "move"
clip = "c"
by = [0.0, 8.0]

[[constraints]]
op = "pin"
agent = 0
sample = 0
clip = "a"

[[constraints]]
op = "drag"
agent = 1
sample = 4
at = [3.0, -1.0]
clip = "c"
"""


def test_scene_replay_and_a_save_load_round_trip_keep_the_clip_names(tmp_path):
    write_csv(small(3, 31), tmp_path / "m.csv")
    (tmp_path / "s.toml").write_text(SCENE)
    want = ("a",) * 3 + ("b",) * 3 + ("c",) * 3
    r = run_scene(load_scene(tmp_path / "s.toml"))
    assert r.motion.clip == want and r.stage.graph.motion.clip == want
    assert r.composed.motion().clip == want
    back = run_scene(load_scene(save_scene(r.scene, tmp_path / "again.toml")))
    assert back.motion.clip == want
    np.testing.assert_array_equal(back.motion.positions, r.motion.positions)


def test_the_session_answers_clip_questions_from_the_field():
    from stviz.app.session import Session
    ses = Session.for_motion(small(4, 31), name="crowd", sample_every=5)
    ses.apply_compose([{"op": "split_group", "clip": "crowd", "agents": [0, 1], "names": ["p", "q"]}])
    g = ses.graph
    names = [ses.clip_of(v) for v in range(g.V)]
    assert set(names) == {"p", "q"}
    assert ses.clip_vertices("p").sum() == names.count("p") > 0


# -- one check_fps ----------------------------------------------------------------------------
BAD_FPS = [0, 0.0, -0.0, -1, -2.5, float("nan"), float("inf"), float("-inf"), np.nan, np.float64("inf"),
           True, False, np.bool_(True), "10", "ten", "", b"10", [10], 1e-4, 2e6, 1e300, 10 ** 400,
           complex(10, 0)]


def _tail(message: str) -> str:
    """The message after the name of the parameter ('... fps')."""
    return message[message.index("fps must be"):]


@pytest.mark.parametrize("bad", BAD_FPS, ids=repr)
def test_a_bad_fps_is_refused_alike_by_motion_and_by_the_readers(tmp_path, bad):
    with pytest.raises(StvizError) as from_motion:
        Motion(np.zeros((2, 1, 2)), [1], bad, source="clip.csv")
    assert str(from_motion.value).startswith("clip.csv: fps must be ")
    p = tmp_path / "rows.csv"
    write_csv(two_rows(), p)
    with pytest.raises(StvizError) as from_reader:
        read_motion(p, fps=bad)
    assert str(from_reader.value).startswith(f"{p}: fps must be ")
    assert _tail(str(from_motion.value)) == _tail(str(from_reader.value))
    with pytest.raises(StvizError) as direct:
        check_fps(bad, "fps")
    assert _tail(str(direct.value)) == _tail(str(from_motion.value))


def test_a_motion_needs_an_fps():
    with pytest.raises(StvizError, match=r"^motion: fps must be a number > 0, got None$"):
        Motion(np.zeros((2, 1, 2)), [1], None)


@pytest.mark.parametrize("rate", ["0", "-5", "nan", "inf", "2e6", "0.0001"])
def test_a_bad_rate_written_in_the_file_is_refused_naming_where(tmp_path, rate):
    p = tmp_path / "f.txt"
    p.write_text(f"# framerate: {rate} fps\n# id frame x/m y/m\n1 0 0.0 0.0\n1 1 0.1 0.0\n")
    with pytest.raises(StvizError, match=r"f.txt: the framerate line: fps must be"):
        read_motion(p, format="pedpy")


@pytest.mark.parametrize("good", [1e-3, 1e6, 2.5, 10, np.float32(2.5), np.int64(30)], ids=repr)
def test_the_bounds_and_numpy_numbers_are_accepted_as_floats(good):
    m = Motion(np.zeros((2, 1, 2)), [1], good)
    assert type(m.fps) is float and math.isclose(m.fps, float(good))
    assert check_fps(good, "fps") == m.fps


def test_there_is_one_check_fps():
    import solver.io as io
    import solver.io.rows as rows
    import solver.validate as validate
    assert not hasattr(rows, "check_fps")
    assert io.check_fps is validate.check_fps
