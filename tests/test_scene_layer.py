"""solver.scene.layer, the single map between (individual, timeline frame)
and a graph vertex: it is a bijection on the present vertices, a later entry
replaces an earlier one for one key, and the layer written back as entries
resolves to the same constraints."""
import pytest

from solver.clip import Clip
from solver.compose import Timeline
from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.scene.layer import Resolver, entries_of, held_points, resolve


@pytest.fixture(scope="module")
def res():
    tl = Timeline([Clip(two_rows(), "walk", start=12)])
    return Resolver(tl, MotionGraph(tl.motion(), sample_every=15))


def test_every_present_vertex_has_one_key_and_back(res):
    g = res.graph
    seen = set()
    for v in range(g.V):
        tid, frame = g.ids[g.vagent[v]], int(res.frame_of_sample[g.vsample[v]])
        assert res.vertex(tid, frame, "t") == v
        seen.add((str(tid), frame))
    assert len(seen) == g.V
    assert res.frame({"sample": 0}, "t") == 12            # the clip starts at timeline frame 12


def test_a_frame_off_the_planes_and_an_unknown_individual_are_refused(res):
    with pytest.raises(StvizError, match="not on a graph plane"):
        res.frame({"frame": 13}, "t")
    with pytest.raises(StvizError, match="no individual 'nobody'"):
        res.tid("nobody", "t")
    with pytest.raises(StvizError, match="sample 99 outside"):
        res.frame({"sample": 99}, "t")


def test_a_later_entry_replaces_and_release_removes(res):
    a, b = res.graph.ids[0], res.graph.ids[1]
    entries = [{"op": "pin", "agent": a, "sample": 0, "at": [0.0, 0.0]},
               {"op": "pin", "agent": a, "sample": 0, "at": [1.0, 2.0]},
               {"op": "drag", "agent": b, "sample": 1, "by": [0.0, 1.0]},
               {"op": "release", "agent": b, "sample": 1}]
    layer = resolve(entries, res)
    assert [(c.kind, c.value, c.origin) for c in layer.values()] == [("pin", (1.0, 2.0), 1)]
    assert held_points(layer) == [(a, 12)]


def test_the_layer_written_back_resolves_to_the_same_constraints(res):
    ids = res.graph.ids
    entries = [{"op": "pin", "agent": [ids[0], ids[1]], "sample": 0},
               {"op": "drag", "agent": ids[2], "sample": 2, "at": [3.0, 4.0]},
               {"op": "velocity", "agent": ids[3], "sample": 1, "velocity": [1.0, 0.0]}]
    layer = resolve(entries, res)
    layer.pop(("point", str(ids[1]), 12))                # one of entry 0's two pins let go
    again = resolve(entries_of(layer, entries), res)
    assert {k: (c.kind, c.value) for k, c in again.items()} == \
        {k: (c.kind, c.value) for k, c in layer.items()}
    assert entries_of(resolve(entries, res), entries) == entries   # unchanged: kept as written
