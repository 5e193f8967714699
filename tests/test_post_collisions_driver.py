"""solver.post.collisions.driver: avoid_collisions resolves contacts, measured on
the piecewise-linear trajectories (no pair below the threshold, no point inside
an obstacle), keeps held vertices, stops with a named reason, checks its input."""
import numpy as np
import pytest

from collision_common import dense_min_distance, head_on, plane, track
from solver.errors import StvizError
from solver.post.collisions.driver import CollisionResult, avoid_collisions
from solver.post.obstacles import Circle, ConvexPolygon


def test_a_head_on_pair_ends_at_least_the_threshold_apart():
    g = head_on(offset=0.2)
    res = avoid_collisions(g, threshold=0.5)
    assert isinstance(res, CollisionResult) and res.converged and res.reason == "resolved"
    assert res.remaining == [] and res.iterations >= 1
    assert dense_min_distance(g, res.positions) >= 0.5 - 1e-6
    held = np.r_[plane(g, 0), plane(g, -1)]
    assert np.array_equal(res.positions[held], g.pos[held])
    assert res.history[0]["pairs"] == 1 and res.history[-1]["pairs"] == 0
    assert "resolved after" in res.report() and "0 pair contacts" in res.report()


def test_pinned_vertices_stay_and_the_rest_gives_way():
    g = head_on(offset=0.2)
    pin = [g.vertex("w0", 4), g.vertex("w0", 5)]
    res = avoid_collisions(g, threshold=0.5, held=pin)
    assert res.converged and dense_min_distance(g, res.positions) >= 0.5 - 1e-6
    assert np.array_equal(res.positions[pin], g.pos[pin])
    moved = np.abs(res.positions - g.pos)
    assert moved[track(g, 1)].max() > 0.1            # w1 stepped aside


def test_no_point_ends_inside_an_obstacle():
    g = head_on(offset=3.0)
    ob = ConvexPolygon([(4, -0.3), (5, -0.3), (5, 0.3), (4, 0.3)], name="box")
    res = avoid_collisions(g, threshold=0.5, obstacles=[ob])
    assert res.converged
    s = np.linspace(0, 1, 401)[:, None]
    w0 = track(g, 0)
    a, b = w0[:-1], w0[1:]
    pts = ((1 - s) * res.positions[a] + s * res.positions[b]).ravel()
    assert ob.depth(pts).max() <= 1e-6


def test_contacts_between_held_vertices_only_are_stuck_and_listed():
    g = head_on(offset=0.2, planes=2)                # two planes: every vertex is an end
    res = avoid_collisions(g, threshold=0.5)
    assert not res.converged and res.reason == "stuck"
    assert len(res.remaining_pairs) == 1 and res.remaining_penetrations == []
    assert np.array_equal(res.positions, g.pos)
    rep = res.report()
    assert "stuck" in rep and "only held vertices" in rep and "w0 and w1 0.200 m apart" in rep


def test_limits_stop_the_run_and_keep_the_best_state():
    g = head_on(offset=0.0)
    res = avoid_collisions(g, threshold=0.5, max_iterations=1)
    assert res.iterations <= 1
    if not res.converged:
        assert res.reason == "max_iterations" and "max_iterations" in res.report()
    calls = []
    res = avoid_collisions(g, threshold=0.5, progress=lambda *a: calls.append(a) or False)
    assert res.reason == "cancelled" and res.iterations == 0 and len(calls) == 1
    assert calls[0][0] == "collisions" and calls[0][2]["pairs"] == 1


def test_a_held_vertex_inside_an_obstacle_is_named():
    g = head_on(offset=3.0)
    with pytest.raises(StvizError, match=r"individual w0 at plane 1 \(frame 0\) is held.*'rock'"):
        avoid_collisions(g, obstacles=[Circle((0, 0), 0.3, name="rock")])


@pytest.mark.parametrize("kw, msg", [
    (dict(threshold=-1), "threshold"), (dict(threshold=np.nan), "threshold"),
    (dict(max_rows=0), "max_rows"), (dict(max_iterations=1.5), "max_iterations"),
    (dict(patience=-1), "patience"), (dict(max_seconds=0), "max_seconds"),
    (dict(clearance=-0.1), "clearance"), (dict(max_move=0), "max_move"),
])
def test_bad_parameters_are_named(kw, msg):
    with pytest.raises(StvizError, match=msg):
        avoid_collisions(head_on(), **kw)
    with pytest.raises(StvizError, match="needs a MotionGraph"):
        avoid_collisions("graph")
