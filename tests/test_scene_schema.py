"""solver.scene.schema, the one validator of scene documents: every entry is
classified by its op, an older [[edits]] list is read as the three layers,
and what is refused names the entry and the key."""
import pytest

from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.io import write_csv
from solver.scene.schema import (COMPOSE_OPS, CONSTRAINT_OPS, POST_OPS, check_constraint,
                                 kind_of, scene_from_doc, split_edits)


@pytest.fixture
def _doc(tmp_path):
    src = tmp_path / "rows.csv"
    write_csv(two_rows(), src)

    def doc(**more):
        d = {"scene": {"name": "t", "fps": 30}, "clips": [{"source": str(src)}]}
        d.update(more)
        return d
    return doc


def test_every_op_has_one_kind():
    kinds = {op: kind_of({"op": op}) for op in (*COMPOSE_OPS, *CONSTRAINT_OPS, *POST_OPS)}
    assert {k for op, k in kinds.items() if op in COMPOSE_OPS} == {"compose"}
    assert {k for op, k in kinds.items() if op in CONSTRAINT_OPS} == {"constraint"}
    assert {k for op, k in kinds.items() if op in POST_OPS} == {"post"}
    for bad in ({"op": "teleport"}, {"op": 3}, {}, "pin"):
        with pytest.raises(StvizError, match="unknown op"):
            kind_of(bad)


def test_the_older_single_list_is_read_as_three_layers_in_order():
    edits = [{"op": "pin", "agent": 1, "sample": 0}, {"op": "collisions"},
             {"op": "rename", "clip": "a", "name": "b"}, {"op": "release", "agent": 1, "sample": 0}]
    layers = split_edits(edits, "f")
    assert layers == {"compose": [edits[2]], "constraints": [edits[0], edits[3]], "post": [edits[1]]}
    with pytest.raises(StvizError, match=r"f: edits\[1\]"):
        split_edits([edits[0], {"op": "nope"}], "f")


def test_both_the_layers_and_the_older_list_is_refused(_doc):
    with pytest.raises(StvizError, match="not both"):
        scene_from_doc(_doc(constraints=[{"op": "pin", "agent": 1, "sample": 0}],
                            edits=[{"op": "collisions"}]))


def test_refusals_name_the_entry_and_the_key(_doc):
    with pytest.raises(StvizError, match="bogus"):
        check_constraint({"op": "pin", "agent": 1, "frame": 0, "bogus": 1}, "constraints[0]")
    with pytest.raises(StvizError, match=r"constraints\[0\]"):
        scene_from_doc(_doc(constraints=[{"op": "pin"}]))
    with pytest.raises(StvizError, match=r"\[solver\] alpha"):
        scene_from_doc(_doc(solver={"alpha": 1e300}))
    with pytest.raises(StvizError, match="unknown|not one of|bogus"):
        scene_from_doc(_doc(bogus={}))


def test_a_valid_document_becomes_a_scene_with_its_layers(_doc):
    s = scene_from_doc(_doc(constraints=[{"op": "pin", "agent": 1, "sample": 0}],
                            post=[{"op": "collisions"}]))
    assert (s.name, len(s.clips), s.compose, len(s.constraints), len(s.post)) == ("t", 1, [], 1, 1)
    assert s.operations == [*s.compose, *s.constraints, *s.post]
