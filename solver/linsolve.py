"""Sparse Hermitian positive semidefinite solves, factored once, solved often.

The editing matrices are complex Hermitian (see features.py).  They can be
singular on purpose: a piece of the graph whose constraints leave a rotation
undetermined.  We factor M + mu*diag(M) with SuperLU (symmetric mode, the
MMD(A^T+A) ordering, which suits this 2D-plus-time graph) and recover the
exact solution of M x = b by preconditioned conjugate gradients with that
factorization as the preconditioner: where M is well-conditioned the first
direct solve is already exact to ~1e-10 and CG stops at once; directions in
M's null space stay where they started (zero displacement), never drift.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

MU = 1e-10


class Factored:
    """precompute/solve split: Factored(M).solve(b) with M fixed.

    M : (n, n) complex Hermitian PSD sparse matrix.
    """

    def __init__(self, M: sp.spmatrix, mu: float = MU, rtol: float = 1e-13, maxiter: int = 30):
        M = sp.csc_matrix(M)
        self.M = M
        self.n = M.shape[0]
        self.rtol, self.maxiter = rtol, maxiter
        self.iterations = 0
        if self.n == 0:
            self._lu = None
            return
        dg = M.diagonal().real
        scale = dg.mean() if dg.size and dg.mean() > 0 else 1.0
        self.regularized = False
        # try the exact matrix first; if it is (numerically) singular, factor
        # M + mu*diag and let PCG recover the exact solution
        try:
            self._lu = self._factor(M)
            x = np.random.default_rng(0).standard_normal(self.n) + 0j
            err = np.linalg.norm(self._lu.solve(M @ x) - x) / np.linalg.norm(x)
            ok = np.isfinite(err) and err < 1e-6
        except RuntimeError:
            ok = False
        if not ok:
            reg = mu * np.maximum(dg, 1e-3 * scale)
            self._lu = self._factor(M + sp.diags(reg))
            self.regularized = True

    @staticmethod
    def _factor(M):
        return splu(sp.csc_matrix(M), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                    options=dict(SymmetricMode=True))

    def _direct(self, b):
        return self._lu.solve(b)

    def solve(self, b: np.ndarray, x0=None) -> np.ndarray:
        """x with M x = b (b: (n,) or (n, k) complex); PCG refines the direct solve.
        (x0 is accepted for the iterative solver's interface and not needed.)"""
        if self.n == 0:
            return np.zeros_like(b, dtype=complex)
        b = np.asarray(b, dtype=complex)
        if b.ndim == 2:
            if b.shape[1] == 0:
                return np.zeros((self.n, 0), complex)
            X = self._direct(b)
            R = b - self.M @ X
            bad = np.linalg.norm(R, axis=0) > self.rtol * np.maximum(np.linalg.norm(b, axis=0), 1e-300)
            for j in np.nonzero(bad)[0]:
                X[:, j] = self.solve(b[:, j])
            return X
        nb = np.linalg.norm(b)
        if nb == 0:
            return np.zeros(self.n, complex)
        x = self._direct(b)
        r = b - self.M @ x
        if np.linalg.norm(r) <= self.rtol * nb:
            return x
        # PCG on M x = b, preconditioner = the regularized factorization
        z = self._direct(r)
        p = z.copy()
        rz = np.vdot(r, z).real
        for it in range(self.maxiter):
            Mp = self.M @ p
            pMp = np.vdot(p, Mp).real
            if pMp <= 0:
                break
            a = rz / pMp
            x += a * p
            r -= a * Mp
            self.iterations += 1
            if np.linalg.norm(r) <= self.rtol * nb:
                break
            z = self._direct(r)
            rz_new = np.vdot(r, z).real
            p = z + (rz_new / rz) * p
            rz = rz_new
        return x


class BlockJacobiCG:
    """The same interface as Factored for graphs too large to factor whole.

    Conjugate gradients on M x = b, preconditioned by the exact factorization
    of M's diagonal blocks (one block per time plane: planar, so they factor
    with little fill).  Memory stays O(nnz(M)); the solve is exact to rtol.
    """

    def __init__(self, M: sp.spmatrix, blocks: np.ndarray, rtol: float = 1e-12, maxiter: int = 3000):
        M = sp.csr_matrix(M)
        self.M, self.n = M, M.shape[0]
        self.rtol, self.maxiter = rtol, maxiter
        self.iterations = 0
        self.regularized = False
        same = blocks[M.nonzero()[0]] == blocks[M.nonzero()[1]]
        r, c = M.nonzero()
        D = sp.csr_matrix((np.asarray(M[r[same], c[same]]).ravel(), (r[same], c[same])), shape=M.shape)
        dg = D.diagonal().real
        D = D + sp.diags(1e-12 * np.maximum(dg, dg.mean()))
        self._lu = Factored._factor(D)

    def solve(self, b: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """x with M x = b; x0 warm-starts CG (a drag update starts from the last solve)."""
        b = np.asarray(b, dtype=complex)
        if b.ndim == 2:
            return np.stack([self.solve(b[:, j]) for j in range(b.shape[1])], axis=1) \
                if b.shape[1] else np.zeros((self.n, 0), complex)
        nb = np.linalg.norm(b)
        if nb == 0:
            return np.zeros(self.n, complex)
        x = np.zeros(self.n, complex) if x0 is None else np.array(x0, complex)
        r = b - self.M @ x if x0 is not None else b.copy()
        if np.linalg.norm(r) <= self.rtol * nb:
            return x
        z = self._lu.solve(r)
        p = z.copy()
        rz = np.vdot(r, z).real
        for _ in range(self.maxiter):
            Mp = self.M @ p
            a = rz / np.vdot(p, Mp).real
            x += a * p
            r -= a * Mp
            self.iterations += 1
            if np.linalg.norm(r) <= self.rtol * nb:
                break
            z = self._lu.solve(r)
            rz_new = np.vdot(r, z).real
            p = z + (rz_new / rz) * p
            rz = rz_new
        return x
