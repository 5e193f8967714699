"""solver/gram.py: the energies' Hermitian forms from feature rows.

Measured: a family's edge rows (the fourth item, E_SC of Eq. 10 on E_S's own
features) give the very matrices a separate `edge_terms` family gives, bit for
bit, also where a row names one vertex twice; both outputs equal the feature
matrices' products to rounding, in one pattern; the products conj(a) b of
real and complex coefficients are np.conj(a) * b."""
import numpy as np
import pytest
import scipy.sparse as sp

from solver import MotionGraph
from solver import gram as G
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.features import (edge_matrix, edge_terms, feature_matrix, feature_terms, make_features,
                             spatial_features, temporal_features)


@pytest.fixture(scope="module", params=["real", "synthetic"])
def graph(request):
    if request.param == "real":
        return MotionGraph(real_structured(2))
    return MotionGraph(marching_group(30, 30 * 10, fps=30.0, path="s", jitter=0.05))


def _same(A, B):
    return (A.shape == B.shape and np.array_equal(A.indptr, B.indptr)
            and np.array_equal(A.indices, B.indices) and np.array_equal(A.data, B.data))


def _separate_and_folded(fS, fT, V, l2=0.7):
    sep = G.gram_matrices([lambda: (*feature_terms(fS, lazy=True), (1.0, 0.0)),
                           lambda: (*edge_terms(fS, lazy=True), (0.0, 1.0 / l2)),
                           lambda: (*feature_terms(fT, lazy=True), (0.3, 0.9))], V)
    fold = G.gram_matrices([lambda: (*feature_terms(fS, lazy=True), (1.0, 0.0), (0.0, 1.0 / l2)),
                            lambda: (*feature_terms(fT, lazy=True), (0.3, 0.9))], V)
    return sep, fold


def test_edge_rows_on_the_features_equal_a_separate_edge_family_bit_for_bit(graph):
    fS, fT = spatial_features(graph), temporal_features(graph)
    (s1, s2), (f1, f2) = _separate_and_folded(fS, fT, graph.V)
    assert _same(s1, f1) and _same(s2, f2)
    assert s2.nnz > graph.V                                  # not an empty comparison


def test_edge_rows_where_a_row_names_one_vertex_twice():
    pos = np.array([0, 1, 1j, 2 + 1j, 3], complex)
    fS = make_features(pos, [0, 1, 2, 3], [1, 1, 3, 3], [2, 4, 4, 0])     # u == v in rows 1 and 3
    fT = make_features(pos, [0, 2], [1, 3], [4, 4])
    (s1, s2), (f1, f2) = _separate_and_folded(fS, fT, len(pos))
    assert _same(s1, f1) and _same(s2, f2)
    A = edge_matrix(fS, len(pos))
    ref = (A.conj().T @ A).toarray() / 0.7 + 0.9 * (lambda B: (B.conj().T @ B).toarray())(feature_matrix(fT, 5))
    assert np.allclose(f2.toarray(), ref, atol=1e-12)


def test_folded_edge_rows_and_two_families_equal_the_feature_matrices_products(graph):
    fS, fT = spatial_features(graph), temporal_features(graph)
    fams = [lambda: (*feature_terms(fS, lazy=True), (1.0, 0.0), (0.0, 2.0)),
            lambda: (*feature_terms(fT, lazy=True), (0.5, 0.25))]
    M1, M2 = G.gram_matrices(fams, graph.V)
    A, B, E = feature_matrix(fS, graph.V), feature_matrix(fT, graph.V), edge_matrix(fS, graph.V)
    L1 = A.conj().T @ A + 0.5 * (B.conj().T @ B)
    L2 = 2.0 * (E.conj().T @ E) + 0.25 * (B.conj().T @ B)
    for M, R in ((M1, L1), (M2, L2)):
        assert sp.linalg.norm(M - R) <= 1e-12 * sp.linalg.norm(R)
        assert M.has_sorted_indices and np.array_equal(M.indices, M1.indices)   # one shared pattern


@pytest.mark.parametrize("kinds", [("c", "c"), ("c", "r"), ("r", "c"), ("r", "r")])
def test_conj_products_of_real_and_complex_rows(kinds):
    rng = np.random.default_rng(1)
    a, b = (rng.normal(size=50) + (1j * rng.normal(size=50) if k == "c" else 0) for k in kinds)
    re, im = G._conj_products(a, b)
    ref = np.conj(a) * b
    assert np.allclose(re, ref.real, rtol=0, atol=1e-15)
    assert (im is None and kinds == ("r", "r")) or np.allclose(im, ref.imag, rtol=0, atol=1e-15)
