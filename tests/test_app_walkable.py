"""stviz.app.walkable: pins and drags against the walkable area at gesture time,
on the bundled building (JuPedSim geometry: rooms, a corridor, a 1 m column at
(2..3, 1.5..2.5) and a 0.3 m thin wall).  A drag released into the column, into
the thin wall, outside the building or nearer a wall than the body radius is
refused naming the individual and frame in the postprocess's words; nothing
is added to the layer, the positions are back where they were, and undo still
undoes the step before.  With clamp=True the target lands at body radius
(+ the 1e-3 m margin) inside, measured with shapely, and the note says so."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from solver.errors import StvizError
from stviz.app.session import Session

from serve_common import SCENES

BUILDING = SCENES / "building.toml"
COLUMN = 2.5 + 2.0j             # the column's centre
R = 0.2                         # threshold / 2


@pytest.fixture(scope="module")
def refusing():
    return Session.open(BUILDING)


@pytest.fixture(scope="module")
def clamping():
    return Session.open(BUILDING, clamp=True)


def free_vertex(ses, plane=10, k=0):
    g = ses.graph
    vs = [int(v) for v in g.plane(plane) if int(v) not in ses.constrained()]
    return vs[k]



@pytest.mark.parametrize("target, words", [
    (COLUMN, "lies outside the walkable area"),                       # a hole: the column
    (26.0 + 3.65j, "lies outside the walkable area"),                 # a hole: the thin wall
    (-1.0 + 5.0j, "lies outside the walkable area"),                  # outside the building
    (2.5 + 1.4j, "closer than the body radius"),                      # inside, 0.1 m from the column
])
def test_a_drag_released_outside_is_refused_by_name_and_nothing_changes(refusing, target, words):
    ses = refusing
    v = free_vertex(ses)
    layer, pos = dict(ses.layer.items()), ses.positions.copy()
    undo = ses.can_undo
    ses.drag_to({v: target}, preview=True)                 # the moves are not blocked
    assert abs(ses.positions[v] - target) < 1e-6
    tid, frame = ses.vertex_key(v)
    with pytest.raises(StvizError, match=words) as e:
        ses.end_drag({v: target})
    assert f"the drag of individual {tid} at frame {frame} " in str(e.value)
    assert f"({target.real:.4g}, {target.imag:.4g})" in str(e.value)
    assert dict(ses.layer.items()) == layer and ses.can_undo == undo
    assert np.abs(ses.positions - pos).max() < 1e-9        # the preview is gone
    assert v not in ses.constrained()


def test_a_pin_outside_is_refused_and_a_pin_inside_is_kept(refusing):
    ses = refusing
    v, u = free_vertex(ses, k=1), free_vertex(ses, k=2)
    layer = dict(ses.layer.items())
    with pytest.raises(StvizError, match=r"the pin of individual .* at frame \d+ lies outside"):
        ses.set_constraints([("pin", u, None), ("pin", v, (COLUMN.real, COLUMN.imag))])
    assert dict(ses.layer.items()) == layer                 # neither of the two
    inside = ses.positions[u]
    assert ses.set_constraints([("pin", u, (inside.real, inside.imag))]) == ""
    assert u in ses.pinned()
    assert ses.undo() and u not in ses.pinned()


def test_a_drag_inside_goes_through_and_says_nothing(refusing):
    ses = refusing
    v = free_vertex(ses, k=3)
    to = ses.positions[v] + 0.3
    assert ses.end_drag({v: to}) == ""
    assert abs(ses.positions[v] - to) < 1e-6
    ses.undo()


@pytest.mark.parametrize("target", [COLUMN + 0.1, 26.0 + 3.6j, 2.5 + 1.4j, -1.0 + 5.0j])
def test_with_clamp_the_target_lands_at_body_radius_inside_and_the_note_says_so(clamping, target):
    ses = clamping
    area = ses.scene.walkable.geometry
    v = free_vertex(ses)
    tid, frame = ses.vertex_key(v)
    ses.drag_to({v: target}, preview=True)
    note = ses.end_drag({v: target})
    assert f"--clamp: the drag of individual {tid} at frame {frame} moved from" in note
    assert f"stay {R:g} m inside" in note
    got = ses.positions[v]
    p = shapely.Point(got.real, got.imag)
    assert area.contains(p)
    assert abs(area.boundary.distance(p) - (R + 1e-3)) < 1e-6       # radius + margin, not more
    # the nearest such point: no point of the shrunk area is nearer the target
    shrunk = area.buffer(-(R + 1e-3) * (1 - 1e-9), quad_segs=64)
    assert abs(got - target) <= shrunk.distance(shapely.Point(target.real, target.imag)) + 1e-3
    (c,) = [c for c in ses.layer.values() if c.kind == "drag"]
    assert abs(complex(*c.value) - got) < 1e-6
    assert ses.undo() and not ses.dragged()


def test_with_clamp_a_pin_outside_is_moved_in(clamping):
    ses = clamping
    v = free_vertex(ses, k=1)
    note = ses.set_constraints([("pin", v, (COLUMN.real, COLUMN.imag))])
    assert "--clamp: the pin of individual" in note
    got = ses.positions[v]
    assert abs(ses.scene.walkable.geometry.boundary.distance(shapely.Point(got.real, got.imag))
               - (R + 1e-3)) < 1e-6
    ses.undo()


def test_without_a_walkable_area_nothing_is_checked():
    from test_view import small_motion
    ses = Session.for_motion(small_motion())
    v = int(ses.graph.plane(1)[0])
    assert ses.end_drag({v: 1e6 + 0j}) == ""
    assert abs(ses.positions[v] - 1e6) < 1e-3


def test_a_group_drag_with_one_target_outside_is_refused_whole(refusing):
    ses = refusing
    a, b = free_vertex(ses, plane=14, k=0), free_vertex(ses, plane=14, k=1)
    layer = dict(ses.layer.items())
    inside = ses.positions[a] + 0.2
    with pytest.raises(StvizError, match="at frame 70 lies outside") as e:
        ses.end_drag({a: inside, b: COLUMN, })
    assert "such points" not in str(e.value)
    assert dict(ses.layer.items()) == layer and not ses.dragged()
    with pytest.raises(StvizError, match=r"\(2 such points\)"):
        ses.end_drag({a: COLUMN, b: COLUMN + 0.1j})
    assert dict(ses.layer.items()) == layer


def test_with_clamp_only_the_targets_outside_move(clamping):
    ses = clamping
    a, b = free_vertex(ses, plane=14, k=0), free_vertex(ses, plane=14, k=1)
    inside = ses.positions[a] + 0.2
    note = ses.end_drag({a: inside, b: COLUMN})
    assert note.count("moved from") == 1 and "and" not in note.split("moved from")[0]
    pts = {c.agent: complex(*c.value) for c in ses.layer.values() if c.kind == "drag"}
    assert abs(pts[ses.vertex_key(a)[0]] - inside) < 1e-12          # left as given
    assert abs(pts[ses.vertex_key(b)[0]] - COLUMN) > 0.5 + R        # out of the column
    ses.undo()
