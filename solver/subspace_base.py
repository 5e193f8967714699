"""The per-graph half of the preview's reduced system (subspace.Reduced, issue 17):
a factor of each step's Galerkin matrix plus anchor springs, kept per graph,
and the Woodbury solve of a constraint set's A~ = B + U W U^H through it."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .superlu import splu

#: up to this rank of the constraint set's update (2 per constrained vertex, 1
#: per anchor spring removed) Reduced solves through the per-graph factor of
#: ReducedBase and a dense capacitance matrix (Woodbury) instead of factoring
#: A~ per constraint set: the update's columns cost one multi-column
#: back-substitution, ~1 ms a column at 2.6k subspace columns, against 0.38 s
#: per step for the sparse LU of A~ (1000 x 100, loaded machine)
class _PermutedLU:
    """splu of M[p][:, p] (a nested-dissection order p) solving M x = b."""

    def __init__(self, M, p):
        self.p, self.shape = p, M.shape
        self.lu = splu(M[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))

    def solve(self, b):
        x = np.empty(b.shape, complex)
        x[self.p] = self.lu.solve(np.ascontiguousarray(b[self.p], dtype=complex))
        return x


def _factor(M: sp.spmatrix, nd: bool = False):
    """Sparse LU of a Hermitian positive (semi)definite reduced matrix; a relative
    1e-8 diagonal shift keeps near-dependent spline columns (a node whose support
    holds a handful of vertices) from a zero pivot.  nd: METIS nested dissection
    instead of MMD (the trajectory basis: MMD took 9 s on its 13k columns)."""
    M = sp.csc_matrix(M)
    dg = M.diagonal().real
    M = (M + sp.diags(1e-10 * (dg.max() if dg.size else 1.0) + 1e-8 * dg)).tocsc()
    if nd:
        from .linsolve import nested_dissection
        p = nested_dissection(M)
        if p is not None:
            return _PermutedLU(M, p)
    return splu(M, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))


#: Off (-1) by default: with it on, tests/test_edit_background.py (preview and
#: exact solves from two threads) crashes with heap corruption, about 1 run in 3
#: (3 in 10 on 2026-12-17 with every SuperLU factor made on long-lived threads,
#: solver/superlu.py, and 2 in 16 with OpenBLAS single-threaded; 0 in 30 with it
#: off).  The cause is not found.  600 is the measured value to use once it is:
#: tests/test_subspace_base.py runs it so (one thread).
WOODBURY_MAX_RANK = -1
WOODBURY_RANK_WHEN_ON = 600
#: ... and at most this fraction of the subspace columns (a small system is
#: factored as fast; with an update nearly its size - fig5 forced to the large
#: path: 46 of 54 - the capacitance matrix is nearly singular, rcond 1e-9, and
#: the preview moved by 8 cm), when the capacitance matrix's reciprocal
#: condition is at least WOODBURY_RCOND (1000 x 100: 1e-6 to 2e-4) and the solve
#: gives A~ y = A~ x for a random x to WOODBURY_CHECK (backward error)
WOODBURY_MAX_FRACTION = 0.25
WOODBURY_RCOND = 1e-8
WOODBURY_CHECK = 1e-6


class ReducedBase:
    """The per-graph half of a step's reduced system: B = P^T L P + P_A^T (s I) P_A,
    L's Galerkin matrix plus anchor springs of weight s (the mean diagonal of L,
    as the iterative strategy's springs: edit/problem.py spring_scale) at every
    piece's two anchor vertices (Problem.anchors), which hold each piece's
    similarity modes (L's null space, which the B-splines reproduce).  B is
    factored once per graph and step; each constraint set's A~ is B plus a
    low-rank update (Reduced, WOODBURY_MAX_RANK).

    sub : Subspace; Ac : its P^T L P; anchors : (n,) vertices; weight : s."""

    def __init__(self, sub, Ac, anchors, weight):
        self.anchors = np.unique(np.asarray(anchors, np.int64))
        self.weight = float(weight)
        PA = sub.rows(self.anchors)
        self.B = (Ac + self.weight * (PA.T @ PA)).tocsr()
        # canonical now, once: B is shared by every constraint set's Reduced, also
        # from the window's worker thread, and scipy sorts a matrix's indices in
        # place on its first fancy indexing; two threads doing that at once
        # corrupted the heap (test_edit_background crashed 1 run in 3)
        self.B.sum_duplicates()
        self.B.sort_indices()
        # nested dissection: on 1000 x 100's 2 586 columns more fill than MMD (1.87M
        # against 1.62M) but faster solves, 6.4 against 9.0 ms a column (84
        # columns: 0.15 against 0.21 s), and this factor is per graph
        self.lu = _factor(self.B, nd=True)
        self.k = sub.k


def reduced_base(problem, sub, Ac, step, weight):
    """ReducedBase of (problem, sub, step), made once and kept on the problem (the
    iterative strategy's per-graph preparation, under the problem's lock)."""
    a, b = problem.anchors
    with problem._lock:
        cache = problem.__dict__.setdefault("_reduced_bases", {})
        key = (id(sub), step)
        hit = cache.get(key)
        if hit is None or hit[0] is not sub:
            cache[key] = (sub, ReducedBase(sub, Ac, np.r_[a, b], weight))
        return cache[key][1]


class Woodbury:
    """(B + U W U^H)^-1 restricted to the columns `cols`, from B's factor:
    B^-1 - Z (W^-1 + U^H Z)^-1 Z^H with Z = B^-1 U.  B is block diagonal by
    connected piece, and `cols` are whole pieces, so B^-1 restricted to them is
    the inverse of B restricted to them.  solve(b) for b (n,) or (n, r)."""

    def __init__(self, base, cols, U, W, Winv):
        self.base, self.cols = base, np.asarray(cols)
        n = len(self.cols)
        self.shape = (n, n)
        self.Z = self._solve_base(U)                                  # (n, r)
        self.UH = U.conj().T.tocsr()
        G = U.conj().T @ self.Z
        G = np.asarray(G.toarray() if sp.issparse(G) else G)
        cap = Winv + (G + G.conj().T) / 2
        from scipy.linalg import lu_factor
        from scipy.linalg.lapack import get_lapack_funcs
        self._cap = lu_factor(cap, check_finite=True)
        gecon, = get_lapack_funcs(("gecon",), (cap,))
        self.rcond = float(gecon(self._cap[0], np.linalg.norm(cap, 1), norm="1")[0]) if len(cap) else 1.0
        # checked by its backward error: the residual of A~ y = A~ x for a random x
        # (the spline columns are near-dependent: A~ and B are singular to rounding
        # in a few directions that lift to ~0, where both factors carry the relative
        # 1e-8 shift of _factor; a Woodbury solve that lost its accuracy is left to
        # the sparse LU of A~)
        x = np.random.default_rng(0).standard_normal(n) + 0j
        Bc = base.B[self.cols][:, self.cols]
        Ax = Bc @ x + U @ (W @ (U.conj().T @ x))
        y = self.solve(Ax)
        Ay = Bc @ y + U @ (W @ (U.conj().T @ y))
        err = np.linalg.norm(Ay - Ax) / max(np.linalg.norm(Ax), 1e-300)
        self.err = err
        self.ok = bool(np.isfinite(err) and err < WOODBURY_CHECK and self.rcond >= WOODBURY_RCOND)

    def _solve_base(self, b):
        if sp.issparse(b):
            b = b.toarray()
        b = np.asarray(b, complex)
        full = np.zeros((self.base.k,) + b.shape[1:], complex)
        full[self.cols] = b
        return self.base.lu.solve(full)[self.cols]

    def correct(self, x):
        """B^-1-solved x (n,) or (n, r) -> the A~^-1 solution."""
        from scipy.linalg import lu_solve
        return x - self.Z @ lu_solve(self._cap, self.UH @ x)

    def solve(self, b):
        return self.correct(self._solve_base(b))
