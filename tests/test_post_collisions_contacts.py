"""solver.post.collisions.contacts: closest approaches found analytically (they
match a dense sampling), one contact per pair per interval, obstacle depths,
held vertices, readable records."""
import numpy as np
import pytest

from collision_common import dense_min_distance, head_on, plane
from solver.errors import StvizError
from solver.post.collisions.contacts import (GUARD, STEP, OVERSHOOT, Contact, Trajectories,
                                             contacts_list, default_held, find_contacts)
from solver.post.obstacles import Circle


def test_trajectories_segments_and_ends():
    g = head_on()
    tr = Trajectories(g)
    assert len(tr.seg_i) == 2 * (g.T - 1)
    assert np.array_equal(tr.seg_v1 - tr.seg_v0 > 0, np.ones(len(tr.seg_i), bool))
    assert tr.first.sum() == 2 and tr.last.sum() == 2
    assert set(np.nonzero(tr.first)[0]) == set(plane(g, 0)) and set(np.nonzero(tr.last)[0]) == set(plane(g, -1))
    assert len(tr.tri_v) == 2 * (g.T - 2)


def test_closest_approach_is_exact_and_matches_dense_sampling():
    g = head_on(offset=0.2)
    f = find_contacts(Trajectories(g), g.pos, threshold=0.5)
    assert f.n_pairs == 1 and f.n_obstacle == 0
    k = np.nonzero(~f.guard)[0][0]
    assert f.interval[k] == 4 and np.isclose(f.s[k], 0.5)
    assert np.isclose(f.value[k], 0.2) and np.isclose(dense_min_distance(g, g.pos), 0.2)
    # the row is the pair's separation along n, and asks 10 % of the threshold more
    row = (f.coef[k] * g.pos[f.verts[k]]).sum().real
    assert np.isclose(row, 0.2) and np.isclose(f.target[k], 0.2 + STEP * 0.5)


def test_target_is_capped_just_beyond_the_threshold_and_guard_rows_are_not_contacts():
    g = head_on(offset=0.48)
    f = find_contacts(Trajectories(g), g.pos, threshold=0.5)
    k = np.nonzero(~f.guard)[0][0]
    assert np.isclose(f.target[k], (1 + OVERSHOOT) * 0.5)
    g = head_on(offset=0.52)                          # within the guard band, not a contact
    f = find_contacts(Trajectories(g), g.pos, threshold=0.5)
    assert f.n_contacts == 0 and f.guard.sum() == 1
    assert 0.52 < (1 + GUARD) * 0.5
    assert find_contacts(Trajectories(g), g.pos, threshold=0.4).guard.sum() == 0


def test_meeting_at_a_plane_counts_once():
    g = head_on(offset=0.1, planes=11)                # they pass each other exactly at plane 5
    f = find_contacts(Trajectories(g), g.pos, threshold=0.5).contacts()
    assert f.n_pairs == 1 and np.isclose(f.value[0], 0.1)


def test_obstacle_penetration_is_the_deepest_point_of_a_segment():
    g = head_on(offset=3.0)
    ob = Circle((4.5, 0.1), 0.3, name="post")
    f = find_contacts(Trajectories(g), g.pos, threshold=0.5, obstacles=[ob])
    assert f.n_obstacle == 1 and f.n_pairs == 0
    k = np.nonzero((f.kind == 1) & ~f.guard)[0][0]
    assert np.isclose(f.value[k], 0.2) and f.interval[k] == 4 and np.isclose(f.s[k], 0.5)
    c = contacts_list(g, f.contacts(), [ob])
    assert c[0].kind == "obstacle" and c[0].obstacle == "post" and c[0].agents == ("w0",)
    assert "w0 0.200 m inside obstacle 'post' at t=4.500 s" in str(c[0])
    # clearance grows the obstacle
    f2 = find_contacts(Trajectories(g), g.pos, threshold=0.5, obstacles=[ob], clearance=0.1)
    assert np.isclose(f2.value[~f2.guard & (f2.kind == 1)][0], 0.3)


def test_contacts_list_gives_time_and_frame_in_order():
    g = head_on(offset=0.2, extra=[(0, 5, 9, 5.3)])
    ob = Circle((1.5, 5.05), 0.2, name="c")          # mid-segment of w2 at t = 1.5
    f = find_contacts(Trajectories(g), g.pos, threshold=0.5, obstacles=[ob]).contacts()
    c = contacts_list(g, f, [ob])
    assert [x.kind for x in c] == ["obstacle", "pair"]
    assert [x.time for x in c] == sorted(x.time for x in c)
    assert isinstance(c[1], Contact) and c[1].agents == ("w0", "w1")
    assert np.isclose(c[1].time, 4.5) and np.isclose(c[1].frame, 4.5)
    assert str(c[1]) == "individuals w0 and w1 0.200 m apart at t=4.500 s (frame 4.5)"


def test_default_held():
    g = head_on()
    h = default_held(g)
    assert h.sum() == 4 and h[plane(g, 0)].all() and h[plane(g, -1)].all()
    assert np.array_equal(default_held(g, "clip"), h)
    assert default_held(g, extra=[g.vertex("w0", 3)]).sum() == 5
    with pytest.raises(StvizError, match="hold must be"):
        default_held(g, "none")
    with pytest.raises(StvizError, match=r"held vertices must be in 0\.\.19"):
        default_held(g, extra=[20])


def test_no_threshold_no_obstacles_finds_nothing():
    g = head_on(offset=0.0)
    f = find_contacts(Trajectories(g), g.pos, threshold=0)
    assert f.n_contacts == 0 and len(f.kind) == 0 and f.verts.shape == (0, 4)
