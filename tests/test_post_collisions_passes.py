"""solver.post.collisions.passes: one constrained pass moves only free vertices of
the trajectories its rows touch, makes every (uncapped) row hold, and moves
nothing without contacts."""
import numpy as np

from collision_common import head_on, track
from solver.post.collisions.contacts import Trajectories, default_held, find_contacts
from solver.post.collisions.passes import _solve_pass


def rows_hold(f, z, tol=1e-8):
    used = f.verts >= 0
    val = np.where(used, f.coef * z[np.where(used, f.verts, 0)], 0).sum(axis=1).real
    return val >= f.target - tol


def test_one_pass_makes_its_rows_hold_and_keeps_held_and_untouched_vertices():
    g = head_on(offset=0.2, extra=[(0, 8, 9, 8)])     # w2 far away
    tr = Trajectories(g)
    held = default_held(g)
    f = find_contacts(tr, g.pos, 0.5)
    assert not rows_hold(f, g.pos).all()
    d, movable, info = _solve_pass(tr, g.pos, held, f, max_move=0.5)
    assert movable.all() and info["rows"] == len(f.kind) and info["unknowns"] > 0
    assert rows_hold(f, g.pos + d).all()
    assert not d[held].any() and not d[track(g, 2)].any()
    assert np.abs(d).max() < 0.5                      # a small, local push


def test_the_push_is_split_between_the_two_and_minimal():
    g = head_on(offset=0.2)
    tr = Trajectories(g)
    f = find_contacts(tr, g.pos, 0.5)
    d, _, _ = _solve_pass(tr, g.pos, default_held(g), f, max_move=0.5)
    a, b = np.abs(d[track(g, 0)]).max(), np.abs(d[track(g, 1)]).max()
    assert np.isclose(a, b, rtol=1e-6)                # symmetric scene, symmetric answer
    # the pair's separation grew by the asked 10 % of the threshold, not more
    k = np.nonzero(~f.guard)[0][0]
    row = lambda z: (f.coef[k] * z[f.verts[k]]).sum().real
    assert np.isclose(row(g.pos + d), f.target[k], atol=1e-8)


def test_nothing_to_do_moves_nothing():
    g = head_on(offset=2.0)
    tr = Trajectories(g)
    f = find_contacts(tr, g.pos, 0.5)
    d, movable, info = _solve_pass(tr, g.pos, default_held(g), f, max_move=0.5)
    assert not d.any() and info["rows"] == 0


def test_rows_on_held_vertices_only_cannot_act():
    g = head_on(offset=0.2, planes=2)
    tr = Trajectories(g)
    f = find_contacts(tr, g.pos, 0.5)
    d, movable, info = _solve_pass(tr, g.pos, default_held(g), f, max_move=0.5)
    assert not movable.any() and not d.any()


def test_max_move_caps_a_pass():
    g = head_on(offset=0.0)
    tr = Trajectories(g)
    f = find_contacts(tr, g.pos, 2.0)
    d, _, _ = _solve_pass(tr, g.pos, default_held(g), f, max_move=0.01)
    assert 0 < np.abs(d).max() <= 0.05
