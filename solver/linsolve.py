"""Sparse Hermitian positive semidefinite solves, factored once, solved often.

The editing matrices are complex Hermitian (see features.py).  They can be
singular on purpose: a piece of the graph whose constraints leave a rotation
undetermined.  We factor M + mu*diag(M) with SuperLU (symmetric mode, the
MMD(A^T+A) ordering, which suits this 2D-plus-time graph) and recover the
exact solution of M x = b by preconditioned conjugate gradients with that
factorization as the preconditioner: where M is well-conditioned the first
direct solve is already exact to ~1e-10 and CG stops at once; directions in
M's null space stay where they started (zero displacement), never drift.

Ordering: above ND_ABOVE unknowns the factor uses a nested-dissection
ordering from METIS (pymetis; permute, then SuperLU with NATURAL), which on
these space-time graphs has far less fill than MMD (measurements:
docs/design.md).

Beyond the direct limit the editor solves by `pcg` with a two-level
preconditioner (subspace.py): the iterative counterpart of Factored.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from .superlu import splu

from .errors import Cancelled

MU = 1e-10
# Nested dissection (METIS) pays from about this many unknowns; below, MMD's
# fill is as small and needs no ordering pass.
ND_ABOVE = 8000


def nested_dissection(M: sp.spmatrix) -> np.ndarray | None:
    """A fill-reducing permutation of M's graph by METIS nested dissection, or None
    when pymetis is not installed (SuperLU's MMD is used then)."""
    try:
        import pymetis
    except ImportError:  # pragma: no cover - pymetis is a declared dependency
        return None
    S = sp.csr_matrix(M, copy=True)
    S.setdiag(0)
    S.eliminate_zeros()
    S = (abs(S) + abs(S).T).tocsr()          # symmetric pattern, as METIS wants
    adj = pymetis.CSRAdjacency(S.indptr.astype(np.int32), S.indices.astype(np.int32))
    perm, _ = pymetis.nested_dissection(adjacency=adj)
    return np.asarray(perm, np.int64)


class Factored:
    """precompute/solve split: Factored(M).solve(b) with M fixed.

    M : (n, n) complex Hermitian PSD sparse matrix.
    ordering : "auto" (nested dissection above ND_ABOVE unknowns, else MMD) or
        "mmd" (block-diagonal matrices, e.g. one block per trajectory: MMD keeps
        them banded, docs/design.md).
    perm : a nested-dissection permutation to reuse (another matrix of the same
        pattern, e.g. the other step's: `Factored.perm`).
    """

    def __init__(self, M: sp.spmatrix, mu: float = MU, rtol: float = 1e-13, maxiter: int = 30,
                 ordering: str = "auto", perm: np.ndarray | None = None):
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
        if perm is not None:
            self._perm = perm
        else:
            self._perm = nested_dissection(M) if ordering == "auto" and self.n > ND_ABOVE else None
        try:
            self._lu = self._factor(M)
            x = np.random.default_rng(0).standard_normal(self.n) + 0j
            err = np.linalg.norm(self._direct(M @ x) - x) / np.linalg.norm(x)
            ok = np.isfinite(err) and err < 1e-6
        except RuntimeError:
            ok = False
        if not ok:
            reg = mu * np.maximum(dg, 1e-3 * scale)
            self._lu = self._factor(M + sp.diags(reg))
            self.regularized = True

    @property
    def perm(self):
        """The nested-dissection permutation used (None: SuperLU's MMD)."""
        return self._perm

    def _factor(self, M):
        if self._perm is None:
            return splu(sp.csc_matrix(M), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                        options=dict(SymmetricMode=True))
        p = self._perm
        return splu(sp.csc_matrix(M)[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                    options=dict(SymmetricMode=True))

    def _direct(self, b):
        if self._perm is None:
            return self._lu.solve(b)
        p = self._perm
        x = np.empty_like(b, dtype=complex)
        x[p] = self._lu.solve(np.ascontiguousarray(b[p]))
        return x

    def solve(self, b: np.ndarray, x0=None) -> np.ndarray:
        """x with M x = b (b: (n,) or (n, k) complex); PCG refines the direct solve.
        (x0 is accepted for the iterative solver's interface and not needed.)"""
        if self.n == 0:
            return np.zeros_like(b, dtype=complex)
        b = np.asarray(b, dtype=complex)
        if b.ndim == 2:
            if b.shape[1] == 0:
                return np.zeros((self.n, 0), complex)
            # all columns in one multi-column solve and one batched refinement
            # step.  Only a regularized (singular) factor needs more: PCG per
            # column recovers the exact solution in the near-null directions.
            X = self._direct(b)
            R = b - self.M @ X
            nb = np.maximum(np.linalg.norm(b, axis=0), 1e-300)
            bad = np.linalg.norm(R, axis=0) > self.rtol * nb
            if not bad.any():
                return X
            if not self.regularized:
                X[:, bad] += self._direct(np.ascontiguousarray(R[:, bad]))
                return X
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
        if not self.regularized:
            # the factor is of M itself: one refinement step reaches the accuracy
            # the conditioning allows (rtol can lie below it: measured, a PCG here
            # then ran all its iterations, 30 solves per call)
            return x + self._direct(r)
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


def pcg(apply_A, b: np.ndarray, precond, x0: np.ndarray | None = None, rtol: float = 1e-8,
        maxiter: int = 1000, callback=None, start: int = 0):
    """Preconditioned conjugate gradients for a Hermitian positive definite operator.

    apply_A, precond : callables (n,) complex -> (n,) complex (precond SPD);
    b : (n,) complex; x0 : warm start.  Stops at ||b - A x|| <= rtol ||b||, or
    after maxiter iterations.
    callback(iteration, relative_residual) -> bool: called after every
    iteration (and once before the first, with iteration `start`); True means
    stop now, and pcg raises solver.errors.Cancelled.  Iterations are numbered
    from `start` (a caller running several solves in a row keeps one count).
    Returns (x, iterations, relative residual) - the residual recomputed from
    x; it may lie above rtol when maxiter stopped the run (the caller says so).
    """
    from .errors import Cancelled

    def tell(it, res):
        if callback is not None and callback(start + it, float(res)):
            raise Cancelled(f"the exact solve was cancelled at iteration {start + it} "
                            f"(relative residual {res:.3g})")
    b = np.asarray(b, complex)
    nb = np.linalg.norm(b)
    if nb == 0:
        tell(0, 0.0)
        return np.zeros_like(b), 0, 0.0
    x = np.zeros_like(b) if x0 is None else np.array(x0, complex)
    r = b - apply_A(x) if x0 is not None else b.copy()
    res = np.linalg.norm(r) / nb
    it = 0
    tell(0, res)
    if res > rtol:
        z = precond(r)
        p = z.copy()
        rz = np.vdot(r, z).real
        for it in range(1, maxiter + 1):
            Ap = apply_A(p)
            pAp = np.vdot(p, Ap).real
            if not pAp > 0:
                break
            a = rz / pAp
            x += a * p
            r -= a * Ap
            res = np.linalg.norm(r) / nb
            tell(it, res)
            if res <= rtol:
                break
            z = precond(r)
            rz_new = np.vdot(r, z).real
            p = z + (rz_new / rz) * p
            rz = rz_new
    return x, it, float(np.linalg.norm(b - apply_A(x)) / nb)
