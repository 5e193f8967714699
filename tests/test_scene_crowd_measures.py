"""solver.scene.crowd_measures: PedPy's measures on a crowd whose density and
speed are known by construction, and the speed-density comparison on samples
with a known shift."""
import numpy as np
import pytest
import shapely

from solver.dev.synth import marching_group
from solver.scene import crowd_measures as cm
from solver.scene.crowd_measures import (available, compare_fundamental_diagrams, crowd_measures,
                                         measurement_area, review_measures, summary)

pytestmark = pytest.mark.skipif(not available(), reason="PedPy not installed")


def grid(speed=1.0):
    """49 people on a 1 m grid walking along +x for 3 s at `speed`."""
    return marching_group(49, 31, fps=10, speed=speed, spacing=1.0, columns=7)


BOX = shapely.box(-20, -20, 30, 20)


def test_known_density_and_speed():
    m = grid(1.0)
    area = shapely.box(-1.5, -1.5, 1.5, 1.5)            # a 3 m x 3 m window of the grid at t = 0
    r = crowd_measures(m, area=area, walkable=BOX, sample_dt=0.5)
    assert r["every"] == 5 and list(r["frames"]) == [0, 5, 10, 15, 20, 25, 30]
    assert r["area_m2"] == pytest.approx(9.0) and r["walkable_m2"] == pytest.approx(9.0)
    assert r["count"][0] == 9 and np.isclose(r["classic_density"][0], 1.0)
    assert np.allclose(r["speed"][r["count"] > 0], 1.0, rtol=1e-6)
    assert np.allclose(r["individual_speed"], 1.0, rtol=1e-6)
    # interior people of a 1 m grid have 1 m^2 Voronoi cells
    assert np.isclose(np.median(r["individual_density"]), 1.0, rtol=1e-6)
    assert r["outside_walkable"] == 0


def test_density_is_per_walkable_square_metre():
    m = grid()
    area = shapely.box(-1.5, -1.5, 1.5, 1.5)
    walk = BOX.difference(shapely.box(-1.5, 0.6, 1.5, 1.5))   # an obstacle over part of the area
    r = crowd_measures(m, area=area, walkable=walk, sample_dt=3.0)
    assert r["walkable_m2"] == pytest.approx(9 - 2.7)
    inside = r["count"][0]                                     # the row at y = 1 is inside the obstacle
    assert np.isclose(r["classic_density"][0], inside / 9 * 9 / 6.3)
    assert r["outside_walkable"] >= 3


def test_measurement_area_covers_every_position_with_the_margin():
    m = grid()
    a = measurement_area([m], margin=0.5)
    pts = shapely.points(m.positions[m.present])
    assert shapely.contains(a, pts).all()
    assert a.equals(a.convex_hull)
    assert a.buffer(-0.49).covers(shapely.MultiPoint(m.positions[m.present]).convex_hull)
    line = marching_group(3, 5, columns=3)               # three in a row at one frame: a line
    assert measurement_area([line.window(0, 1)]).area > 0


def fd(density, speed):
    return {"individual_density": np.asarray(density, float), "individual_speed": np.asarray(speed, float)}


def test_same_relation_is_kept_and_a_faster_crowd_is_not():
    rng = np.random.default_rng(0)
    d = rng.uniform(0.2, 3, 400)
    v = 1.4 - 0.3 * d
    same = compare_fundamental_diagrams(fd(d, v), fd(d, v))
    assert same["kept"] and same["compared"] >= 1 and same["max_abs_shift"] == 0
    fast = compare_fundamental_diagrams(fd(d, v), fd(d, 1.2 * v))
    assert not fast["kept"] and np.isclose(fast["max_rel_shift"], 0.2)
    assert fast["mean_shift"] > 0
    near = compare_fundamental_diagrams(fd(d, v), fd(d, 1.05 * v))
    assert near["kept"] and np.isclose(near["max_rel_shift"], 0.05)


def test_too_few_samples_compare_nothing_and_keep_nothing():
    r = compare_fundamental_diagrams(fd([1, 2], [1, 1]), fd([1, 2], [1, 1]))
    assert r["compared"] == 0 and not r["kept"] and np.isnan(r["max_rel_shift"])


def test_review_measures_and_summary():
    a, b = grid(1.0), grid(1.3)
    r = review_measures(a, b, area=[(-1.5, -1.5), (1.5, -1.5), (1.5, 1.5), (-1.5, 1.5)], sample_dt=1.0)
    assert r["area"].shape[1] == 2
    s = summary(r)
    assert s["original"]["mean_speed"] == pytest.approx(1.0, rel=1e-6)
    assert s["edited"]["mean_speed"] == pytest.approx(1.3, rel=1e-6)
    assert s["area_m2"] == pytest.approx(9.0)
    assert set(s["speed_density"]) >= {"kept", "tolerance", "bins", "max_rel_shift"}
    assert cm._mean([np.nan]) is None
