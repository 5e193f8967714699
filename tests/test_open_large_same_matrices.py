"""Opening a large crowd builds the same matrices as the plain constructions
(issue 17, open at 1M vertices): the subspace's plane nodes from one key per
vertex equal np.unique over every vertex's 9 node rows; the Galerkin product
from L's upper triangle equals P^T L P formed directly; the energies with each
feature family let go once summed equal the feature matrices' products; the
heap trim gives freed pages back.  On real-structured crowds (people coming and
going, several pieces), a synthetic formation, and one with people standing
still and walking back over their steps."""
import numpy as np
import pytest
import scipy.sparse as sp

from solver import Motion, MotionGraph, subspace as S
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.edit.problem import Problem
from solver.features import (edge_matrix, feature_matrix, feature_terms, g_length, gram_matrices,
                             spatial_features, spatiotemporal_features, temporal_features)
from solver.graph_runs import trim_heap


def standing_and_returning():
    m = marching_group(8, 30 * 8, fps=30.0, jitter=0.05, seed=2)
    P = m.positions.copy()
    P[:, 0] = P[0, 0]                          # stands still
    P[60:90, 1] = P[30:60, 1][::-1]            # walks back over its own steps
    return Motion(P, m.ids, m.fps)


@pytest.fixture(scope="module", params=["real", "synthetic", "standing"])
def graph(request):
    if request.param == "real":
        g = MotionGraph(real_structured(2))
        assert g.n_components > 1 and len(set(np.diff(g.agent_ptr).tolist())) > 1   # pieces, short and long lives
        return g
    if request.param == "synthetic":
        return MotionGraph(marching_group(40, 30 * 12, fps=30.0, path="s", jitter=0.05))
    return MotionGraph(standing_and_returning())


def plain_plane_nodes(g, spacing):
    """The old construction: np.unique over the (9V, 4) node rows."""
    comp = g.component.astype(np.int64)
    _, inv = np.unique(comp * g.T + g.vsample, return_inverse=True)
    inv = inv.ravel()
    cnt = np.bincount(inv)
    cen = (np.bincount(inv, g.pos.real) + 1j * np.bincount(inv, g.pos.imag)) / cnt
    z = g.pos - cen[inv]
    ix = np.floor(z.real / spacing + 0.5).astype(np.int64)
    iy = np.floor(z.imag / spacing + 0.5).astype(np.int64)
    rows = np.repeat(np.arange(g.V), 9)
    a = np.repeat(np.stack([ix - 1, ix, ix + 1], 1), 3, axis=1).ravel()
    b = np.tile(np.stack([iy - 1, iy, iy + 1], 1), (1, 3)).ravel()
    nodes = np.stack([comp[rows], a, b, g.vsample[rows]], 1)
    u, col = np.unique(nodes, axis=0, return_inverse=True)
    return u, col.ravel().reshape(-1, 9), (ix, iy)


@pytest.mark.parametrize("scale", [1.0, 0.25])
def test_plane_nodes_equal_unique_over_every_vertex_row(graph, scale):
    g = graph
    H = scale * S.SPACING * g_length(g)
    want_nodes, want_col, (ix, iy) = plain_plane_nodes(g, H)
    nodes, col = S._plane_nodes(g.component, ix, iy, g.vsample)
    assert np.array_equal(nodes, want_nodes)
    assert np.array_equal(col, want_col)
    sub = S.Subspace(g, H, S.TAU)
    assert sub.Ps.shape == (g.V, len(want_nodes)) and sub.Ps.has_sorted_indices
    assert np.array_equal(np.diff(sub.Ps.indptr), np.full(g.V, 9))
    assert np.allclose(np.asarray(sub.Ps.sum(axis=1)).ravel(), 1.0)          # partition of unity


def test_galerkin_from_the_upper_triangle_equals_the_direct_product(graph):
    g = graph
    p = Problem(g, alpha=0.7, beta=1.3, alpha2=0.4, beta2=2.0)
    sub = p.subspace()[0]
    P = (sub.Ps @ sub.Pt).tocsr()
    for L in (p.L1, p.L2):
        want = (P.T @ L @ P).tocsr()
        got = sub.galerkin(L)
        scale = abs(want).max()
        assert abs(got - want).max() <= 1e-12 * scale
        assert abs(got - got.conj().T).max() == 0                        # Hermitian exactly
        for chunk in (g.V // 3 + 1, 10 * g.V):                           # the chunks do not matter
            assert abs(S.galerkin_product(sub.Ps, sub.Pt, L, chunk) - want).max() <= 1e-12 * scale
    # an empty L gives zeros
    assert S.galerkin_product(sub.Ps, sub.Pt, sp.csr_matrix((g.V, g.V), dtype=complex)).nnz == 0


def test_energies_with_families_let_go_equal_the_feature_products(graph):
    g = graph
    p = Problem(g, alpha=0.7, beta=1.3, alpha2=0.4, beta2=2.0)
    fS, fT, fST = spatial_features(g), temporal_features(g), spatiotemporal_features(g)
    A = {k: feature_matrix(f, g.V) for k, f in (("S", fS), ("T", fT), ("ST", fST))}
    B = edge_matrix(fS, g.V)
    G = lambda M: (M.conj().T @ M).tocsr()
    L1 = G(A["S"]) + 0.7 / p.l2 * G(A["T"]) + 1.3 / p.l2 * G(A["ST"])
    L2 = G(B) / p.l2 + 0.4 / p.l2 * G(A["T"]) + 2.0 / p.l2 * G(A["ST"])
    for got, want in ((p.L1, L1), (p.L2, L2)):
        assert abs(got - want).max() <= 1e-12 * abs(want).max()
    # release(i) comes once per family, in order, after its values are summed
    seen = []
    fams = [lambda: (*feature_terms(fS, lazy=True), (1.0, 0.0)), lambda: (*feature_terms(fT, lazy=True), (0.0, 2.0))]
    M0, M1 = gram_matrices(fams, g.V, release=seen.append)
    assert seen == [0, 1]
    assert abs(M0 - G(A["S"])).max() <= 1e-12 * abs(G(A["S"])).max()
    assert abs(M1 - 2 * G(A["T"])).max() <= 1e-12 * abs(G(A["T"])).max()
    assert np.array_equal(M0.indices, M1.indices) and np.array_equal(M0.indptr, M1.indptr)


def _rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024


def test_trim_heap_gives_freed_small_blocks_back():
    try:
        _rss_mb()
    except OSError:
        pytest.skip("no /proc")
    if not trim_heap():
        pytest.skip("not glibc")
    # 60k blocks of 4 kB come from the heap; the last one pins its top, so only
    # a trim can give the freed ones back
    blocks = [bytearray(4000) for _ in range(60_000)]
    keep = blocks[-1]
    before = _rss_mb()
    del blocks
    freed = _rss_mb()
    assert trim_heap()
    after = _rss_mb()
    assert before - after > 100, (before, freed, after)
    assert len(keep) == 4000
