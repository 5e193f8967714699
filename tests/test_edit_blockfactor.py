"""solver/edit/blockfactor.py: the block-tridiagonal Cholesky factor of a piece in
time order.  Measured: its blocks hold every nonzero of the matrix next to the
diagonal; its solves against SuperLU's (one and many columns, on a real-structured
piece's step-1 and step-2 matrices with their anchor springs); and the cases it
refuses (not positive definite, blocks too large, an order that is not banded,
an empty matrix), which the caller then factors by SuperLU."""
import numpy as np
import pytest
import scipy.sparse as sp

from solver import MotionGraph
from solver.dev.realdata import real_structured
from solver.edit import Problem, blockfactor as BF
from solver.edit.pieces import cache_of, time_band
from solver.linsolve import Factored


@pytest.fixture(scope="module")
def piece():
    g = MotionGraph(real_structured(2))
    p = Problem(g)
    c = cache_of(p)
    big = int(np.argmax(np.bincount(g.component)))
    vs = c.vertices(big)
    a, b = p.anchors
    anchor = np.zeros(len(vs))
    anchor[c.local[[a[big], b[big]]]] = 1
    Ms = {s: (c.matrix(big, s) + sp.diags(c.sA[s] * anchor)).tocsc() for s in (1, 2)}
    return g, vs, Ms, time_band(g, vs)


def test_every_nonzero_lies_in_a_diagonal_block_or_next_to_one(piece):
    g, vs, Ms, perm = piece
    Mp = Ms[1][perm][:, perm].tocoo()
    ptr = BF.blocks_of(Mp.tocsr())
    assert ptr[0] == 0 and ptr[-1] == len(vs) and np.all(np.diff(ptr) > 0)
    blk = np.searchsorted(ptr, np.arange(len(vs)), side="right") - 1
    assert np.abs(blk[Mp.row] - blk[Mp.col]).max() == 1
    assert np.diff(ptr).max() <= BF.MAX_BLOCK and len(ptr) - 1 > 20


@pytest.mark.parametrize("step", [1, 2])
def test_solves_match_superlu_for_one_and_many_columns(piece, step):
    g, vs, Ms, perm = piece
    M = Ms[step]
    f = BF.BlockFactor.of(M, perm)
    assert f is not None and f.n_blocks > 20
    ref = Factored(M, perm=perm)
    rng = np.random.default_rng(step)
    B = rng.standard_normal((len(vs), 6)) + 1j * rng.standard_normal((len(vs), 6))
    B[:, 0] = 0
    B[len(vs) // 2, 0] = 1                            # a unit column, as a kept column is
    X = f.solve(B)
    Xr = ref.solve(B)
    scale = np.abs(Xr).max(axis=0)
    assert np.all(np.abs(X - Xr).max(axis=0) <= 1e-8 * scale), np.abs(X - Xr).max(axis=0) / scale
    res = np.linalg.norm(B - M @ X, axis=0) / np.linalg.norm(B, axis=0)
    assert res.max() <= BF.REFINE_ABOVE
    x1 = f.solve(B[:, 3])                              # one column alone: the same answer
    assert x1.shape == (len(vs),) and np.abs(x1 - X[:, 3]).max() <= 1e-12 * scale[3]
    assert f.solve(np.zeros((len(vs), 0), complex)).shape == (len(vs), 0)


def test_refuses_what_it_cannot_factor():
    n = 30
    lap = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsc() + 0j
    # singular (a path graph's Laplacian has the constant in its null space)
    sing = lap.tolil()
    sing[0, 0] = 1
    sing[n - 1, n - 1] = 1
    assert BF.BlockFactor.of(sing.tocsc(), np.arange(n), min_block=4) is None
    indef = lap - 5 * sp.eye(n)
    assert BF.BlockFactor.of(indef.tocsc(), np.arange(n), min_block=4) is None
    assert BF.BlockFactor.of(sp.csc_matrix((0, 0), dtype=complex), np.arange(0)) is None


def test_refuses_blocks_larger_than_the_limit(monkeypatch):
    n = 200
    A = (sp.random(n, n, density=0.05, random_state=1) + 0j)
    A = A @ A.T + 10 * sp.eye(n)                       # positive definite, couplings far apart
    assert BF.blocks_of(A.tocsr(), 8) is not None      # (one large block is still within the limit)
    monkeypatch.setattr(BF, "MAX_BLOCK", 50)
    assert BF.blocks_of(A.tocsr(), 8) is None and BF.BlockFactor.of(A, np.arange(n), 8) is None
    band = sp.diags([np.ones(n - 1), 4 * np.ones(n), np.ones(n - 1)], [-1, 0, 1]).tocsc() + 0j
    f = BF.BlockFactor.of(band, np.arange(n), 8)       # banded: small blocks, exact
    assert f is not None and np.diff(f.ptr).max() <= 50
    b = np.arange(n) * (1 + 1j)
    assert np.abs(band @ f.solve(b) - b).max() < 1e-12
    perm = np.random.default_rng(0).permutation(n)     # the same matrix in an order that is not banded
    assert BF.BlockFactor.of(band, perm, 8) is None
