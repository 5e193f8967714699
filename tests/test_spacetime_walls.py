"""Walls of a walkable area in the space-time view: translucent ribbons along
time on every ring (outline, holes, pieces), an outline that follows the
highlighted time (what the plan view and the shots show), the legend's row;
measured on the meshes and on rendered pixels."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

pv = pytest.importorskip("pyvista")

from spacetime_common import graph  # noqa: E402
from solver.post.walls import WalkableArea  # noqa: E402
from stviz.shot import render_image  # noqa: E402
from stviz.spacetime import DrawOptions, SpaceTimeBuilder  # noqa: E402
from stviz.spacetime.options import WALL_RGB  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")

# two_rows walks +x from about x = 0 along y = 0 .. 1: a hall around it with a pillar
# and a separate room
HALL = shapely.MultiPolygon([
    shapely.box(-2, -3, 6, 4).difference(shapely.box(2, 2, 3, 3)),
    shapely.box(7, -3, 9, 0)])


def build(obstacles, preset="iso"):
    pl = pv.Plotter(off_screen=True, window_size=[640, 480])
    b = SpaceTimeBuilder(pl, graph(), obstacles=obstacles, options=DrawOptions())
    if preset != "iso":
        b.camera(preset)
    return pl, b


def test_walls_stand_on_every_ring_over_the_whole_stack():
    pl, b = build([WalkableArea(HALL)])
    walls = b.meshes["walls"]
    xy = walls.points[:, :2]
    d = shapely.distance(shapely.points(xy), HALL.boundary)
    assert d.max() < 1e-9                                      # every point on a wall
    assert walls.points[:, 2].min() == pytest.approx(b.bounds[4])
    assert walls.points[:, 2].max() == pytest.approx(max(b.bounds[5] - b.bounds[4], b.spacing) + b.bounds[4])
    # all three rings are there: the outline, the pillar and the second room
    for ring in (shapely.box(-2, -3, 6, 4).exterior, shapely.box(2, 2, 3, 3).exterior,
                 shapely.box(7, -3, 9, 0).exterior):
        assert (shapely.distance(shapely.points(xy), ring) < 1e-9).sum() >= 8
    assert b.ground[1] >= 9 and b.ground[2] <= -3             # the ground covers the area
    assert "obstacles" not in b.meshes                          # no solid obstacle of its own
    pl.close()


def test_the_outline_follows_the_time_and_shows_in_the_plan_view():
    pl, b = build([WalkableArea(HALL), {"type": "circle", "center": [4.0, -2.0], "radius": 0.4}], "plan")
    foot = b.meshes["wall_outline"]
    t = float(b.graph.times[3])
    b.set_time(t)
    assert np.allclose(foot.points[:, 2], b.z_of(t) + 0.002 * b.spacing)
    assert b.actors["wall_outline"].GetVisibility() and not b.actors["walls"].GetVisibility()
    assert "obstacles" in b.meshes                              # the circle is still a solid
    pl.close()


def _changed(a, b):
    return np.abs(a[..., :3].astype(int) - b[..., :3].astype(int)).max(axis=2) > 30


def test_a_plan_shot_draws_the_hole_where_it_is():
    g = graph()
    no_pillar = shapely.MultiPolygon([shapely.box(-2, -3, 6, 4), shapely.box(7, -3, 9, 0)])
    kw = dict(preset="plan", size=(400, 300))                  # small: no legend
    a = render_image(g, obstacles=[WalkableArea(HALL)], **kw)
    b = render_image(g, obstacles=[WalkableArea(no_pillar)], **kw)
    plain = render_image(g, **kw)
    diff = _changed(a, b)                                       # the pillar's outline only
    ys, xs = np.nonzero(diff)
    assert diff.sum() > 30
    assert np.ptp(xs) < 0.15 * 400 and np.ptp(ys) < 0.15 * 300   # a small square, not the frame
    walls = _changed(b, plain)                                  # the outlines of both rooms
    assert walls.sum() > 5 * diff.sum()
    assert (np.abs(a[diff].astype(float) - np.asarray(WALL_RGB) * 255).max(axis=1) < 60).mean() > 0.3
