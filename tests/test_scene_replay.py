"""solver.scene.replay: a scene replays to the same numbers every time; the
constraint stage holds its pins and drags; postprocess entries keep their
promise in the written frames; positions_at and write_back map by id and frame."""
import numpy as np
import pytest

from solver.clip import Clip
from solver.compose import Timeline
from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.io import write_csv
from solver.motion import Motion
from solver.post.postprocess import check_frames
from solver.scene.replay import (compose, composed, edit_stage, graph_for, positions_at,
                                 run_post, run_scene, write_back, _held_vertices)
from solver.scene.schema import scene_from_doc


@pytest.fixture
def scene(tmp_path):
    src = tmp_path / "rows.csv"
    write_csv(two_rows(61), src)

    def make(**more):
        d = {"scene": {"name": "t", "fps": 30, "sample_every": 15}, "clips": [{"source": str(src)}]}
        d.update(more)
        return scene_from_doc(d)
    return make


PINS = [{"op": "pin", "agent": a, "sample": 0} for a in range(5)]
DRAG = {"op": "drag", "agent": 0, "sample": 4, "at": [3.0, 2.5]}


def test_the_constraint_stage_holds_its_pins_and_drag(scene):
    s = scene(constraints=PINS + [DRAG])
    r = run_scene(s)
    m = r.motion
    assert m.n_frames == 61 and r.stages == [r.stage] and len(r.stage.layer) == 6
    k0 = m.index_of(0)
    assert np.allclose(m.positions[60, k0], [3.0, 2.5], atol=1e-9)            # the drag, at frame 60
    assert np.allclose(m.positions[0], r.original.positions[0], atol=1e-9)      # the pins
    assert np.abs(m.positions[30] - r.original.positions[30]).max() > 0.1       # the rest followed
    assert sorted(map(str, (a for a, _ in r.stage.held))) == ["0", "0", "1", "2", "3", "4"]


def test_replaying_gives_the_same_numbers_bit_for_bit(scene):
    s = scene(constraints=PINS + [DRAG])
    a, b = run_scene(s).motion.positions, run_scene(s).motion.positions
    assert np.array_equal(a, b)


def test_without_constraints_the_stage_leaves_the_motion(scene):
    r = run_scene(scene())
    assert r.stages == [] and not r.stage.layer
    assert np.array_equal(r.motion.positions, r.original.positions)
    st = edit_stage(r.scene, composed(r.scene))
    assert st.timeline() is st.timeline_before


def test_a_collisions_entry_keeps_its_threshold_in_the_written_frames(tmp_path):
    t = np.arange(91) / 90
    P = np.stack([np.stack([9 * t, 0 * t], 1), np.stack([9 - 9 * t, 0.2 + 0 * t], 1)], 1)
    write_csv(Motion(P, [1, 2], 10.0), tmp_path / "head_on.csv")   # they pass 0.2 m apart
    s = scene_from_doc({"scene": {"name": "h", "fps": 10, "sample_every": 10},
                        "clips": [{"source": str(tmp_path / "head_on.csv")}],
                        "post": [{"op": "collisions", "threshold": 0.6}]})
    r = run_scene(s)
    assert check_frames(r.original, 0.6)["pair_frames"] > 0
    rec = r.post[0]
    assert rec["op"] == "collisions" and rec["result"].ok
    fc = check_frames(r.motion, 0.6)
    assert fc["pair_frames"] == 0 and fc["closest"] >= 0.6 * (1 - 1e-9)
    assert np.allclose(r.motion.positions[[0, -1]], r.original.positions[[0, -1]], atol=1e-9)
    tl, records = run_post(s, composed(s), r.original, held=[])      # the same, entry by entry
    assert np.array_equal(tl.motion().positions, r.motion.positions)


def test_a_post_entry_error_names_the_entry(scene):
    s = scene(post=[{"op": "postprocess", "fps": 1e6}])
    with pytest.raises(StvizError, match=r"post\[0\] \(postprocess\)"):
        run_scene(s)


def test_compose_errors_name_the_entry():
    tl = Timeline([Clip(two_rows(31), "a")])
    with pytest.raises(StvizError, match=r"here\[0\] \(translate\)"):
        compose(tl, [{"op": "translate", "clip": "nope", "translation": [1, 0]}], where="here")


def test_positions_at_matches_by_id_and_frame():
    g = MotionGraph(two_rows(31).with_(frame0=10), sample_every=10)
    other = two_rows(31).with_(frame0=20).select([2, 0])          # frames 20..50, two of them
    P = np.array(other.positions) + [0, 5]
    z = positions_at(g, other.with_(positions=P))
    for v in range(g.V):
        a, f = g.ids[g.vagent[v]], g.sample_frames[g.vsample[v]] + 10
        if a in (0, 2) and f >= 20:
            want = P[f - 20, [2, 0].index(a)]
            assert np.isclose(z[v], want[0] + 1j * want[1])
        else:
            assert z[v] == g.pos[v]


def test_held_vertices_are_found_by_timeline_id_and_frame():
    g = MotionGraph(two_rows(31).with_(frame0=100), sample_every=10)
    hv = _held_vertices(g, [(0, 100), ("3", 120), (9, 100), (1, 105)])
    assert hv == [g.vertex(0, 0), g.vertex(3, 2)]          # unknown id and off-plane frame left out


def test_write_back_splits_the_timeline_motion_into_its_clips():
    tl = Timeline([Clip(two_rows(31), "a", start=5), Clip(two_rows(21).select([0, 1]), "b", start=10)])
    m = tl.motion()
    P = np.array(m.positions) + 1.0
    out = write_back(tl, m.with_(positions=P))
    assert [c.name for c in out.clips] == ["a", "b"]
    assert np.array_equal(out.motion().positions, P, equal_nan=True)


def test_graph_for_uses_the_scene_sampling_and_clip_groups(scene):
    s = scene()
    m = composed(s).motion()
    g = graph_for(s, m)
    assert g.sample_every == 15 and g.T == 5
    assert graph_for(s, m, sample_every=30).T == 3
    bad = scene(graph={"removed_edges": [[0, 77, 0]]})
    with pytest.raises(StvizError, match=r"\[graph\] removed_edges\[0\]"):
        graph_for(bad, m)
