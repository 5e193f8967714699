"""solver.io.walkable: the default walkable region is the positions' (and the
obstacles') bounding box grown by the margin, minus the obstacles; its WKT with
and without shapely agree."""
import numpy as np
import pytest
import shapely

from solver.errors import StvizError
from solver.io.walkable import (MARGIN, bounding_box, obstacle_polygons, walkable_polygon,
                                walkable_wkt)
from solver.motion import Motion
from solver.post.obstacles import Circle, ConvexPolygon


def m(points):
    return Motion(np.array(points, float)[:, None, :], [1], 10)


def test_bounding_box_covers_positions_and_obstacles_with_the_margin():
    a = m([[0, 0], [4, 1]])
    b = m([[-2, 3], [np.nan, np.nan]])
    assert bounding_box([a, b]) == (-2 - MARGIN, 0 - MARGIN, 4 + MARGIN, 3 + MARGIN)
    assert bounding_box([a], [Circle((10, 0), 1)], margin=0) == (0, -1, 11, 1)
    with pytest.raises(StvizError, match="nobody is present"):
        bounding_box([m([[np.nan, np.nan]])])


def test_walkable_region_has_holes_where_the_obstacles_are():
    a = m([[0, 0], [10, 10]])
    obs = [Circle((5, 5), 1), ConvexPolygon([(1, 1), (2, 1), (2, 2), (1, 2)])]
    w = walkable_polygon([a], obs, margin=1)
    assert len(w.interiors) == 2
    assert w.area == pytest.approx(144 - 1 - np.pi, rel=1e-2)      # circle as a 32-gon
    assert not w.contains(shapely.Point(5, 5)) and w.contains(shapely.Point(8, 2))
    polys = obstacle_polygons(obs)
    assert polys[1].area == pytest.approx(1.0) and len(polys[0].exterior.coords) == 33


def test_wkt_without_obstacles_is_the_box_exactly():
    a = m([[0.1, 0.2], [3.3, 4.4]])
    wkt = walkable_wkt([a])
    assert wkt.startswith("POLYGON ((")
    got = shapely.from_wkt(wkt)
    assert got.equals(walkable_polygon([a]))
    assert got.bounds == bounding_box([a])
    assert shapely.from_wkt(walkable_wkt([a], [Circle((1, 1), 0.2)])).area < got.area
