"""solver.linsolve: Factored (precompute/solve) and pcg, measured against dense solves."""
import numpy as np
import pytest
import scipy.sparse as sp

from solver.linsolve import Factored, pcg


def hermitian_pd(n, seed=0, density=0.2):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=density, random_state=seed) \
        + 1j * sp.random(n, n, density=density, random_state=seed + 1)
    M = (A @ A.conj().T + sp.eye(n) * 0.5).tocsc()
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    return M, b


def laplacian(n):
    """A path-graph Laplacian: PSD with the constant vector as its null space."""
    d = np.ones(n - 1)
    L = sp.diags([-d, np.r_[1, 2 * np.ones(n - 2), 1], -d], [-1, 0, 1]).astype(complex)
    return L.tocsc()


def test_factored_matches_a_dense_solve():
    M, b = hermitian_pd(40)
    x = Factored(M).solve(b)
    ref = np.linalg.solve(M.toarray(), b)
    assert np.linalg.norm(x - ref) <= 1e-10 * np.linalg.norm(ref)
    assert not Factored(M).regularized


def test_factored_solves_several_columns_like_one_at_a_time():
    M, _ = hermitian_pd(30, seed=3)
    B = np.random.default_rng(1).standard_normal((30, 4)) + 0j
    F = Factored(M)
    X = F.solve(B)
    assert X.shape == (30, 4)
    for j in range(4):
        assert np.allclose(X[:, j], np.linalg.solve(M.toarray(), B[:, j]), atol=1e-10)
    assert F.solve(np.zeros((30, 0))).shape == (30, 0)


def test_zero_right_hand_side_and_empty_matrix():
    M, _ = hermitian_pd(10)
    assert np.all(Factored(M).solve(np.zeros(10)) == 0)
    E = Factored(sp.csc_matrix((0, 0), dtype=complex))
    assert E.solve(np.zeros(0)).shape == (0,)


def test_nested_dissection_ordering_gives_the_same_solution():
    M, b = hermitian_pd(60, seed=5)
    F = Factored(M)
    from solver.linsolve import nested_dissection
    perm = nested_dissection(M)
    if perm is None:
        pytest.skip("pymetis not installed")
    assert sorted(perm.tolist()) == list(range(60))
    G = Factored(M, perm=perm)
    assert G.perm is perm
    assert np.allclose(G.solve(b), F.solve(b), atol=1e-10)


def test_singular_matrix_leaves_null_directions_at_zero():
    n = 20
    L = laplacian(n)
    F = Factored(L)
    assert F.regularized
    rng = np.random.default_rng(2)
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    b -= b.mean()                            # in the range of L
    x = F.solve(b)
    assert np.linalg.norm(L @ x - b) <= 1e-8 * np.linalg.norm(b)
    # the null direction (constant) is not moved: its component, in the
    # diag(M)-weighted inner product the regularization uses, stays zero
    d = L.diagonal().real
    assert abs(np.sum(d * x)) <= 1e-5 * np.linalg.norm(x)   # mu = 1e-10 amplifies round-off to ~1e-6
    # and so x is the solution of least diag(M)-norm: the weighted pseudo-inverse
    W = np.diag(np.sqrt(d))
    ref = np.linalg.solve(W, np.linalg.pinv(np.linalg.solve(W, np.linalg.solve(W, L.toarray()).T).T) @ np.linalg.solve(W, b))
    assert np.allclose(x, ref, atol=1e-4)


def test_block_singular_matrix_each_block_keeps_zero_mean():
    L = sp.block_diag([laplacian(8), laplacian(5), sp.eye(3)]).tocsc().astype(complex)
    b = np.random.default_rng(4).standard_normal(16) + 0j
    b[:8] -= b[:8].mean()
    b[8:13] -= b[8:13].mean()
    x = Factored(L, ordering="mmd").solve(b)
    assert np.allclose(L @ x, b, atol=1e-8)
    d = L.diagonal().real
    assert abs(np.sum(d[:8] * x[:8])) < 1e-4 and abs(np.sum(d[8:13] * x[8:13])) < 1e-4
    assert np.allclose(x[13:], b[13:])


@pytest.mark.parametrize("rtol", [1e-4, 1e-8, 1e-12])
def test_pcg_reaches_its_rtol(rtol):
    M, b = hermitian_pd(50, seed=7)
    d = M.diagonal()
    x, it, res = pcg(lambda v: M @ v, b, lambda r: r / d, rtol=rtol)
    measured = np.linalg.norm(b - M @ x) / np.linalg.norm(b)
    assert measured <= rtol * 1.0001 and abs(res - measured) < 1e-12
    assert it >= 1
    assert np.allclose(x, np.linalg.solve(M.toarray(), b), atol=rtol * 1e4)


def test_pcg_warm_start_at_the_solution_takes_no_iteration():
    M, b = hermitian_pd(30, seed=8)
    xs = np.linalg.solve(M.toarray(), b)
    x, it, res = pcg(lambda v: M @ v, b, lambda r: r, x0=xs, rtol=1e-8)
    assert it == 0 and res <= 1e-8 and np.allclose(x, xs)
    x, it, res = pcg(lambda v: M @ v, np.zeros(30), lambda r: r)
    assert it == 0 and res == 0 and not x.any()


def test_pcg_with_the_exact_inverse_converges_in_one_step():
    M, b = hermitian_pd(25, seed=9)
    inv = np.linalg.inv(M.toarray())
    x, it, res = pcg(lambda v: M @ v, b, lambda r: inv @ r, rtol=1e-10)
    assert it == 1 and res <= 1e-10


def test_pcg_does_not_change_the_warm_start_array():
    M, b = hermitian_pd(20, seed=10)
    x0 = np.ones(20, complex)
    keep = x0.copy()
    pcg(lambda v: M @ v, b, lambda r: r, x0=x0, rtol=1e-6)
    assert np.array_equal(x0, keep)
