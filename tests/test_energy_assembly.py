"""§4's energies assembled in one vectorised pass (features.gram_matrices,
RotationFit) equal the feature matrices' own products: L1 = A_S^H A_S +
alpha/l2 A_T^H A_T + beta/l2 A_ST^H A_ST (Eq. 4-7) and L2 = B^H B / l2 +
alpha'/l2 A_T^H A_T + beta'/l2 A_ST^H A_ST (Eq. 9-10), to 1e-12, on
real-structured, synthetic and degenerate graphs; L1 and L2 share one
pattern; the Eq. 8 fit's maps reproduce the per-triangle fit."""
import numpy as np
import pytest

from solver import Motion, MotionGraph
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.edit.problem import Problem
from solver.features import (edge_matrix, feature_matrix, fit_rotations, spatial_features,
                             spatiotemporal_features, temporal_features)


def standing_and_returning():
    """Degenerate features: one individual standing still, one back where it was."""
    m = marching_group(8, 30 * 8, fps=30.0, jitter=0.05, seed=2)
    P = m.positions.copy()
    P[:, 0] = P[0, 0]                          # stands still: midpoint features
    P[60:90, 1] = P[30:60, 1][::-1]            # walks back over its own steps
    return Motion(P, m.ids, m.fps)


@pytest.fixture(params=["real", "synthetic", "degenerate"])
def graph(request):
    if request.param == "real":
        return MotionGraph(real_structured(2))
    if request.param == "synthetic":
        return MotionGraph(marching_group(30, 30 * 10, fps=30.0, path="s", jitter=0.05))
    return MotionGraph(standing_and_returning())


def products(g, p):
    fS, fT, fST = spatial_features(g), temporal_features(g), spatiotemporal_features(g)
    AS, AT, AST = (feature_matrix(f, g.V) for f in (fS, fT, fST))
    B = edge_matrix(fS, g.V)
    G = lambda A: (A.conj().T @ A).tocsr()
    L1 = G(AS) + p.alpha / p.l2 * G(AT) + p.beta / p.l2 * G(AST)
    L2 = G(B) / p.l2 + p.alpha2 / p.l2 * G(AT) + p.beta2 / p.l2 * G(AST)
    return L1, L2, fS


def test_energies_equal_the_feature_matrix_products(graph):
    g = graph
    p = Problem(g, alpha=0.7, beta=1.3, alpha2=0.4, beta2=2.0)
    L1, L2, _ = products(g, p)
    for got, want in ((p.L1, L1), (p.L2, L2)):
        scale = abs(want).max()
        assert abs(got - want).max() <= 1e-12 * scale
        assert got.has_sorted_indices
        assert abs(got - got.conj().T).max() <= 1e-14 * scale            # Hermitian
    assert np.array_equal(p.L1.indices, p.L2.indices) and np.array_equal(p.L1.indptr, p.L2.indptr)
    # the pattern holds every entry the products have (and the diagonal of each vertex in a row)
    for want in (L1, L2):
        w = want.tocoo()
        nz = np.abs(w.data) > 0
        rows, cols = np.repeat(np.arange(g.V), np.diff(p.L1.indptr)), p.L1.indices
        pattern = set(zip(rows.tolist(), cols.tolist()))
        assert set(zip(w.row[nz].tolist(), w.col[nz].tolist())) <= pattern


def test_rotation_fit_maps_equal_the_per_triangle_fit(graph):
    g = graph
    p = Problem(g)
    rng = np.random.default_rng(4)
    z = g.pos + 0.3 * (rng.standard_normal(g.V) + 1j * rng.standard_normal(g.V))
    fS = spatial_features(g)
    groups = np.unique(np.sort(np.stack([fS.u, fS.v, fS.w], axis=1), axis=1), axis=0)
    assert p.fit.n_groups == len(groups)
    cen = g.pos[groups] - g.pos[groups].mean(axis=1, keepdims=True)
    want = fit_rotations(groups, cen, z)
    assert np.abs(p.fit.rotations(z) - want).max() <= 1e-12
    # Eq. 10's right-hand side B^H ((r - 1) e) / l2 from its definition
    B = edge_matrix(fS, g.V)
    of = {tuple(t): k for k, t in enumerate(groups.tolist())}
    k = np.array([of[t] for t in map(tuple, np.sort(np.stack([fS.u, fS.v, fS.w], axis=1), axis=1).tolist())])
    r = np.r_[want[k], want[k]]
    e = B @ g.pos
    rhs = B.conj().T @ ((r - 1) * e) / p.l2
    assert np.abs(p.fit.rhs_of(want) - rhs).max() <= 1e-12 * max(1.0, np.abs(rhs).max())


@pytest.mark.parametrize("adjust", ["none", "prune", "remove"])
def test_spatial_features_keep_exactly_those_with_both_edges(adjust):
    g = MotionGraph(real_structured(1))
    if adjust == "prune":
        g.prune(1.2)
    elif adjust == "remove":
        a, b = g.formation_edges[len(g.formation_edges) // 2]
        g.remove_edge(g.ids[g.vagent[a]], g.ids[g.vagent[b]], int(g.vsample[a]))
    E = {tuple(e) for e in np.sort(g.formation_edges, axis=1).tolist()}
    f = spatial_features(g)
    tr = g.triangles
    want = [(a, b, c) for t in tr.tolist() for a, b, c in ((t[0], t[1], t[2]), (t[1], t[2], t[0]), (t[2], t[0], t[1]))
            if tuple(sorted((a, b))) in E and tuple(sorted((b, c))) in E]
    got = [(a, b, c) for a, b, c, k in zip(f.u.tolist(), f.v.tolist(), f.w.tolist(), f.tri.tolist()) if k >= 0]
    assert sorted(got) == sorted(want)
    if adjust != "none":
        assert len(want) < 3 * len(tr)
