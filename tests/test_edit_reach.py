"""solver/edit/reach.py: an edit's reach (issue 20 item 5), measured.

* outside the reach no vertex moves (<= 1e-9 m); inside, the result equals §4's
  two steps with every outside vertex held, built here independently: the
  real KKT system of Eq. 4 and Eq. 9 on the inside vertices, solved by scipy;
* a reach that covers the whole piece is today's solve bit for bit;
* the reach is measured from the constrained vertex's plane (seconds) and from
  the constrained individual at each plane (metres);
* hostile reaches: <= 0, NaN, not a number, empty, unknown keys -> StvizError;
  a reach smaller than anything: only the constraint's own vertex moves;
* no (V, rows) dense matrix on a larger graph (allocation measured).
"""
import math
import tracemalloc

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver import MotionGraph
from solver.dev.synth import marching_group
from solver.edit import Constraints, Problem
from solver.edit import constraints as C
from solver.edit import reach as R
from solver.editor import Editor
from solver.errors import StvizError


def crowd(n=24, seconds=60, groups=None):
    return MotionGraph(marching_group(n, int(seconds * 30) + 1, seed=3, spacing=1.2), groups=groups)


def real_kkt(L, b, rows, h):
    """min d^H L d - 2 Re(d^H b) subject to Re(gamma_j^H d) = h_j, as a real KKT
    system in (x, y) solved by scipy (L complex Hermitian sparse)."""
    A, B = sp.csr_matrix(L.real), sp.csr_matrix(L.imag)
    n = L.shape[0]
    H = sp.bmat([[A, -B], [B, A]])
    Cm = sp.csr_matrix(np.array([np.r_[g.real, g.imag] for g in rows]).reshape(len(rows), 2 * n))
    K = sp.bmat([[2 * H, Cm.T], [Cm, None]]).tocsc()
    rhs = np.r_[2 * b.real, 2 * b.imag, h]
    u = spla.spsolve(K, rhs)
    return u[:n] + 1j * u[n:2 * n]


def reference(problem, cons, held):
    """§4 with the held vertices fixed (d = 0) and every constraint as a KKT row,
    on the vertices of the touched pieces not held (the inside)."""
    g = problem.graph
    touched = np.zeros(g.n_components, bool)
    touched[g.component[list(cons.points)]] = True
    for c in cons.general:
        touched[g.component[c.vertices]] = True
    I = np.nonzero(touched[g.component] & ~held)[0]
    pos = {v: k for k, v in enumerate(I)}
    rows, h = [], []
    for v, (_, t) in cons.points.items():
        for unit in (1.0, 1j):
            gam = np.zeros(len(I), complex)
            gam[pos[v]] = unit
            rows.append(gam)
            dv = t - g.pos[v]
            h.append(dv.real if unit == 1.0 else dv.imag)
    for c in cons.general:
        for j in range(c.coeffs.shape[0]):
            gam = np.zeros(len(I), complex)
            for vv, cc in zip(c.vertices, c.coeffs[j]):
                gam[pos[int(vv)]] += np.conj(cc)
            rows.append(gam)
            h.append(c.rhs[j] - (c.coeffs[j] @ g.pos[c.vertices]).real)
    h = np.array(h)
    L1 = sp.csr_matrix(problem.L1)[I][:, I]
    d1 = np.zeros(g.V, complex)
    d1[I] = real_kkt(L1, np.zeros(len(I), complex), rows, h)           # Eq. 4
    r = problem.fit.rotations(d1, displacement=True)                  # Eq. 8
    b2 = problem.fit.rhs_of(r)                                        # Eq. 10
    L2 = sp.csr_matrix(problem.L2)[I][:, I]
    d = np.zeros(g.V, complex)
    d[I] = real_kkt(L2, b2[I], rows, h)                               # Eq. 9
    return d


def test_outside_the_reach_nothing_moves_and_inside_is_the_restricted_solve():
    g = crowd()
    ed = Editor(g)
    mid = g.ids[12]
    s = g.T // 2
    v = g.vertex(mid, s)
    ed.drag(mid, s, (g.pos[v].real + 2.0, g.pos[v].imag + 1.0), reach={"seconds": 10, "metres": 5})
    ed.pin(g.ids[11], s, reach=(10, 5))
    ed.constrain_velocity(g.ids[13], s, (1.0, 0.3), reach=R.Spec(10, 5))
    ed.solve()
    assert ed.stats.mode == "reach"
    held = R.held_vertices(g, ed.constraints)
    inside = ~held
    # the reach, measured independently from each constrained vertex c: plane time
    # within 10 s of c's, within 5 m of c's individual at the vertex's own plane
    mine = np.zeros(g.V, bool)
    cs = list(ed.constraints.points) + list(ed.constraints.general[0].vertices)
    assert len(cs) == 4
    for c in cs:
        dt = np.abs(g.times[g.vsample] - g.times[g.vsample[c]])
        track = {int(g.vsample[u]): g.pos[u] for u in g.vertices_of(g.vagent[c])}
        near = np.array([abs(g.pos[u] - track[int(g.vsample[u])]) for u in range(g.V)])
        mine |= (dt <= 10 + 1e-9) & (near <= 5)
    assert np.array_equal(inside, mine)
    assert 0 < inside.sum() < 0.6 * g.V
    assert np.abs(ed.d[held]).max() <= 1e-9
    ref = reference(ed.problem(), ed.constraints, held)
    assert np.abs(ed.d - ref).max() < 1e-8
    assert ed.constraint_residual() < 1e-9
    # and it did something: the drag moved its neighbours inside
    assert np.sum(np.abs(ed.d[inside]) > 1e-3) > 10


def test_a_reach_covering_everything_is_todays_solve_bit_for_bit():
    g = crowd(12, 20)
    a, b = Editor(g), Editor(g)
    for ed, reach in ((a, None), (b, {"seconds": math.inf, "metres": 1e6})):
        ed.pin(g.ids[0], 0, reach=reach)
        ed.drag(g.ids[5], g.T - 1, (3.0, 4.0), reach=reach)
        ed.solve()
    assert b.constraints.reach is not None and R.prepare(b.problem(), b.constraints) is None
    assert a.stats.mode == b.stats.mode != "reach"
    assert np.array_equal(a.d, b.d)


def test_a_single_drag_with_a_reach_no_longer_slides_its_piece():
    g = crowd(12, 30)
    free, held = Editor(g), Editor(g)
    s = g.T // 2
    v = g.vertex(g.ids[6], s)
    target = (g.pos[v].real + 3.0, g.pos[v].imag)
    free.drag(g.ids[6], s, target)
    held.drag(g.ids[6], s, target, reach={"seconds": 5, "metres": 3})
    free.solve(), held.solve()
    assert np.allclose(free.d, 3.0)                  # the paper's solve: rigid translation
    far = R.held_vertices(g, held.constraints)
    assert far.sum() > g.V / 2 and np.abs(held.d[far]).max() == 0
    assert abs(held.d[v] - 3.0) < 1e-12


def test_pieces_keep_their_own_treatment():
    """A piece whose one drag reaches all of it translates as before; an untouched
    piece stays; a piece with a held vertex is solved."""
    g = crowd(12, 20, groups=[0] * 6 + [1] * 6)
    ed = Editor(g)
    a, b = g.ids[1], g.ids[8]
    ed.drag(a, 3, (0.0, 0.0), reach={"seconds": 1e9})                 # whole piece: translates
    ed.drag(b, 3, (5.0, 5.0), reach={"seconds": 2, "metres": 2})
    ed.solve()
    va = g.vertex(a, 3)
    pa = g.component == g.component[va]
    assert np.allclose(ed.d[pa], ed.d[va], atol=1e-12)
    held = R.held_vertices(g, ed.constraints)
    assert held[~pa].sum() > 0 and np.abs(ed.d[held]).max() == 0


@pytest.mark.parametrize("bad", [{"seconds": -1}, {"metres": 0}, {"seconds": float("nan")},
                                 {"seconds": "10"}, {"metres": True}, {}, {"second": 3},
                                 "10 s", [1, 2, 3]])
def test_a_bad_reach_is_named(bad):
    g = crowd(6, 10)
    with pytest.raises(StvizError, match="reach"):
        Editor(g).drag(g.ids[0], 2, (1.0, 1.0), reach=bad)
    with pytest.raises(StvizError, match="reach"):
        Editor(g).set_reach(bad)


def test_a_reach_that_holds_everything_else_moves_only_the_constraint():
    g = crowd(8, 12)
    ed = Editor(g)
    v = g.vertex(g.ids[3], 4)
    ed.drag(g.ids[3], 4, (g.pos[v].real + 1, g.pos[v].imag), reach={"seconds": 1e-6, "metres": 1e-6})
    ed.solve()
    moved = np.nonzero(np.abs(ed.d) > 0)[0]
    assert moved.tolist() == [v] and abs(ed.d[v] - 1) < 1e-12


def test_the_scene_default_and_a_constraints_own_reach():
    g = crowd(12, 30)
    ed = Editor(g)
    ed.set_reach({"seconds": 3, "metres": 2})
    ed.drag(g.ids[2], 5, (0.0, 0.0))
    ed.drag(g.ids[9], 20, (1.0, 1.0), reach={"seconds": 8})
    ed.solve()
    ins = ~R.held_vertices(g, ed.constraints)
    t = g.times[g.vsample]
    assert np.all(np.abs(t[ins & (t < 12)] - g.times[5]) <= 3 + 1e-9)
    late = ins & (t >= 12)
    assert np.all(np.abs(t[late] - g.times[20]) <= 8 + 1e-9)
    assert late.sum() == (np.abs(t - g.times[20]) <= 8 + 1e-9).sum()    # no metres: all of them
    ed.release(g.ids[9], 20)
    assert ed.constraints.reach.points == {}            # its own reach went with it
    ed.set_reach(None)
    assert ed.constraints.reach is None                 # nothing left: no reach at all


def test_extent_reports_how_far_the_edit_reached():
    g = crowd(16, 40)
    ed = Editor(g)
    s = g.T // 2
    v = g.vertex(g.ids[8], s)
    ed.drag(g.ids[8], s, (g.pos[v].real + 2, g.pos[v].imag), reach={"seconds": 10, "metres": 5})
    ed.solve()
    ext = R.extent(g, ed.constraints, ed.d)
    assert 0 < ext["seconds"] <= 10 + 1e-9 and 0 < ext["metres"] <= 5
    moved = np.abs(ed.d) > R.MOVED_TOL
    assert ext["moved"] == moved.sum() and ext["individuals"] == len(set(g.vagent[moved]))
    free = Editor(g)
    free.drag(g.ids[8], s, (g.pos[v].real + 2, g.pos[v].imag))
    free.solve()
    whole = R.extent(g, free.constraints, free.d)
    assert whole["seconds"] > 15 and whole["moved"] == g.V


def test_no_dense_rows_on_a_larger_graph():
    """A reach on a 12k-vertex graph with a general row: preparing and solving
    allocate far less than one dense (V, rows) block of the constraint rows."""
    g = crowd(120, 100)
    p = Problem(g)
    p.L1, p.L2                                        # assembled before measuring
    s = g.T // 2
    v = g.vertex(g.ids[60], s)
    c = Constraints().with_point(v, "drag", g.pos[v] + 2)
    c = c.with_general(C.velocity(g, g.ids[61], s, (1.0, 0.0)))
    c = R.with_spec(c, R.Spec(3, 2), default=True)
    tracemalloc.start()
    prep = R.prepare(p, c)
    sol = prep.solve(prep.targets(c))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert len(prep.F) < 200 and g.V > 12000
    dense = g.V * 6 * 16                  # (V, rows) complex for 2 point + 2 velocity rows
    assert peak < dense * 4               # a few V-vectors of the answer, no (V, rows) blocks
    assert np.abs(sol.d[R.held_vertices(g, c)]).max() == 0


def test_a_bad_reach_on_a_general_constraint_adds_nothing():
    g = crowd(6, 10)
    ed = Editor(g)
    with pytest.raises(StvizError, match="reach"):
        ed.constrain_velocity(g.ids[0], 2, (1.0, 0.0), reach={"seconds": 0})
    assert len(ed.constraints) == 0 and ed.constraints.reach is None
