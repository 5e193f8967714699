"""Opening a 1M-vertex crowd (issue 17: open <= 30 s) takes faster paths that
must give what the plain constructions give, exactly: the GEOS triangulation
in two threads and in one; the coincident-point test by one hashed sort and by
a lexsort of every point; row orders by one int64 key and by np.lexsort; the
Problem built with its worker thread and without; the anchors by ufunc.at
and by two lexsorts; the fits' groups by one key per triangle and by
np.unique over every feature; the fits' maps built as csr arrays and through
scipy's COO conversion; the features from one gather of each end and from
local_coordinates / off_midpoint.  On real-structured crowds (people coming
and going), a synthetic formation, people standing still and coincident, and
collinear planes."""
import numpy as np
import pytest
import scipy.sparse as sp

from solver import Motion, MotionGraph
from solver import graph_planes as GP
from solver import features as F
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.edit import problem as P


def standing_and_coincident():
    rng = np.random.default_rng(3)
    ids, starts, samples = [], [], []
    for i in range(30):
        L, s = int(rng.integers(3, 40)), int(rng.integers(0, 30))
        p = np.repeat(rng.uniform(0, 8, (1, 2)).round(1), L, axis=0)          # standing still
        if i % 3 == 0:
            p = p + np.cumsum(rng.normal(0, 0.3, (L, 2)), axis=0) * (rng.random((L, 1)) < 0.5)
        if i % 7 == 0 and i and len(samples[-1]) >= L:
            p, s = samples[-1][:L].copy(), starts[-1]                          # on another's spot
        ids.append(f"p{i}"), starts.append(s), samples.append(np.asarray(p, float))
    return Motion.from_runs(ids, starts, samples, 2.5, n_frames=80)


def collinear():
    t = np.arange(20.0)
    ids = [f"r{i}" for i in range(5)] + ["x"]
    samples = [np.c_[0.5 * t + i, 0.2 * t + 0.4 * i] for i in range(5)] + [np.c_[5 + 0.3 * t[:8], 9 - 0.1 * t[:8]]]
    return Motion.from_runs(ids, [0] * 5 + [8], samples, 2.5, n_frames=20)


@pytest.fixture(scope="module", params=["real", "synthetic", "standing", "collinear"])
def graph(request):
    if request.param == "real":
        g = MotionGraph(real_structured(3))
        assert g.n_components > 1
        return g
    if request.param == "synthetic":
        return MotionGraph(marching_group(60, 30 * 12, fps=30.0, path="s", jitter=0.05))
    if request.param == "standing":
        return MotionGraph(standing_and_coincident(), sample_every=1)
    g = MotionGraph(collinear(), sample_every=1)
    assert len(g.chains)
    return g


def _same(A, B):
    return (A.shape == B.shape and A.dtype == B.dtype and np.array_equal(A.indptr, B.indptr)
            and np.array_equal(A.indices, B.indices) and np.array_equal(A.data, B.data))


def _cells(g):
    ptr = np.asarray(g.plane_ptr, np.int64)
    n = np.diff(ptr)
    cid = np.repeat(np.arange(len(n)), n)
    x, y = g.pos.real, g.pos.imag
    xc, yc, scale = GP._centred_sparse(x, y, ptr, cid, np.nonzero(n > 0)[0])
    return ptr, n, cid, xc, yc, scale


def test_geos_in_two_threads_gives_the_one_call_array(graph):
    ptr, n, cid, xc, yc, scale = _cells(graph)
    ux, uy = xc / scale[cid], yc / scale[cid]
    cells = np.nonzero(n >= 3)[0]
    if len(cells) < 2:
        pytest.skip("one cell")
    one = GP._candidate_triangles(ux, uy, ptr, cells, threads=1)
    for th in (2, 3):
        got = GP._candidate_triangles(ux, uy, ptr, cells, threads=th)
        assert np.array_equal(one, got)
    assert len(one) > 0


def test_formation_with_threads_from_any_size_equals_per_plane(graph, monkeypatch):
    monkeypatch.setattr(GP, "GEOS_THREAD_VERTICES", 0)
    ptr = graph.plane_ptr
    e, tr, ch = GP.formation(graph.pos.real, graph.pos.imag, ptr, batch_cells=0)
    ref = GP._assemble(*GP._per_cell(graph.pos.real, graph.pos.imag, ptr, np.nonzero(np.diff(ptr) > 0)[0]),
                       len(ptr) - 1)
    assert np.array_equal(e, ref[0]) and np.array_equal(ch, ref[2])
    key = lambda t: set(map(tuple, np.sort(t, axis=1).tolist()))
    assert key(tr) == key(ref[1])


def _lexsort_coincident(cid, kx, ky):
    o = np.lexsort((ky, kx, cid))
    same = (cid[o][1:] == cid[o][:-1]) & (kx[o][1:] == kx[o][:-1]) & (ky[o][1:] == ky[o][:-1])
    return np.unique(cid[o][1:][same])


def test_coincident_cells_by_hash_equal_a_lexsort_of_every_point(graph):
    ptr, n, cid, xc, yc, scale = _cells(graph)
    t = 1e-9 * scale[cid]
    kx, ky = np.round(xc / t).astype(np.int64), np.round(yc / t).astype(np.int64)
    assert np.array_equal(np.unique(GP._coincident_cells(cid, kx, ky)), _lexsort_coincident(cid, kx, ky))
    rng = np.random.default_rng(0)                       # many repeats, big and negative keys
    cid = np.sort(rng.integers(0, 50, 4000))
    kx, ky = rng.integers(-3, 3, 4000) * 10 ** 12, rng.integers(-2, 2, 4000) * 10 ** 9
    assert np.array_equal(np.unique(GP._coincident_cells(cid, kx, ky)), _lexsort_coincident(cid, kx, ky))
    assert len(GP._coincident_cells(np.arange(5), np.zeros(5, np.int64), np.zeros(5, np.int64))) == 0


@pytest.mark.parametrize("w", [2, 3])
def test_row_order_by_one_key_equals_lexsort(w):
    rng = np.random.default_rng(w)
    a = rng.integers(0, 7, (500, w))                     # many equal rows: the order must be stable
    assert np.array_equal(GP._row_order(a, 7), np.lexsort(a.T[::-1]))
    big = rng.integers(0, 2 ** 40, (50, w))              # a key that would not fit: lexsort itself
    assert np.array_equal(GP._row_order(big, 2 ** 40), np.lexsort(big.T[::-1]))


def test_problem_with_its_worker_equals_without(graph, monkeypatch):
    monkeypatch.setattr(P, "PARALLEL_VERTICES", 0)
    if P._pool(graph.V) is None:
        pytest.skip("one core")
    a = P.Problem(graph)
    monkeypatch.setattr(P, "PARALLEL_VERTICES", 10 ** 12)
    b = P.Problem(graph)
    assert _same(a.L1, b.L1) and _same(a.L2, b.L2) and a.l2 == b.l2
    assert _same(a.fit.Gf, b.fit.Gf) and _same(a.fit.Y, b.fit.Y)
    assert np.array_equal(np.stack(a.anchors), np.stack(b.anchors))


def test_anchors_are_the_lexsort_picks(graph):
    a, b = P.Problem(graph).anchors
    comp, z = graph.component, graph.pos
    order = np.lexsort((z.real, comp))
    first = np.r_[0, np.nonzero(np.diff(comp[order]))[0] + 1]
    ra = order[first]
    order2 = np.lexsort((np.abs(z - z[ra][comp]), comp))
    rb = order2[np.r_[first[1:] - 1, len(order2) - 1]]
    assert np.array_equal(a, ra) and np.array_equal(b, rb)


def test_anchors_break_ties_as_the_lexsort_did():
    pos = np.array([0, 0, 1j, -1j, 5, 5, 6, 4], complex)   # ties in min x and in the farthest
    g = type("G", (), {"component": np.array([0, 0, 0, 0, 1, 1, 1, 1]), "pos": pos})()
    p = P.Problem.__new__(P.Problem)
    p.graph = g
    a, b = p._anchors()
    assert a.tolist() == [0, 7] and b.tolist() == [3, 6]


def test_fit_groups_by_triangle_equal_unique_over_every_feature(graph):
    f = F.spatial_features(graph)
    V = graph.V
    lo = np.minimum(np.minimum(f.u, f.v), f.w)
    hi = np.maximum(np.maximum(f.u, f.v), f.w)
    mid = f.u + f.v + f.w - lo - hi
    key = (lo * V + mid) * V + hi
    uk, of = np.unique(key, return_inverse=True)
    gk, gof = F._unique_keys(key, f.tri)
    assert np.array_equal(uk, gk) and np.array_equal(of.ravel(), gof)
    bad = f.tri.copy()
    if len(bad) > 3:
        bad[1] = bad[0] if key[1] != key[0] else bad[1]      # one index, two triples: the plain path
        gk, gof = F._unique_keys(key, bad)
        assert np.array_equal(uk, gk) and np.array_equal(of.ravel(), gof)


def test_fit_maps_built_as_arrays_equal_the_coo_construction(graph):
    f = F.spatial_features(graph)
    fit = F.RotationFit(f, graph.pos, 1.3)
    trip = np.sort(np.stack([f.u, f.v, f.w], axis=1), axis=1)
    groups, of = F._unique_rows(trip, graph.V)
    ng = len(groups)
    cen = graph.pos[groups] - graph.pos[groups].mean(axis=1, keepdims=True)
    sc = np.conj(cen).sum(axis=1, keepdims=True)
    Gf = sp.csr_matrix(((np.conj(cen) - sc / 3).ravel(), (np.repeat(np.arange(ng), 3), groups.ravel())),
                       shape=(ng, graph.V))
    assert _same(fit.Gf, Gf)
    assert fit.Y.shape == (graph.V, ng) and fit.Y.has_canonical_format
    Yc = fit.Y.tocoo()
    assert set(zip(Yc.col.tolist(), Yc.row.tolist())) <= {(g, v) for g in range(ng) for v in groups[g]}


def test_features_from_one_gather_equal_local_coordinates_and_off_midpoint(graph):
    for f in (F.spatial_features(graph), F.temporal_features(graph), F.spatiotemporal_features(graph)):
        c, deg = F.local_coordinates(graph.pos, f.u, f.v, f.w)
        pos = graph.pos
        scale = np.maximum(np.abs(pos[f.v] - pos[f.u]), np.abs(pos[f.v] - pos[f.w]))
        ref_deg = np.abs(pos[f.w] - pos[f.u]) <= F.DEGENERATE_TOL * (1.0 + scale)
        ref_c = np.where(ref_deg, 0.5, (pos[f.v] - pos[f.u]) / np.where(ref_deg, 1.0, pos[f.w] - pos[f.u]))
        assert np.array_equal(deg, ref_deg) and np.array_equal(c, ref_c)
        assert np.array_equal(f.returning, F.off_midpoint(pos, f.u, f.v, f.w))
    fS = F.spatial_features(graph)
    p = graph.pos
    assert np.array_equal(fS.spread, np.abs(p[fS.u] - p[fS.v]) ** 2 + np.abs(p[fS.w] - p[fS.v]) ** 2)
