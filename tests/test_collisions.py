"""§6.1: collisions between individuals and with obstacles, checked independently.

The checks here never call the solver's closest-approach code: they sample
the piecewise-linear trajectories densely in time and measure distances and
obstacle membership directly.
"""
import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.post.collisions import Trajectories, avoid_collisions
from solver.post.collisions.contacts import contacts_list, find_contacts
from solver.dev.figures import fig8_two_groups, fig9_narrow_opening
from solver.motion import Motion
from solver.post.obstacles import Circle, ConvexPolygon, obstacle_from_dict
from solver.post.postprocess import postprocess
from solver.dev.synth import marching_group

SUB = 101  # samples per interval of the dense check


def dense_points(g, z, sub=SUB):
    """(K, N, 2) positions on the piecewise-linear trajectories at `sub` times per
    interval, NaN where an individual is not on a segment."""
    P = g.to_array(z)
    s = np.linspace(0.0, 1.0, sub)[:, None, None]
    out = [P[i][None] * (1 - s) + P[i + 1][None] * s for i in range(g.T - 1)]
    X = np.concatenate(out)
    both = np.concatenate([np.repeat((~np.isnan(P[i, :, 0]) & ~np.isnan(P[i + 1, :, 0]))[None], sub, 0)
                           for i in range(g.T - 1)])
    X[~both] = np.nan
    return X


def closest_pair_distance(X):
    """Smallest distance between two individuals at one sampled time."""
    D = np.linalg.norm(X[:, :, None, :] - X[:, None, :, :], axis=3)
    n = X.shape[1]
    D[:, np.arange(n), np.arange(n)] = np.inf
    return np.nanmin(D)


def inside_circle(X, center, radius, tol=1e-7):
    z = X[..., 0] + 1j * X[..., 1]
    return np.abs(z - complex(*center)) < radius - tol


def inside_convex(X, corners, tol=1e-7):
    """Strictly inside a counter-clockwise convex polygon (half-plane test)."""
    c = np.asarray(corners, float)
    inside = np.ones(X.shape[:-1], bool)
    for k in range(len(c)):
        a, b = c[k], c[(k + 1) % len(c)]
        cross = (b[0] - a[0]) * (X[..., 1] - a[1]) - (b[1] - a[1]) * (X[..., 0] - a[0])
        inside &= cross / np.hypot(*(b - a)) > tol
    return inside


@pytest.fixture(scope="module")
def fig8():
    case = fig8_two_groups()
    return case, avoid_collisions(case.graph, case.positions, threshold=case.threshold)


@pytest.fixture(scope="module")
def fig9():
    case = fig9_narrow_opening()
    return case, avoid_collisions(case.graph, case.positions, threshold=case.threshold,
                                  obstacles=case.obstacles)


def test_fig8_groups_collide_before_the_pass(fig8):
    case, _ = fig8
    assert closest_pair_distance(dense_points(case.graph, case.positions)) < 0.5 * case.threshold


def test_fig8_every_pair_keeps_the_threshold_at_every_time(fig8):
    case, res = fig8
    assert res.converged and res.reason == "resolved" and res.remaining == []
    assert closest_pair_distance(dense_points(case.graph, res.positions)) >= case.threshold - 1e-6


def test_fig8_first_and_last_frames_are_held(fig8):
    case, res = fig8
    g = case.graph
    ends = np.r_[g.vid[0], g.vid[-1]]
    np.testing.assert_allclose(res.positions[ends], case.positions[ends], atol=1e-12)
    assert np.abs(res.positions - case.positions).max() > 0.1 * case.threshold


def test_fig9_group_squeezes_through_the_opening(fig9):
    case, res = fig9
    X0 = dense_points(case.graph, case.positions)
    before = sum(inside_circle(X0, (o.center.real, o.center.imag), o.radius).sum() for o in case.obstacles)
    assert before > 100                        # the input walks straight into both pillars
    assert res.converged and res.remaining == []
    X = dense_points(case.graph, res.positions)
    for o in case.obstacles:
        assert not inside_circle(X, (o.center.real, o.center.imag), o.radius).any()
    assert closest_pair_distance(X) >= case.threshold - 1e-6
    # the group had to elongate: at the pillars' x it is narrower than the gap
    xc = case.obstacles[0].center.real
    near = np.abs(X[..., 0] - xc) < 0.1
    assert np.nanmax(np.abs(X[..., 1][near])) < 0.6 + 1e-6


def test_trajectory_through_a_square_is_pushed_out():
    m = marching_group(3, 301, fps=30, speed=1.3, columns=3)   # 3 abreast along +x
    g = MotionGraph(m)
    square = ConvexPolygon([(4, -0.6), (4, 0.6), (6, 0.6), (6, -0.6)], name="box")  # clockwise input
    res = avoid_collisions(g, threshold=0.5, obstacles=[square])
    assert res.converged
    X = dense_points(g, res.positions)
    assert not inside_convex(X, square.points).any()
    assert inside_convex(dense_points(g, g.pos), square.points).any()


def test_closest_approach_time_and_distance_are_exact():
    # a walks +x along y = 0, b walks +y along x = 6.5, passing 0.2 m behind a's path
    t = np.arange(301) / 30.0
    a = np.stack([1.3 * t, 0 * t], axis=1)
    b = np.stack([0 * t + 6.5, 1.3 * t - 6.5 - 0.2], axis=1)
    g = MotionGraph(Motion(np.stack([a, b], axis=1), ["a", "b"], 30.0))
    found = find_contacts(Trajectories(g), g.pos, threshold=1.0).contacts()
    contacts = contacts_list(g, found)
    c = min(contacts, key=lambda c: c.distance)
    # relative position r(t) = (1.3 t - 6.5, 6.7 - 1.3 t): closest at t = 5.077 s
    t_star = (6.5 + 6.7) / (2 * 1.3)
    assert c.agents == ("a", "b")
    assert c.time == pytest.approx(t_star, abs=1e-9)
    assert c.distance == pytest.approx(0.2 / np.sqrt(2), abs=1e-9)
    assert c.frame == pytest.approx(t_star * 30, abs=1e-7)


def test_candidate_search_finds_what_all_pairs_finds():
    rng = np.random.default_rng(5)
    F, N = 181, 40
    t = np.arange(F) / 30.0
    start = rng.uniform(-6, 6, (N, 2))
    vel = rng.normal(0, 1.2, (N, 2))
    vel[0] = (9.0, 0.0)                              # one fast runner: long segments
    P = start[None] + vel[None] * t[:, None, None]
    g = MotionGraph(Motion(P, list(range(N)), 30.0))
    thr = 0.8
    found = find_contacts(Trajectories(g), g.pos, thr).contacts()
    got = {(int(a), int(b), int(i)) for a, b, i in zip(found.a, found.b, found.interval)}
    # brute force over all pairs, closest approach by dense sampling of each interval
    Q = g.to_array(g.pos)
    s = np.linspace(0, 1, 2001)[:, None]
    want = set()
    for i in range(g.T - 1):
        X = Q[i][None] * (1 - s[..., None]) + Q[i + 1][None] * s[..., None]
        for a in range(N):
            d = np.linalg.norm(X[:, a:a + 1] - X[:, a + 1:], axis=2).min(axis=0)
            for b in np.nonzero(d < thr - 1e-3)[0]:
                want.add((a, a + 1 + int(b), i))
    assert want, "the random scene should have contacts"
    assert want <= got


def test_unsatisfiable_threshold_ends_with_a_report():
    case = fig9_narrow_opening()
    res = avoid_collisions(case.graph, case.positions, threshold=1.5, obstacles=case.obstacles,
                           max_seconds=20)
    assert not res.converged
    assert res.reason in ("stuck", "stalled", "max_seconds")
    # the held first frame has neighbours 1 m apart: those pairs are named with their time
    at_start = [c for c in res.remaining_pairs if c.time == 0.0]
    assert at_start and all(c.distance < 1.5 for c in at_start)
    text = res.report()
    assert "remain" in text and f"individuals {at_start[0].agents[0]} and" in text


def test_iteration_cap_lists_exactly_the_remaining_collisions():
    case = fig8_two_groups()
    g = case.graph
    res = avoid_collisions(g, case.positions, threshold=case.threshold, max_iterations=1)
    assert res.reason == "max_iterations" and res.iterations == 1 and not res.converged
    assert res.remaining
    P = g.to_array(res.positions)
    idx = {a: k for k, a in enumerate(g.ids)}
    for c in res.remaining:
        a, b = (idx[x] for x in c.agents)
        i, s = c.interval, c.s
        pa = (1 - s) * P[i, a] + s * P[i + 1, a]
        pb = (1 - s) * P[i, b] + s * P[i + 1, b]
        assert np.linalg.norm(pa - pb) == pytest.approx(c.distance, abs=1e-9)
        assert c.distance < case.threshold
        assert c.time == pytest.approx(g.times[i] + s * g.dt)
    # and nothing else is closer: every dense-check violation is near a listed contact
    X = dense_points(g, res.positions, sub=21)
    D = np.linalg.norm(X[:, :, None] - X[:, None], axis=3)
    D[:, np.arange(g.N), np.arange(g.N)] = np.inf
    k, a, b = np.nonzero(D < case.threshold - 1e-6)
    listed = {(idx[c.agents[0]], idx[c.agents[1]]) for c in res.remaining}
    assert {(min(p, q), max(p, q)) for p, q in zip(a, b)} <= listed


def test_pin_inside_an_obstacle_is_an_error():
    m = marching_group(4, 181, fps=30, speed=1.3)
    g = MotionGraph(m)
    ed = Editor(g)
    ed.pin(0, 0)
    ed.pin(0, 3, at=(3.0, 0.0))
    ed.solve()
    with pytest.raises(StvizError, match=r"individual 0 at plane 4.*inside obstacle 'rock'"):
        postprocess(g, ed.positions, obstacles=[Circle((3.0, 0.0), 0.5, "rock")], threshold=0.5,
                    held=list(ed.fixed))


def test_editor_result_feeds_the_postprocess_and_pins_stay():
    m = marching_group(9, 241, fps=30, speed=1.3, spacing=1.0)   # 3 x 3, lanes y = -1, 0, 1
    g = MotionGraph(m)
    ed = Editor(g)
    for a in range(9):
        ed.pin(a, 0)
        ed.pin(a, g.T - 1)
    mid = g.T // 2
    for a, b in ((3, 5), (5, 3)):                    # two outer lanes swap half-way
        p, q = g.pos[g.vertex(a, mid)], g.pos[g.vertex(b, mid)]
        ed.drag(a, mid, (p.real, q.imag))
    ed.solve()
    assert closest_pair_distance(dense_points(g, ed.positions)) < 0.9
    res = postprocess(g, ed.positions, threshold=0.9, held=list(ed.fixed))
    assert res.ok
    pinned = np.array(sorted(ed.fixed))
    np.testing.assert_allclose(res.positions[pinned], ed.positions[pinned], atol=1e-12)
    assert closest_pair_distance(dense_points(g, res.positions)) >= 0.9 - 1e-6


def test_progress_reports_each_pass_and_can_cancel():
    case = fig8_two_groups()
    seen = []

    def progress(stage, it, info):
        seen.append((stage, it, info["pairs"]))
        return it < 2

    res = avoid_collisions(case.graph, case.positions, threshold=case.threshold, progress=progress)
    assert res.reason == "cancelled" and res.iterations == 2
    assert [s[1] for s in seen] == [0, 1, 2] and seen[0][2] > 0
    assert {"detect_s", "solve_s"} <= set(res.timings)


def test_obstacle_geometry():
    sq = ConvexPolygon([(0, 0), (2, 0), (2, 2), (0, 2)], "sq")
    p = np.array([0.5 + 1j, 3 + 1j, 1 + 1j])
    np.testing.assert_allclose(sq.depth(p), [0.5, -1.0, 1.0])
    q, n = sq.nearest_boundary(p[:1])
    assert q[0] == pytest.approx(0 + 1j) and n[0] == pytest.approx(-1)
    # deepest point of a segment crossing the square diagonally: analytic vs sampled
    s, d = sq.deepest_on_segments(np.array([-1 - 0.5j]), np.array([3 + 2.5j]))
    ss = np.linspace(0, 1, 100001)
    dense = sq.depth(-1 - 0.5j + ss * (4 + 3j))
    assert d[0] == pytest.approx(dense.max(), abs=1e-6)
    c = Circle((0, 0), 1.0, "c")
    s, d = c.deepest_on_segments(np.array([-2 + 0.5j]), np.array([2 + 0.5j]))
    assert s[0] == pytest.approx(0.5) and d[0] == pytest.approx(0.5)


@pytest.mark.parametrize("spec, match", [
    ({"type": "polygon", "name": "L-shape",
      "points": [[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]}, "L-shape.*not convex"),
    ({"type": "polygon", "name": "star",
      "points": [[0, 1], [0.59, -0.81], [-0.95, 0.31], [0.95, 0.31], [-0.59, -0.81]]},
     "star.*crosses itself"),
    ({"type": "polygon", "name": "flat", "points": [[0, 0], [1, 0], [2, 0]]}, "flat.*zero area"),
    ({"type": "circle", "name": "dot", "center": [0, 0], "radius": 0}, "dot.*radius"),
    ({"type": "ellipse", "name": "egg"}, "egg.*type"),
])
def test_bad_obstacles_are_named(spec, match):
    with pytest.raises(StvizError, match=match):
        obstacle_from_dict(spec)
