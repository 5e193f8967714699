"""solver.post.walls: walkable areas with walls, holes and pieces as a §6.1
obstacle; hand-made polygons where the right answer is known."""
import json

import numpy as np
import pytest
import shapely

from solver.editor import Editor
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.motion import Motion
from solver.post.collisions import avoid_collisions
from solver.post.collisions.contacts import PUSH_MARGIN
from solver.post.obstacles import obstacle_from_dict
from solver.post.postprocess import check_frames, postprocess
from solver.io.walkable import read_walkable
from solver.post.walls import WalkableArea, bind, from_geojson, from_wkt

ROOM = shapely.box(0, 0, 20, 10).difference(shapely.box(8, 3, 12, 7))   # a hole in the middle
R = 0.25                                                                  # body radius (threshold 0.5)


def walker(x0=1.0, x1=19.0, y=1.5, frames=101, ident=7, fps=10.0):
    P = np.zeros((frames, 1, 2))
    P[:, 0, 0] = np.linspace(x0, x1, frames)
    P[:, 0, 1] = y
    return Motion(P, ids=[ident], fps=fps)


def segments_clear(area, z0, z1, r):
    """Independent check with shapely: every segment inside the area and at least
    r from its boundary (minus a hair)."""
    segs = shapely.linestrings(np.stack([np.stack([z0.real, z0.imag], 1),
                                         np.stack([z1.real, z1.imag], 1)], axis=1))
    inside = shapely.covered_by(segs, area.geometry)
    far = shapely.distance(segs, area.geometry.boundary) >= r - 1e-7
    return inside & far


def trajectory(g, z, n=0):
    return z[[g.vid_at(t, n) for t in range(g.T)]]


def test_depth_and_nearest_boundary_at_known_points():
    a = WalkableArea(ROOM, radius=R)
    p = np.array([5 + 0.1j, 10 + 5j, 7.5 + 2.5j, -1 + 5j, 8 + 2.9j])
    # 0.1 from the outer wall; 2 deep in the hole; near the hole's corner (8, 3);
    # 1 outside the outer wall; 0.1 below the hole's bottom edge
    assert np.allclose(a.signed_distance(p), [0.1, -2, np.hypot(0.5, 0.5), -1, 0.1])
    assert np.allclose(a.depth(p), R - np.array([0.1, -2, np.hypot(0.5, 0.5), -1, 0.1]))
    q, n = a.nearest_boundary(p)
    assert np.allclose(n[0], 1j) and np.allclose(q[0], 5 + R * 1j)          # pushed up, off the wall
    assert np.allclose(np.abs(n), 1)
    assert np.isclose(abs(q[1] - (10 + 5j)), 2 + R)                           # out of the hole by 2 + r
    assert np.allclose(n[2], np.exp(-0.75j * np.pi))                          # away from the corner
    assert np.allclose(q[3], R + 5j)                                          # back in across the wall
    # every q is exactly at the body radius inside the area
    assert np.allclose(a.signed_distance(q), R)


def test_deepest_point_of_a_segment_inside_the_area_is_exact():
    a = WalkableArea(ROOM, radius=R)
    # passes under the hole 0.1 m below its bottom edge (y = 3): deepest along it r - 0.1
    s, d = a.deepest_on_segments(np.array([6 + 2.9j]), np.array([14 + 2.9j]))
    assert np.isclose(d[0], R - 0.1)
    dense = a.depth(6 + 2.9j + np.linspace(0, 1, 4001) * 8).max()
    assert np.isclose(dense, d[0])
    # a diagonal cutting the hole's corner (8, 3) without entering: exact distance to the corner
    p0, p1 = 7.3 + 3.5j, 8.8 + 2.0j
    s, d = a.deepest_on_segments(np.array([p0]), np.array([p1]))
    dist = shapely.LineString([(7.3, 3.5), (8.8, 2.0)]).distance(shapely.Point(8, 3))
    assert np.isclose(dist, 0.2 / np.sqrt(2))
    assert np.isclose(d[0], R - dist) and d[0] > 0                           # corner clipped: a contact


def test_a_segment_through_a_thin_wall_is_a_contact_though_both_ends_are_clear():
    # two rooms 4 m apart by a 0.1 m wall; both ends 1 m from it
    rooms = shapely.box(0, 0, 10, 5).difference(shapely.box(4.95, -1, 5.05, 6))
    a = WalkableArea(rooms, radius=R)
    assert (a.depth(np.array([3.9 + 2j, 6.1 + 2j])) < 0).all()
    s, d = a.deepest_on_segments(np.array([3.9 + 2j]), np.array([6.1 + 2j]))
    assert d[0] >= R and 0.4 < s[0] < 0.6


def test_a_drag_into_the_hole_ends_at_body_radius_from_its_boundary():
    a = WalkableArea(ROOM)
    g = MotionGraph(walker(), sample_every=5)
    ed = Editor(g)
    ed.pin(7, 0), ed.pin(7, g.T - 1), ed.drag(7, g.T // 2, (10.0, 4.0))    # 1 m deep in the hole
    ed.solve()
    assert a.with_radius(R).depth(ed.positions).max() > 1                   # the edit went in
    res = avoid_collisions(g, ed.positions, threshold=2 * R, obstacles=[a])
    assert res.converged
    traj = trajectory(g, res.positions)
    near = WalkableArea(ROOM, radius=R)
    # nobody nearer a wall than r on any segment, and the closest point at r (+ the push margin)
    _, d = near.deepest_on_segments(traj[:-1], traj[1:])
    assert 0 <= -d.max() <= PUSH_MARGIN + 1e-9
    assert segments_clear(near, traj[:-1], traj[1:], R).all()
    v = traj[g.T // 2]
    assert v.imag < 3 - R + 1e-9 and 8 < v.real < 12                      # under the hole, outside it


def test_a_held_drag_in_the_hole_is_named():
    g = MotionGraph(walker(), sample_every=5)
    ed = Editor(g)
    ed.pin(7, 0), ed.pin(7, g.T - 1), ed.drag(7, 10, (10.0, 4.0))
    ed.solve()
    with pytest.raises(StvizError, match=r"individual 7 at plane 11 \(frame 50\).*outside the walkable"):
        avoid_collisions(g, ed.positions, threshold=0.5, obstacles=[WalkableArea(ROOM)],
                         held=list(ed.fixed))


def test_a_pinned_point_closer_than_the_body_radius_is_named_with_the_radius():
    g = MotionGraph(walker(y=0.1), sample_every=5)                          # 0.1 m from the wall
    with pytest.raises(StvizError, match=r"individual 7 at plane 3 .*0\.1 m from a wall.*body radius 0\.25"):
        avoid_collisions(g, g.pos, threshold=0.5, obstacles=[WalkableArea(ROOM)], held=[g.vid_at(2, 0)])


def test_a_trajectory_end_too_near_a_wall_is_freed_and_brought_in():
    # not pinned: the passes may move a trajectory's own first/last vertex off the wall
    g = MotionGraph(walker(y=0.1), sample_every=5)
    res = avoid_collisions(g, g.pos, threshold=0.5, obstacles=[WalkableArea(ROOM)])
    assert res.converged
    traj = trajectory(g, res.positions)
    assert segments_clear(WalkableArea(ROOM), traj[:-1], traj[1:], R).all()
    assert np.isclose(traj[0].imag, R + PUSH_MARGIN, atol=1e-6)


def corridor(width):
    """Two 6 x 6 rooms joined by a 4 m corridor `width` wide."""
    return shapely.union_all([shapely.box(0, 0, 6, 6), shapely.box(10, 0, 16, 6),
                              shapely.box(5, 3 - width / 2, 11, 3 + width / 2)])


@pytest.mark.parametrize("width", [0.4, 0.49])
def test_a_corridor_narrower_than_two_body_radii_is_infeasible_by_name(width):
    g = MotionGraph(walker(x0=2, x1=14, y=3, ident="walker-3"), sample_every=5)
    area = WalkableArea(corridor(width), name="two rooms")
    with pytest.raises(StvizError, match=r"infeasible: individual walker-3 must go from \(2, 3\) at "
                                         r"frame 0 to \(14, 3\) at frame 100.*two rooms.*0\.5 m wide"):
        postprocess(g, g.pos, obstacles=[area], threshold=0.5)


def test_a_corridor_wide_enough_is_passed_and_kept_clear():
    # the walker's straight line hugs the corridor's side: y = 2.7, 0.1 m from the wall
    g = MotionGraph(walker(x0=2, x1=14, y=2.7), sample_every=5)
    area = WalkableArea(corridor(0.8))
    res = postprocess(g, g.pos, obstacles=[area], threshold=0.5, timewarp=False)
    assert res.ok and res.frames_ok
    z = res.motion.positions[:, 0]
    z = z[:, 0] + 1j * z[:, 1]
    assert segments_clear(area, z[:-1], z[1:], R).all()                    # every frame and in between
    assert (area.with_radius(R).depth(z) <= 1e-9).all()


def test_check_frames_counts_a_crossing_between_two_frames():
    rooms = shapely.box(0, 0, 10, 5).difference(shapely.box(4.95, -1, 5.05, 6))
    P = np.array([[[3.9, 2.0]], [[6.1, 2.0]], [[7.0, 2.0]]])
    m = Motion(P, ids=[1], fps=1.0)
    fc = check_frames(m, 0.5, [WalkableArea(rooms)])
    assert fc["inside_frames"] == 1 and fc["frames"] == [0] and fc["deepest"] >= R


def test_several_pieces_and_a_person_between_them():
    two = shapely.MultiPolygon([shapely.box(0, 0, 5, 5), shapely.box(6, 0, 11, 5)])
    a = WalkableArea(two, radius=R)
    assert np.allclose(a.signed_distance(np.array([5.5 + 2j, 2.5 + 2.5j])), [-0.5, 2.5])
    g = MotionGraph(walker(x0=1, x1=10, y=2), sample_every=5)
    with pytest.raises(StvizError, match="infeasible: individual 7"):
        avoid_collisions(g, g.pos, threshold=0.5, obstacles=[WalkableArea(two)])


@pytest.mark.parametrize("wkt, msg", [
    ("POLYGON ((0 0, 2 2, 2 0, 0 2, 0 0))", "not a valid polygon.*Self-intersection"),
    ("POLYGON EMPTY", "empty"),
    ("POLYGON ((0 0, 1 0, 1 1", "not readable as WKT"),
    ("POINT (1 1)", "not readable|Polygon or MultiPolygon"),
    ("POLYGON ((0 0, 1 0, 2 0, 0 0))", "not a valid polygon|zero area"),
    ("POLYGON ((0 0, 1e12 0, 0 1, 0 0))", "within"),
    ("POLYGON ((0 0, 10 0, 10 10, 0 10, 0 0), (20 20, 21 20, 21 21, 20 21, 20 20))",
     "not a valid polygon"),                                               # a hole outside its shell
])
def test_bad_geometry_is_refused_with_the_cause(wkt, msg):
    with pytest.raises(StvizError, match=msg):
        from_wkt(wkt, "[scene] walkable")


def test_scene_key_reading_wkt_geojson_and_featurecollection(tmp_path):
    a = read_walkable(ROOM.wkt)
    assert a.geometry.equals(ROOM) and a.radius is None
    fc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": shapely.geometry.mapping(shapely.box(0, 0, 5, 5))},
        {"type": "Feature", "properties": {}, "geometry": shapely.geometry.mapping(shapely.box(5, 0, 9, 3))}]}
    (tmp_path / "area.geojson").write_text(json.dumps(fc))
    b = read_walkable("area.geojson", tmp_path)
    assert np.isclose(b.geometry.area, 25 + 12) and b.geometry.geom_type == "Polygon"
    with pytest.raises(StvizError, match="missing.geojson.*no such GeoJSON file"):
        read_walkable("missing.geojson", tmp_path)
    (tmp_path / "bad.geojson").write_text('{"type": "Point", "coordinates": [1, 2]}')
    with pytest.raises(StvizError, match="GeoJSON type must be"):
        read_walkable("bad.geojson", tmp_path)
    (tmp_path / "broken.geojson").write_text('{"type": ')
    with pytest.raises(StvizError, match="not GeoJSON"):
        read_walkable("broken.geojson", tmp_path)
    with pytest.raises(StvizError, match="non-empty 'features'"):
        from_geojson({"type": "FeatureCollection", "features": []})


def test_bind_radius_and_the_dict():
    a = WalkableArea(ROOM)
    b, = bind([a], 0.6)
    assert a.radius is None and b.radius == 0.3 and b.geometry is a.geometry
    assert from_wkt(a.to_dict()["wkt"]).equals(ROOM)
    with pytest.raises(StvizError, match=r"a walkable area is \[scene\] walkable"):
        obstacle_from_dict(a.to_dict())


@pytest.mark.parametrize("text, msg", [
    ("POLYGON ((0 0, 1 0, 1 1, 0 0))\x1b[31m", r"not readable as WKT"),
    ("POLYGON ((0 0, 1 0, nan 1, 0 0))", "finite"),
    ("MULTIPOLYGON (((0 0, 2 0, 2 2, 0 2, 0 0)), ((1 1, 3 1, 3 3, 1 3, 1 1)))", "not a valid polygon"),
])
def test_more_hostile_wkt(text, msg):
    with pytest.raises(StvizError, match=msg) as e:
        from_wkt(text)
    assert "\x1b" not in str(e.value)


def test_hostile_geojson_files(tmp_path):
    (tmp_path / "dir.geojson").mkdir()
    with pytest.raises(StvizError, match="is a directory"):
        read_walkable("dir.geojson", tmp_path)
    line = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}]}
    (tmp_path / "line.geojson").write_text(json.dumps(line))
    with pytest.raises(StvizError, match=r"features\[0\]: GeoJSON type must be"):
        read_walkable("line.geojson", tmp_path)
    bad = {"type": "Polygon", "coordinates": [[[0, 0], [1]]]}
    (tmp_path / "bad.geojson").write_text(json.dumps(bad))
    with pytest.raises(StvizError, match="malformed GeoJSON Polygon|not a valid"):
        read_walkable("bad.geojson", tmp_path)


def test_standing_still_and_crossing_a_hole_between_two_frames():
    a = WalkableArea(shapely.box(0, 0, 10, 10).difference(shapely.box(4, 4, 6, 6)), radius=R)
    p = np.array([1 + 1j, 5 + 5j, 0.1 + 5j])
    s, d = a.deepest_on_segments(p, p)                          # zero-length segments are points
    assert np.allclose(d, a.depth(p))
    s, d = a.deepest_on_segments(np.array([1 + 5j]), np.array([9 + 5j]))   # through the hole
    assert np.isclose(s[0], 0.5) and np.isclose(d[0], 1 + R)
