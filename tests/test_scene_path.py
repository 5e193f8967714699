"""solver/scene/path.py: the guide curve (polyline / scipy spline through the
points, arc length), the planes a path holds, the centroid's targets along the
curve, and the keep = "speed" rule (a warping [[post]] entry)."""
import numpy as np
import pytest

from solver import MotionGraph
from solver.dev.synth import marching_group
from solver.errors import StvizError
from solver.scene.path import Curve, check_speed_warp, planes_between, rows, targets, warps


def test_polyline_length_and_points_at_arc_length():
    c = Curve([[0, 0], [3, 0], [3, 4]])
    assert c.length == pytest.approx(7.0)
    np.testing.assert_allclose(c.at([0, 3, 5, 7, 99]), [0, 3, 3 + 2j, 3 + 4j, 3 + 4j])
    assert c.distance([1.5 + 1j, 4 + 2j]) == pytest.approx([1.0, 1.0])


def test_spline_passes_through_every_point_and_is_smooth():
    pts = [[0, 0], [4, 3], [8, 0], [12, 3]]
    c = Curve(pts, "spline")
    z = np.array([complex(*p) for p in pts])
    assert c.distance(z).max() < 1e-9                      # interpolates
    assert c.length > Curve(pts).length                      # bends out between the points
    h = np.angle(np.diff(c.table))                           # no corner: headings change a little
    assert np.abs(np.angle(np.exp(1j * np.diff(h)))).max() < 0.05
    assert Curve([[0, 0], [2, 0]], "spline").length == pytest.approx(2.0)   # two points: a line


def test_repeated_clicks_are_one_point():
    c = Curve([[0, 0], [0, 0], [1, 0], [1, 0], [1, 1]], "spline")
    assert len(c.points) == 3 and np.isfinite(c.table).all()


def test_planes_between_and_their_errors():
    f = np.arange(0, 101, 10)
    assert list(planes_between(f, 15, 60, "w")) == [2, 3, 4, 5, 6]
    with pytest.raises(StvizError, match="frames: frame 200 is outside"):
        planes_between(f, 10, 200, "w")
    with pytest.raises(StvizError, match="frames: frames 11..19 hold 0"):
        planes_between(f, 11, 19, "w")


def test_targets_keep_the_source_speed_profile_along_the_curve():
    m = marching_group(4, 61, fps=10, path="line")
    g = MotionGraph(m, sample_every=10)
    curve = Curve([[0, 5], [30, 5]])
    s = np.arange(1, 6)
    t = targets(g, list(g.ids), s, curve, "frames", "w")
    cen = g.pos[[g.vid_at(k, np.arange(4)) for k in s]].mean(axis=1)
    step = np.abs(np.diff(cen))
    # source walks uniformly: targets evenly spaced, from the curve's start to its end
    np.testing.assert_allclose(np.abs(np.diff(t)), curve.length / len(step), rtol=1e-9)
    assert t[0] == 0 + 5j and t[-1] == pytest.approx(30 + 5j)
    r = rows(g, list(g.ids), s, curve, "frames", "w")
    assert len(r) == 5 and all(abs(sum(c for _, _, c in terms) - 1) < 1e-12 for terms, _, _ in r)
    assert "centroid of 4 individuals" in r[0][2] and "plane 2" in r[0][2]


def test_a_standing_group_cannot_keep_its_speed():
    m = marching_group(3, 31, fps=10, speed=0.0)
    g = MotionGraph(m, sample_every=10)
    with pytest.raises(StvizError, match="keep: the followers do not move"):
        targets(g, list(g.ids), [0, 1, 2], Curve([[0, 0], [1, 0]]), "speed", "w")
    t = targets(g, list(g.ids), [0, 1, 2], Curve([[0, 0], [1, 0]]), "frames", "w")
    np.testing.assert_allclose(t, [0, 0.5, 1])              # uniform in time instead


def test_speed_needs_a_warping_post_entry():
    path = [{"op": "path", "keep": "speed"}]
    assert warps({"op": "timewarp"}) and warps({"op": "postprocess"})
    assert not warps({"op": "postprocess", "timewarp": False}) and not warps({"op": "collisions"})
    check_speed_warp(path, [{"op": "collisions"}, {"op": "timewarp"}], "s")
    with pytest.raises(StvizError, match=r"constraints\[0\] \(path\) keep"):
        check_speed_warp(path, [{"op": "postprocess", "timewarp": False}], "s")
    check_speed_warp([{"op": "path", "keep": "frames"}], [], "s")
