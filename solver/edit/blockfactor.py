"""A block-tridiagonal Cholesky factor of one connected piece in time order
(issue 17: one big connected piece, a crowd that never empties).

Ordered plane after plane (pieces.time_band), the energies of §4 couple a
vertex only to vertices at most two planes away, so the matrix L_A = L + sA S
of a piece is block tridiagonal when its rows are cut into consecutive blocks
each reaching no further than the next one.  Its Cholesky factor keeps that
structure, with dense blocks:

    L_A = R R^H,   R = [[R_0], [C_0, R_1], [C_1, R_2], ...]
    R_k R_k^H = A_kk - C_k-1 C_k-1^H,   C_k = A_k+1,k R_k^-H

so a solve is a dense triangular solve and a product per block: LAPACK and
BLAS-3 on all right-hand sides at once.  Against SuperLU in the same time
order (its LU stores both triangles, and its solve does one column at a time
and needed a refinement step each time) this is what makes the columns of a
new constraint set and the gesture's responses cheap on a 100k-vertex piece
(measured: pieces.py's notes).

>>> import numpy as np, scipy.sparse as sp
>>> n = 50
>>> A = sp.diags([-np.ones(n - 1), 2.5 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsc() + 0j
>>> f = BlockFactor.of(A, np.arange(n), min_block=8)
>>> b = np.arange(n) + 1j
>>> bool(np.abs(A @ f.solve(b) - b).max() < 1e-12), f.n_blocks > 1
(True, True)
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import blas, lapack

# Rows merged into a block at least (small planes: fewer, larger BLAS calls).
MIN_BLOCK = 48
# A block larger than this is not made (the caller factors by SuperLU instead):
# dense blocks of planes that large would cost more than a sparse factor.
MAX_BLOCK = 1200
# A solve is refined once when its relative residual exceeds this.
REFINE_ABOVE = 1e-9


def blocks_of(Mp: sp.csr_matrix, min_block: int = MIN_BLOCK) -> np.ndarray | None:
    """Block boundaries (ptr, starting with 0, ending with n) of the symmetric
    matrix Mp (already in its order) such that every nonzero lies in a diagonal
    block or next to one; None when a block would exceed MAX_BLOCK."""
    n = Mp.shape[0]
    if n == 0:
        return np.zeros(1, np.int64)
    nz = np.diff(Mp.indptr) > 0
    reach = np.arange(n)
    if Mp.nnz:
        last = np.maximum.reduceat(Mp.indices, Mp.indptr[:-1][nz]) if nz.any() else np.zeros(0, int)
        reach[nz] = np.maximum(last, np.arange(n)[nz])
    reach = np.maximum.accumulate(reach)           # reach of rows [0, i]: the furthest column
    ptr = [0]
    end = min(n, max(min_block, 1))
    while True:
        ptr.append(end)
        if end >= n:
            break
        nxt = max(int(reach[end - 1]) + 1, end + min_block)   # rows of this block reach into the next only
        nxt = min(nxt, n)
        if nxt - end > MAX_BLOCK or end - ptr[-2] > MAX_BLOCK:
            return None
        end = nxt
    if ptr[-1] - ptr[-2] > MAX_BLOCK:
        return None
    return np.asarray(ptr, np.int64)


class BlockFactor:
    """Cholesky factor of a Hermitian positive definite block-tridiagonal matrix.

    perm : the order (rows of M as blocks see them); ptr : block boundaries;
    R : the diagonal blocks' lower Cholesky factors; C : the sub-diagonal blocks.
    solve(b) takes (n,) or (n, k) complex in M's own numbering.
    """

    def __init__(self, M, perm, ptr):
        M = sp.csr_matrix(M)
        self.M = M
        self.n = M.shape[0]
        self.perm = np.asarray(perm, np.int64)
        self.ptr = ptr
        nb = len(ptr) - 1
        m = np.diff(ptr)
        Mp = M[self.perm][:, self.perm].tocoo()
        blk = np.repeat(np.arange(nb), m)
        bi, bj = blk[Mp.row], blk[Mp.col]
        # dense diagonal blocks (lower triangle used) and sub-diagonal blocks, column-major
        offD = np.r_[0, np.cumsum(m * m)]
        offC = np.r_[0, np.cumsum(m[1:] * m[:-1])]
        D = np.zeros(int(offD[-1]), complex)
        C = np.zeros(int(offC[-1]), complex)
        on = bi == bj
        i, j, k = Mp.row[on], Mp.col[on], bi[on]
        np.add.at(D, offD[k] + (i - ptr[k]) + (j - ptr[k]) * m[k], Mp.data[on])
        low = bi == bj + 1
        i, j, k = Mp.row[low], Mp.col[low], bj[low]                # block (k+1, k)
        np.add.at(C, offC[k] + (i - ptr[k + 1]) + (j - ptr[k]) * m[k + 1], Mp.data[low])
        self.R, self.C = [], []
        S = D[offD[0]:offD[1]].reshape(m[0], m[0], order="F")
        for b in range(nb):
            Rk, info = lapack.zpotrf(S, lower=1, clean=1, overwrite_a=1)
            if info != 0:
                raise np.linalg.LinAlgError(f"block {b} is not positive definite (zpotrf info {info})")
            self.R.append(Rk)
            if b + 1 < nb:
                E = C[offC[b]:offC[b + 1]].reshape(m[b + 1], m[b], order="F")
                Ck = blas.ztrsm(1.0, Rk, E, side=1, lower=1, trans_a=2, overwrite_b=1)   # E R^-H
                self.C.append(Ck)
                S = D[offD[b + 1]:offD[b + 2]].reshape(m[b + 1], m[b + 1], order="F")
                S = blas.zherk(-1.0, Ck, beta=1.0, c=S, lower=1, overwrite_c=1)
        self.entries = int(sum(r.size for r in self.R) + sum(c.size for c in self.C))

    @classmethod
    def of(cls, M, perm, min_block: int = MIN_BLOCK):
        """The factor of M in the order perm, or None when its blocks would be too
        large or M is not (numerically) positive definite."""
        M = sp.csr_matrix(M)
        if M.shape[0] == 0:
            return None
        ptr = blocks_of(M[perm][:, perm].tocsr(), min_block)
        if ptr is None:
            return None
        try:
            return cls(M, perm, ptr)
        except np.linalg.LinAlgError:
            return None

    @property
    def n_blocks(self) -> int:
        return len(self.ptr) - 1

    def _direct(self, b):
        """R^-H R^-1 b for b (n, k) in the block order."""
        ptr, R, C = self.ptr, self.R, self.C
        nb = len(R)
        k = b.shape[1]
        y = [None] * nb
        prev = None
        rows = np.flatnonzero(np.any(b != 0, axis=1))
        first = int(np.searchsorted(ptr, rows[0], side="right") - 1) if len(rows) else nb
        for i in range(first):                     # b is zero there: so is R^-1 b
            y[i] = np.zeros((ptr[i + 1] - ptr[i], k), complex, order="F")
        for i in range(first, nb):
            rhs = np.asfortranarray(b[ptr[i]:ptr[i + 1]])
            if prev is not None:
                rhs = blas.zgemm(-1.0, C[i - 1], prev, beta=1.0, c=rhs, overwrite_c=1)
            prev = y[i] = blas.ztrsm(1.0, R[i], rhs, lower=1, overwrite_b=1)
        x = np.empty((self.n, k), complex)
        nxt = None
        for i in range(nb - 1, -1, -1):
            rhs = y[i]
            if nxt is not None:
                rhs = blas.zgemm(-1.0, C[i], nxt, beta=1.0, c=rhs, trans_a=2, overwrite_c=1)
            nxt = blas.ztrsm(1.0, R[i], rhs, lower=1, trans_a=2, overwrite_b=1)
            x[ptr[i]:ptr[i + 1]] = nxt
        return x

    def solve(self, b: np.ndarray, x0=None) -> np.ndarray:
        """x with M x = b, b (n,) or (n, k) complex; one refinement step where the
        relative residual exceeds REFINE_ABOVE.  (x0: accepted, as Factored's.)"""
        b = np.asarray(b, complex)
        one = b.ndim == 1
        B = b.reshape(self.n, -1)
        if B.shape[1] == 0 or self.n == 0:
            return np.zeros(b.shape, complex)
        p = self.perm
        X = np.empty_like(B)
        X[p] = self._direct(B[p])
        R = B - self.M @ X
        nb = np.maximum(np.linalg.norm(B, axis=0), 1e-300)
        bad = np.linalg.norm(R, axis=0) > REFINE_ABOVE * nb
        if bad.any():
            Rb = R[:, bad]
            dX = np.empty_like(Rb)
            dX[p] = self._direct(Rb[p])
            X[:, bad] += dX
        return X[:, 0] if one else X
