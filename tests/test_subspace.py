"""Large graphs (issue 11): the subspace preview and the exact two-level PCG.

The iterative path is forced on graphs small enough to factor by lowering
editor.DIRECT_LIMIT, so the direct solve is the oracle.
"""
import numpy as np
import scipy.sparse as sp

import solver.editor as E
from solver import Editor, MotionGraph
from solver.linsolve import Factored
from solver.subspace import Subspace
from solver.edit.iterative import local_responses
from solver.dev.synth import marching_group

SHIFT = 5.0 + 3.0j


def crowd(n, planes):
    return MotionGraph(marching_group(n, planes * 30, fps=30.0, path="s", jitter=0.05))


def realistic(ed, g, n_pinned, drag_sample):
    """Pins on n_pinned individuals at the first and last planes, one drag."""
    for a in np.unique(np.linspace(0, g.N - 1, n_pinned).round().astype(int)):
        ed.pin(int(a), 0)
        ed.pin(int(a), g.T - 1)
    a = g.N // 2 + 1
    z = g.pos[g.vertex(a, drag_sample)] + SHIFT
    ed.drag(a, drag_sample, (z.real, z.imag))
    return a


def test_bspline_subspace_reproduces_affine_fields(monkeypatch):
    import solver.subspace as S
    monkeypatch.setattr(S, "PARALLEL_ABOVE", 0)          # the two-thread products too
    g = crowd(40, 12)
    sub = Subspace(g, 3.0, 2.0)
    P = (sub.Ps @ sub.Pt).toarray()
    # affine in the plane (in each plane's centroid frame) times quadratic in time
    cen = np.array([g.pos[g.vsample == t].mean() for t in range(g.T)])
    w = g.pos - cen[g.vsample]
    s = g.vsample.astype(float)
    for field in (np.ones(g.V), w, np.conj(w), (2 - 1j) * w * s + s ** 2):
        a = np.linalg.lstsq(P, field, rcond=1e-13)[0]          # (P is ill-conditioned at the rim)
        assert np.max(np.abs(sub.lift(a) - field)) < 1e-6 * max(1.0, np.abs(field).max())
    x = np.random.default_rng(1).standard_normal(g.V) + 1j
    a = np.random.default_rng(2).standard_normal(sub.k) + 0.5j
    assert np.allclose(sub.project(x), P.T @ x) and np.allclose(sub.lift(a), P @ a)
    from solver.subspace import _both32
    assert np.allclose(_both32(sub.Ps.astype(np.float32), sub.Pt @ a), P @ a, rtol=1e-5, atol=1e-5)
    L = sp.random(g.V, g.V, density=0.01, format="csr", random_state=3) * (1 + 2j)
    assert np.allclose(S.matvec(L.tocsr(), x), L @ x)


def test_local_responses_are_one_at_their_vertex_and_zero_beyond_the_patch():
    g = crowd(30, 10)
    ed = Editor(g)
    ed._build_energies()
    e = np.vstack([g.formation_edges, g.motion_edges])
    adj = sp.coo_matrix((np.ones(len(e), np.int8), (e[:, 0], e[:, 1])), shape=(g.V, g.V))
    adj = (adj + adj.T + sp.eye(g.V, dtype=np.int8)).tocsr()
    K = np.array([g.vertex(3, 0), g.vertex(4, 0), g.vertex(15, 5)])
    Phi = local_responses(ed.L1, adj, K, 2).toarray()
    assert np.allclose(Phi[K], np.eye(3))
    patch = ((adj @ adj) @ np.eye(g.V)[:, K[2]]) > 0
    assert np.all(Phi[~patch, 2] == 0)
    # energy-minimal inside: (L phi) vanishes on the patch's free vertices
    inside = patch.copy()
    inside[K] = False
    # (up to the 1e-8 relative diagonal shift that guards the patch factorization)
    assert np.max(np.abs((ed.L1 @ Phi[:, 2])[inside])) < 1e-6 * np.abs(ed.L1.diagonal()).max()


def test_multicolumn_and_nested_dissection_solves_equal_the_plain_ones(monkeypatch):
    g = crowd(40, 20)
    ed = Editor(g)
    ed._build_energies()
    M = (ed.L1 + sp.eye(g.V) * 1e-3).tocsc()
    B = np.random.default_rng(0).standard_normal((g.V, 6)) + 1j
    ref = Factored(M).solve(B)
    assert np.allclose(np.stack([Factored(M).solve(B[:, j]) for j in range(6)], 1), ref, atol=1e-10)
    import solver.linsolve as LS
    monkeypatch.setattr(LS, "ND_ABOVE", 100)
    nd = Factored(M)
    assert nd._perm is not None
    assert np.max(np.abs(nd.solve(B) - ref)) < 1e-9 * np.abs(ref).max()


def test_iterative_exact_solver_agrees_with_the_direct_one(monkeypatch):
    """Two-level PCG (forced by a lowered DIRECT_LIMIT) against SuperLU, with a
    general (velocity) constraint as well as pins and a drag."""
    g = crowd(60, 40)                                    # 2400 vertices: factors in a blink
    direct = Editor(g)
    realistic(direct, g, 8, 20)
    direct.constrain_velocity(5, 10, (1.0, 0.2))
    P_direct = direct.solve()
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    ed = Editor(g)
    realistic(ed, g, 8, 20)
    ed.constrain_velocity(5, 10, (1.0, 0.2))
    P = ed.solve()
    assert ed.stats["mode"] == "iterative" and ed.stats["state"] == "exact"
    assert ed.stats["residual"] <= E.RTOL
    assert np.nanmax(np.abs(P - P_direct)) <= 1e-8 * abs(SHIFT)
    assert ed.constraint_residual() < 1e-9


def test_exact_solve_after_release_equals_the_direct_solve(monkeypatch):
    """A drag session beyond DIRECT_LIMIT: previews while dragging, then the exact
    answer computed off the main thread and adopted; it equals SuperLU's."""
    g = crowd(80, 30)
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    ed = Editor(g)
    a = realistic(ed, g, 10, 15)
    z0 = g.pos[g.vertex(a, 15)]
    for k in range(3):                                  # the drag in progress
        z = z0 + SHIFT + 0.3 * k
        ed.drag(a, 15, (z.real, z.imag))
        ed.solve(preview=True)
        assert ed.stats["state"] == "preview"
    import threading
    box = {}
    th = threading.Thread(target=lambda: box.setdefault("sol", ed.exact_solution()))
    th.start()
    th.join()
    assert ed.stats["state"] == "preview"               # nothing changed until adopted
    assert ed.adopt(box["sol"]) and ed.stats["state"] == "exact"
    monkeypatch.setattr(E, "DIRECT_LIMIT", 40000)
    ref = Editor(g)
    realistic(ref, g, 10, 15)
    ref.drag(a, 15, (z.real, z.imag))
    ref.solve()
    assert np.max(np.abs(ed.positions - ref.positions)) <= 1e-8 * abs(SHIFT)
    # a result for targets that have moved on is not adopted
    ed.drag(a, 15, (z.real + 1, z.imag))
    assert not ed.adopt(box["sol"])


def test_preview_deviation_on_a_20k_vertex_graph_is_small(monkeypatch):
    """RMS of preview - exact over all vertices, relative to the handle's
    displacement: measured 0.4 % on this graph (issue 11 asks <= 3 % at 100k)."""
    g = crowd(200, 100)                                  # 20 000 vertices
    monkeypatch.setattr(E, "DIRECT_LIMIT", 10000)
    ed = Editor(g)
    realistic(ed, g, 20, 50)
    ed.solve(preview=True)
    assert ed.stats["state"] == "preview"
    d_preview = ed.d.copy()
    assert ed.constraint_residual() < 1e-9              # point constraints hold in the preview
    ed.solve()
    dev = np.sqrt(np.mean(np.abs(d_preview - ed.d) ** 2)) / abs(SHIFT)
    assert dev < 0.01
    assert ed.stats["residual"] <= E.RTOL and max(ed.stats["iterations"]) < 60


def test_preview_on_a_small_graph_is_the_exact_solve():
    g = crowd(30, 15)
    ed = Editor(g)
    realistic(ed, g, 4, 7)
    P = ed.solve(preview=True)
    assert ed.stats["state"] == "exact" and ed.stats["mode"] in ("schur", "eliminate")
    assert np.array_equal(P, ed.solve())
