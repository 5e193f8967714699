"""solver.features (paper §4): local coordinates reproduce the original, each
family's residual is zero at rest, the energies are invariant under a rigid
motion of the whole clip (and the local coordinates under a similarity), the
sparse rows, the Gram matrices and gram_apply agree, and Eq. 8's fit recovers a
known rotation."""
import numpy as np
import pytest
import scipy.sparse as sp

from solver.dev.synth import marching_group, two_rows
from solver.features import (C_MAX, RotationFit, edge_matrix, edge_terms, feature_matrix,
                             feature_terms, fit_rotations, gram_apply, gram_matrices,
                             local_coordinates, make_features, spatial_features,
                             spatiotemporal_features, temporal_features)
from solver.graph import MotionGraph
from solver.motion import Motion

FAMILIES = (spatial_features, temporal_features, spatiotemporal_features)


def graph(a=1.0 + 0j, b=0j):
    m = marching_group(7, 61, fps=10, path="s", jitter=0.1, seed=3)
    z = m.positions[..., 0] + 1j * m.positions[..., 1]
    z = a * z + b
    return MotionGraph(Motion(np.stack([z.real, z.imag], 2), m.ids, m.fps), sample_every=5)


@pytest.mark.parametrize("family", FAMILIES)
def test_local_coordinates_reproduce_the_original_and_residual_is_zero(family):
    g = graph()
    f = family(g)
    assert len(f) > 0 and not f.degenerate.any()
    p = g.pos
    assert np.allclose(p[f.u] + f.c * (p[f.w] - p[f.u]), p[f.v], atol=1e-12)
    A = feature_matrix(f, g.V)
    assert A.shape == (len(f), g.V)
    assert np.abs(A @ p).max() <= 1e-10 * np.abs(p).max()


@pytest.mark.parametrize("family", FAMILIES)
def test_local_coordinates_are_similarity_invariant(family):
    a, b = 2.5 * np.exp(0.7j), 40 - 13j
    f0, f1 = family(graph()), family(graph(a, b))
    c0 = {k: c for k, c in zip(zip(f0.u, f0.v, f0.w), f0.c)}      # the same triples (any order)
    c1 = {k: c for k, c in zip(zip(f1.u, f1.v, f1.w), f1.c)}
    assert c0.keys() == c1.keys()
    assert max(abs(c0[k] - c1[k]) for k in c0) <= 1e-9


@pytest.mark.parametrize("family", FAMILIES)
def test_energy_of_a_displacement_is_invariant_under_a_rigid_motion(family):
    rot, b = np.exp(1.1j), -7 + 3j
    g0, g1 = graph(), graph(rot, b)
    d = np.random.default_rng(0).standard_normal(g0.V) + 1j * np.random.default_rng(1).standard_normal(g0.V)
    e0 = np.linalg.norm(feature_matrix(family(g0), g0.V) @ d) ** 2
    e1 = np.linalg.norm(feature_matrix(family(g1), g1.V) @ (rot * d)) ** 2
    assert e0 > 1e-3 and abs(e0 - e1) <= 1e-9 * e0
    # a similarity motion of the whole graph costs nothing
    assert np.linalg.norm(feature_matrix(family(g0), g0.V) @ ((rot - 1) * g0.pos + b)) <= 1e-9 * np.abs(g0.pos).max()


def test_spatial_weight_is_eq5_and_a_uniform_scale_leaves_the_spatial_energy_alone():
    g0, g1 = graph(), graph(3.0)
    f0, f1 = spatial_features(g0), spatial_features(g1)
    p = g0.pos
    d2 = np.abs(p[f0.u] - p[f0.v]) ** 2 + np.abs(p[f0.w] - p[f0.v]) ** 2
    small = np.abs(f0.c) <= C_MAX
    assert np.allclose(f0.weight[small], 1 / d2[small])
    d = np.random.default_rng(2).standard_normal(g0.V) + 0j
    e0 = np.linalg.norm(feature_matrix(f0, g0.V) @ d) ** 2
    e1 = np.linalg.norm(feature_matrix(f1, g1.V) @ (3.0 * d)) ** 2
    assert abs(e0 - e1) <= 1e-9 * e0


def test_a_row_is_one_minus_c_u_plus_c_w_minus_v_with_its_signs():
    pos = np.array([0, 2, 1 + 1j, 5 + 5j])
    f = make_features(pos, [0], [2], [1], weight=[4.0])
    assert np.isclose(f.c[0], 0.5 + 0.5j)
    A = feature_matrix(f, 4).toarray()
    z = np.array([1, 2j, 3, 7])
    want = 2.0 * ((1 - f.c[0]) * z[0] + f.c[0] * z[1] - z[2])       # sqrt(weight) = 2
    assert np.isclose((A @ z)[0], want)
    assert A[0, 3] == 0
    cols, coefs = feature_terms(f)
    assert np.isclose(sum(c * z[k] for k, c in zip(cols, coefs))[0], want)


def test_degenerate_and_returning_rows():
    # one person standing still: u = v = w, the midpoint form, annihilating the original
    pos = np.array([1 + 1j, 1 + 1j, 1 + 1j, 1 + 1j, 3 + 0j])
    f = make_features(pos, [0, 0], [1, 4], [2, 3])
    assert f.degenerate.tolist() == [True, True]
    assert f.returning.tolist() == [False, True]
    A = feature_matrix(f, 5).toarray()
    assert np.allclose(A @ pos, 0)
    z = np.array([1, 10, 3, 5, 100j])
    assert np.isclose((A @ z)[0], (1 + 3) / 2 - 10)      # (d_u + d_w)/2 - d_v
    assert np.isclose((A @ z)[1], (1 - 5) / 2)           # (d_u - d_w)/2, v unconstrained
    assert A[1, 4] == 0


def test_large_local_coordinates_are_weighted_down_to_c_max():
    pos = np.array([0, 0.01, 5j])
    f = make_features(pos, [0], [2], [1])
    assert abs(f.c[0]) > C_MAX
    assert np.isclose(abs(f.c[0]) * np.sqrt(f.weight[0]), C_MAX)


def test_temporal_feature_of_a_return_takes_its_frame_from_two_samples_away():
    # out and back: the samples at t-1 and t+1 coincide, t is elsewhere
    x = np.array([0, 1, 2, 1, 0, -1], float)
    P = np.stack([x, np.zeros_like(x)], 1)[:, None, :]
    P = np.concatenate([P, P + [0, 1]], axis=1)
    g = MotionGraph(Motion(P, [1, 2], 1.0), sample_every=1)
    f = temporal_features(g)
    assert not f.degenerate.any() and not f.returning.any()      # widened, each has a frame
    assert np.allclose(feature_matrix(f, g.V) @ g.pos, 0, atol=1e-12)
    # rotating the whole motion rotates every row's value: rotation-covariant
    d = np.random.default_rng(5).standard_normal(g.V) + 0j
    rot = np.exp(0.4j)
    z = g.pos * rot
    g2 = MotionGraph(Motion(g.to_array(z), [1, 2], 1.0), sample_every=1)
    f2 = temporal_features(g2)
    assert np.allclose(feature_matrix(f2, g2.V) @ (rot * d), rot * (feature_matrix(f, g.V) @ d))


def test_gram_matrices_and_gram_apply_match_the_feature_matrices():
    g = graph()
    fams = [spatial_features(g), temporal_features(g)]
    A = [feature_matrix(f, g.V) for f in fams]
    w = [(1.0, 0.0), (0.5, 2.0)]
    M0, M1 = gram_matrices([lambda f=f, wi=wi: (*feature_terms(f), wi) for f, wi in zip(fams, w)], g.V)
    want0 = (A[0].conj().T @ A[0] + 0.5 * A[1].conj().T @ A[1]).toarray()
    want1 = (2.0 * A[1].conj().T @ A[1]).toarray()
    assert np.allclose(M0.toarray(), want0, atol=1e-10) and np.allclose(M1.toarray(), want1, atol=1e-10)
    assert np.array_equal(M0.indices, M1.indices)
    z = np.random.default_rng(6).standard_normal(g.V) + 1j
    assert np.allclose(gram_apply(*feature_terms(fams[1]), g.V, z), A[1].conj().T @ (A[1] @ z))
    assert all(m.nnz == 0 for m in gram_matrices([], 4))


def test_edge_matrix_rows_are_edge_vectors():
    g = graph()
    f = spatial_features(g)
    B = edge_matrix(f, g.V)
    e = B @ g.pos
    assert np.allclose(e[:len(f)], g.pos[f.u] - g.pos[f.v])
    assert np.allclose(e[len(f):], g.pos[f.w] - g.pos[f.v])
    cols, coefs = edge_terms(f)
    assert np.allclose(sum(c * g.pos[k] for k, c in zip(cols, coefs)), e)


def test_fit_rotations_recovers_a_known_rotation_far_from_the_origin():
    rng = np.random.default_rng(7)
    tri = rng.standard_normal((5, 3)) + 1j * rng.standard_normal((5, 3)) + 4e6
    theta = np.array([0.0, 0.3, -1.0, 2.0, 3.0])
    moved = tri.mean(1, keepdims=True) * 0 + np.exp(1j * theta)[:, None] * tri + 10
    p1 = moved.ravel()
    groups = np.arange(15).reshape(5, 3)
    r = fit_rotations(groups, tri - tri.mean(1, keepdims=True), p1)
    assert np.allclose(np.angle(r), np.angle(np.exp(1j * theta)), atol=1e-6)
    assert np.allclose(np.abs(r), 1)


def test_rotation_fit_of_the_original_is_identity_and_step2_rhs_vanishes():
    g = graph()
    f = spatial_features(g)
    R = RotationFit(f, g.pos, 1.0)
    assert R.n_groups == len(np.unique(np.sort(np.stack([f.u, f.v, f.w], 1), 1), axis=0))
    assert np.allclose(R.rotations(g.pos), 1)
    assert np.allclose(R.rotations(np.zeros(g.V), displacement=True), 1)
    assert np.allclose(R.rhs(g.pos), 0, atol=1e-9)
    rot = np.exp(0.5j)
    assert np.allclose(R.rotations(rot * g.pos + 3), rot)
    assert np.abs(R.rhs(rot * g.pos)).max() > 1e-3
