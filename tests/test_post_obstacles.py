"""solver.post.obstacles: depth, nearest boundary and deepest segment point of
circles and convex polygons, measured against known geometry; bad outlines named."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.post.obstacles import (Circle, ConvexPolygon, as_obstacles, obstacle_from_dict)

SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]


def test_circle_depth_nearest_boundary_and_deepest_point():
    c = Circle((1, 1), 0.5, name="c")
    p = np.array([1 + 1j, 1.2 + 1j, 3 + 1j])
    assert np.allclose(c.depth(p), [0.5, 0.3, -1.5])
    assert c.contains(p).tolist() == [True, True, False]
    q, n = c.nearest_boundary(p)
    assert np.allclose(np.abs(q - c.center), 0.5) and np.allclose(n[1:], 1)
    s, d = c.deepest_on_segments(np.array([0 + 1.1j]), np.array([4 + 1.1j]))
    assert np.isclose(s[0], 0.25) and np.isclose(d[0], 0.4)
    assert c.bounds() == (0.5, 0.5, 1.5, 1.5)
    assert obstacle_from_dict(c.to_dict()).to_dict() == c.to_dict()


def test_polygon_depth_inside_and_outside_either_winding():
    for pts in (SQUARE, SQUARE[::-1]):
        sq = ConvexPolygon(pts, name="sq")
        p = np.array([1 + 1j, 0.25 + 1j, 3 + 1j, 3 + 3j])
        assert np.allclose(sq.depth(p), [1, 0.25, -1, -np.sqrt(2)])
        q, n = sq.nearest_boundary(p)
        assert np.allclose(q[1], 0 + 1j) and np.allclose(n[1], -1)
        assert np.allclose(q[3], 2 + 2j) and np.allclose(n[3], np.exp(0.25j * np.pi))
        assert np.allclose(sq.points, SQUARE)        # stored counter-clockwise


def test_polygon_deepest_point_on_a_segment_is_exact():
    sq = ConvexPolygon(SQUARE)
    s, d = sq.deepest_on_segments(np.array([-1 + 1j, -1 + 0.5j]), np.array([3 + 1j, 1 + 0.5j]))
    assert np.isclose(d[0], 1) and np.isclose(s[0], 0.5)
    assert np.isclose(d[1], 0.5) and 0.75 <= s[1] <= 1 + 1e-12
    ss = np.linspace(0, 1, 10001)
    dense = sq.depth(-1 + 0.5j + ss * 2).max()
    assert np.isclose(dense, d[1])


def test_collinear_corners_and_a_closing_corner_are_dropped():
    sq = ConvexPolygon([(0, 0), (1, 0), (2, 0), (2, 2), (0, 2), (0, 0)])
    assert len(sq.corners) == 4


@pytest.mark.parametrize("pts, msg", [
    ([(0, 0), (1, 0)], "at least 3 corners"),
    ([(0, 0), (1, 0), (2, 0)], "zero area"),
    ([(0, 0), (2, 0), (1, 0.5), (2, 2), (0, 2)], "not convex"),
    ([(0, 0), (1, 0), (1, 0), (0, 1)], "repeats"),
    ([(0, 0), (1, np.nan), (0, 1)], "finite"),
    ([(0, 0), (1e12, 0), (0, 1)], "within"),
    ([1, 2, 3], "pairs"),
])
def test_bad_polygons_are_named(pts, msg):
    with pytest.raises(StvizError, match=r"obstacle 'wall'.*" + msg):
        ConvexPolygon(pts, name="wall")


@pytest.mark.parametrize("spec, msg", [
    ({"type": "circle", "center": [0, 0]}, "needs 'radius'"),
    ({"type": "circle", "center": [0, 0], "radius": 0}, "radius must be > 0"),
    ({"type": "circle", "center": [0, 0], "radius": 1, "colour": 1}, "unknown key 'colour'"),
    ({"type": "polygon"}, "needs 'points'"),
    ({"type": "hexagon"}, "type must be 'circle' or 'polygon'"),
    ("circle", "must be a mapping"),
])
def test_bad_dicts_are_named(spec, msg):
    with pytest.raises(StvizError, match=msg):
        obstacle_from_dict(spec, "obstacle 3")


def test_as_obstacles_names_dicts_by_position():
    c = Circle((0, 0), 1, name="keep")
    obs = as_obstacles([c, {"type": "polygon", "points": SQUARE}])
    assert obs[0] is c and obs[1].name == "obstacle 1" and as_obstacles(None) == []
