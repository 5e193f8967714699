"""§4: the two-step editing solve, measured."""
import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.dev.synth import marching_group, two_rows


def rigid(z, angle, shift, scale=1.0):
    return scale * np.exp(1j * angle) * z + shift


@pytest.fixture(scope="module")
def group():
    return MotionGraph(marching_group(12, 241, fps=30, path="s", jitter=0.05, seed=3))


def test_no_constraint_moved_reproduces_input(group):
    g = group
    ed = Editor(g)
    for a in (0, 5, 11):
        ed.pin(a, 0)
        ed.pin(a, g.T - 1)
    P = ed.solve()
    assert np.nanmax(np.abs(P - g.to_array(g.pos))) < 1e-9
    assert np.array_equal(np.isnan(P), np.isnan(g.to_array(g.pos)))


def test_no_constraint_at_all_is_identity(group):
    P = Editor(group).solve()
    np.testing.assert_array_equal(P, group.to_array(group.pos))


@pytest.mark.parametrize("steps", [True, False])
def test_pins_moved_rigidly_move_everything_rigidly(group, steps):
    g = group
    ed = Editor(g, scale_compensation=steps)
    target = rigid(g.pos, 0.7, 3 - 2j)
    for a, s in ((0, 0), (7, 3), (11, g.T - 1), (4, g.T // 2)):
        v = g.vertex(a, s)
        ed.pin(a, s, at=(target[v].real, target[v].imag))
    ed.solve()
    assert np.max(np.abs(ed.positions - target)) < 1e-8


def test_step1_follows_a_similarity(group):
    g = group
    ed = Editor(g, scale_compensation=False)
    target = rigid(g.pos, -0.4, 1 + 5j, scale=1.7)
    for a, s in ((0, 0), (11, g.T - 1)):
        v = g.vertex(a, s)
        ed.drag(a, s, (target[v].real, target[v].imag))
    ed.solve()
    assert np.max(np.abs(ed.positions - target)) < 1e-8


def test_constraints_hold_after_each_step(group):
    g = group
    ed = Editor(g)
    ed.pin(0, 0)
    ed.pin(11, 0)
    ed.drag(5, g.T - 1, (30.0, 12.0))
    ed.constrain_velocity(3, 2, (1.0, 0.5))
    ed.constrain_relative(8, 9, 4, (0.0, 2.0))
    ed.constrain_line(6, g.T - 2, (0.0, 10.0), (1.0, 1.0))
    ed.solve()
    assert ed.constraint_residual(g.pos + ed.d1) < 1e-9
    assert ed.constraint_residual() < 1e-9
    # and the constraints mean what they say
    z = ed.positions
    v0, v1 = g.vertex(3, 2), g.vertex(3, 3)
    assert abs((z[v1] - z[v0]) / g.dt - (1.0 + 0.5j)) < 1e-9
    assert abs(z[g.vertex(8, 4)] - z[g.vertex(9, 4)] - 2j) < 1e-9
    p = z[g.vertex(6, g.T - 2)]
    assert abs(((p - 10j) * np.conj(1 + 1j)).imag) < 1e-9
    assert abs(z[g.vertex(5, g.T - 1)] - (30 + 12j)) < 1e-9


def test_drag_reuses_factorization_and_matches_fresh_solve(group):
    g = group
    ed = Editor(g)
    ed.pin(0, 0)
    ed.pin(11, 0)
    ed.drag(5, g.T - 1, (20.0, 5.0))
    ed.solve()
    assert ed.stats["refactored"]
    ed.drag(5, g.T - 1, (22.0, 7.0))
    P = ed.solve()
    assert not ed.stats["refactored"]
    fresh = Editor(g)
    fresh.pin(0, 0)
    fresh.pin(11, 0)
    fresh.drag(5, g.T - 1, (22.0, 7.0))
    assert np.nanmax(np.abs(fresh.solve() - P)) < 1e-9


def test_single_drag_translates_rigidly(group):
    g = group
    ed = Editor(g)
    v = g.vertex(4, 3)
    ed.drag(4, 3, (g.pos[v].real + 2.5, g.pos[v].imag - 1.0))
    ed.solve()
    np.testing.assert_allclose(ed.positions - g.pos, 2.5 - 1j, atol=1e-12)


def _triangle_area_error(g, P):
    tri = g.triangles
    z0 = g.pos[tri]
    Pz = P[..., 0] + 1j * P[..., 1]
    z1 = Pz[g.vsample[tri], g.vagent[tri]]
    area = lambda z: 0.5 * np.abs(((z[:, 1] - z[:, 0]).conj() * (z[:, 2] - z[:, 0])).imag)
    return np.abs(area(z1) / area(z0) - 1)


def test_fig3_scale_compensation_keeps_triangle_size():
    g = MotionGraph(two_rows(n_frames=181))
    errs = {}
    for sc in (False, True):
        ed = Editor(g, scale_compensation=sc)
        for a in range(5):
            ed.pin(a, 0)
        v = g.vertex(1, g.T - 1)
        ed.drag(1, g.T - 1, (g.pos[v].real, 4.0))
        errs[sc] = _triangle_area_error(g, ed.solve()).mean()
    # measured: 0.249 without compensation, 0.125 with it
    assert errs[False] > 0.2
    assert errs[True] < 0.14
    assert errs[True] < 0.6 * errs[False]


def _heading_and_formation(g, P):
    P0 = g.to_array(g.pos)
    c, c0 = P.mean(axis=1), P0.mean(axis=1)
    h = lambda c: np.arctan2(*(c[-1] - c[-2])[::-1])
    za = (P0[-1] - P0[-1].mean(0)) @ [1, 1j]
    zb = (P[-1] - P[-1].mean(0)) @ [1, 1j]
    return np.degrees(h(c) - h(c0)), np.degrees(np.angle(np.sum(np.conj(za) * zb)))


def test_fig5_spatiotemporal_term_turns_formation_with_heading():
    g = MotionGraph(marching_group(9, 301, fps=30, columns=3))
    out = {}
    for beta in (0.0, 1.0):
        ed = Editor(g, beta=beta)
        for a in range(9):
            ed.pin(a, 0)
            ed.pin(a, 1)
        v = g.vertex(4, g.T - 1)
        ed.drag(4, g.T - 1, (g.pos[v].real - 3, g.pos[v].imag + 6))
        out[beta] = _heading_and_formation(g, ed.solve())
    heading, formation = out[1.0]
    assert heading > 30                      # the group turned left
    assert abs(formation - heading) < 5      # measured 0.3 degrees
    heading0, formation0 = out[0.0]
    assert abs(formation0 - heading0) > 45   # measured 148 degrees


def test_conflicting_constraints_are_named(group):
    g = group
    ed = Editor(g)
    ed.pin(2, 3)
    ed.constrain_line(2, 3, (0.0, 0.0), (1.0, 0.0))
    with pytest.raises(StvizError, match="redundant or conflicting.*individual 2"):
        ed.solve()


def test_constraint_sets_are_values_a_caller_can_put_back(group):
    """The Editor keeps no undo history (issue 18: the session has its own); its
    constraints are an immutable value a caller can keep and put back."""
    g = group
    ed = Editor(g)
    ed.pin(0, 0)
    ed.drag(5, 4, (9.0, 9.0))
    ed.solve()
    before = ed.constraints
    ed.drag(5, 4, (12.0, 9.0))   # same gesture
    ed.pin(3, 1)
    assert set(before.points) == {g.vertex(0, 0), g.vertex(5, 4)}      # untouched by the edits
    assert before.points[g.vertex(5, 4)] == ("drag", 9 + 9j)
    ed.set_constraints(before)
    np.testing.assert_allclose(ed.fixed[g.vertex(5, 4)], 9 + 9j)
    assert g.vertex(3, 1) not in ed.fixed
    assert not hasattr(ed, "undo") and not hasattr(ed, "history_depth")


def test_bad_weights_are_named(group):
    with pytest.raises(StvizError, match="alpha must be >= 0"):
        Editor(group, alpha=-1)
    ed = Editor(group)
    with pytest.raises(StvizError, match="not present|outside"):
        ed.pin(0, group.T + 3)
    with pytest.raises(StvizError, match="no individual with id 'nobody'"):
        ed.drag("nobody", 0, (0, 0))
    with pytest.raises(StvizError, match="finite"):
        ed.drag(0, 0, (np.nan, 0))


@pytest.mark.parametrize("general", [False, True])
def test_elimination_and_schur_paths_agree(group, monkeypatch, general):
    import solver.editor as E
    g = group
    out = {}
    for limit in (10_000, 0):                 # Schur path, then elimination path
        monkeypatch.setattr(E, "ELIMINATE_ABOVE", limit)
        ed = Editor(g)
        for a in range(12):
            ed.pin(a, 0)
        ed.drag(5, g.T - 1, (25.0, 9.0))
        ed.drag(7, g.T - 2, (22.0, 6.0))
        if general:
            ed.constrain_velocity(3, 4, (1.2, 0.3))
            ed.constrain_line(9, g.T - 1, (0.0, 7.0), (1.0, 0.2))
        ed.solve()
        assert ed._mode == ("schur" if limit else "eliminate")
        assert ed.constraint_residual() < 1e-9
        ed.drag(5, g.T - 1, (26.0, 9.5))      # a drag update in each mode
        ed.solve()
        assert not ed.stats["refactored"]
        out[limit] = ed.positions.copy()
    assert np.max(np.abs(out[10_000] - out[0])) < 1e-8
