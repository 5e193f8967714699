"""solver/post/collisions/qp.py: the dual QP 0 <= mu <= cap minimising
mu^T S mu / 2 - h^T mu is solved to its optimality (KKT) conditions, capped
or not, also with redundant (rank-deficient) rows; it agrees with scipy's
bounded minimiser."""
import numpy as np
import pytest
from scipy.optimize import minimize

from solver.post.collisions.qp import _box_qp, _dual_qp


def _problem(m, rank=None, seed=0):
    rng = np.random.default_rng(seed)
    C = rng.normal(size=(m, rank or m + 3))
    S = C @ C.T
    h = rng.normal(size=m) + 0.5
    return S, h


def _kkt(S, h, cap, mu, tol=1e-6):
    g = S @ mu - h
    scale = max(np.abs(h).max(), 1.0)
    assert np.all(mu >= -tol) and np.all(mu <= cap + tol)
    free = (mu > tol) & (mu < cap - tol)
    assert np.all(np.abs(g[free]) <= tol * scale)              # stationary where free
    assert np.all(g[mu <= tol] >= -tol * scale)                # at 0: the gradient points up
    assert np.all(g[mu >= cap - tol] <= tol * scale)           # at the cap: it points down


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("cap", [np.inf, 0.3])
def test_dual_qp_meets_the_kkt_conditions(seed, cap):
    S, h = _problem(8, seed=seed)
    caps = np.full(8, cap)
    mu, steps = _dual_qp(S, h, caps)
    assert steps >= 1
    _kkt(S + 1e-10 * np.mean(np.diag(S)) * np.eye(8), h, caps, mu, tol=1e-5)


@pytest.mark.parametrize("seed", range(3))
def test_redundant_rows_are_solved(seed):
    S, h = _problem(8, rank=3, seed=seed)                      # S is singular
    h = S @ np.abs(np.random.default_rng(seed).normal(size=8))  # consistent right-hand side
    mu, _ = _dual_qp(S, h, np.full(8, np.inf))
    assert np.all(np.isfinite(mu)) and np.all(mu >= 0)
    obj = lambda x: 0.5 * x @ S @ x - h @ x
    ref = minimize(obj, np.zeros(8), jac=lambda x: S @ x - h, bounds=[(0, None)] * 8, method="L-BFGS-B",
                   options=dict(ftol=1e-15, gtol=1e-12, maxiter=10000))
    assert obj(mu) <= ref.fun + 1e-6 * max(1.0, abs(ref.fun))


@pytest.mark.parametrize("seed", range(4))
def test_box_qp_matches_a_bounded_minimiser(seed):
    S, h = _problem(6, seed=seed)
    cap = np.full(6, 0.2)
    mu, k = _box_qp(S, h, cap, np.zeros(6))
    obj = lambda x: 0.5 * x @ S @ x - h @ x
    ref = minimize(obj, np.zeros(6), jac=lambda x: S @ x - h, bounds=[(0, 0.2)] * 6, method="L-BFGS-B",
                   options=dict(ftol=1e-15, gtol=1e-12))
    assert obj(mu) <= ref.fun + 1e-9
    assert np.allclose(mu, ref.x, atol=1e-5)
    assert 1 <= k <= 4 * 6 + 10
