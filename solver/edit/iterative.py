"""Iterative strategy: graphs beyond DIRECT_LIMIT vertices, where no factor of
the whole graph fits (issue 11; subspace.py).

Point constraints are eliminated, general rows enter by Lagrange multipliers.
Per step s (L = L1 of Eq. 4 or L2 of Eq. 9) and constraint structure:

* the preview: both steps minimized in a space-time B-spline subspace
  d = P~ a + Phi dK (subspace.Reduced: Eq. 4 projected, the Eq. 8 fits on the
  lifted step-1 graph, Eq. 9-10 projected; point constraints exact) - a small
  solve plus vector work per move;
* the exact answer: PCG on the free block (L_FF + S) x = b_F - L_FK dK to a
  relative residual of RTOL, preconditioned by a two-grid cycle (exact solves
  of each individual's trajectory block as the smoother, the subspace's
  reduced factorization as the coarse level), warm-started from the preview;
  the general rows by the Schur complement Gamma_F^H A^-1 Gamma_F, its columns
  solved by PCG once per structure, on the first exact solve.

>>> from solver import MotionGraph
>>> from solver.dev.synth import marching_group
>>> from solver.edit import Constraints, Problem
>>> g = MotionGraph(marching_group(4, 61, seed=1)); p = Problem(g)
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(9, "drag", g.pos[9] + 1)
>>> prep = prepare(p, c)
>>> sol = prep.solve(prep.targets(c))
>>> round(float(abs(sol.d[9] - 1)), 12), prep.mode, sol.info["residual"] <= RTOL
(0.0, 'iterative', True)
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lu_factor, lu_solve

from ..linsolve import pcg
from .. import subspace, subspace_base
from .diagnose import raise_conflict
from .prepared import Prepared, layout_for
from .smoother import TrajectorySmoother
from .problem import spring_scale

# The exact iterative solve stops at this relative residual.
RTOL = 1e-8
# ... or after this many iterations per step (then unconverged: Solution.info
# says so; tests lower it).  Read at each solve.
MAXITER = 1000


def step_scale(problem, step) -> float:
    """problem.spring_scale of the step's matrix, computed once per problem (its
    diagonal: 17 ms a call at 100k vertices, 0.25 s at 1M)."""
    with problem._lock:
        cache = problem.__dict__.setdefault("_spring_scales", {})
        if step not in cache:
            cache[step] = spring_scale(problem.matrix(step))
        return cache[step]


def prepare_graph(problem) -> None:
    """The per-graph parts of this strategy, built where a caller opens a graph
    (each is otherwise built on the first constraint set): the subspace and its
    Galerkin matrices, each step's ReducedBase factor and trajectory band factor."""
    from .smoother import trajectory_factor
    sub, Ac, _ = problem.subspace()
    for s, L in problem.steps():
        subspace_base.reduced_base(problem, sub, Ac[s], s, step_scale(problem, s))
        trajectory_factor(problem, L)


def graph_parts(problem) -> dict:
    """What of prepare_graph's parts `problem` holds now (nothing is built):
    {'subspace': the B-spline subspace and its Galerkin matrices are built,
    'reduced_bases': ReducedBase factors kept, 'trajectory_factors': trajectory
    band factors kept}."""
    with problem._lock:
        return {"subspace": "bspline" in (problem._sub or {}),
                "reduced_bases": len(problem.__dict__.get("_reduced_bases", {})),
                "trajectory_factors": len(problem.__dict__.get("_trajectory_factors", {}))}


class IterativePrepared(Prepared):
    """Reduced systems and smoothers of one constraint structure (see the module)."""
    mode = "iterative"

    def __init__(self, problem, constraints, layout):
        super().__init__(problem, constraints, layout)
        g = problem.graph
        lay = layout
        a, b = problem.anchors
        in_solve = lay.solve[g.component]
        K = lay.K
        free = in_solve.copy()
        free[K] = False
        spring = np.zeros(g.V, bool)
        for p in np.nonzero(lay.solve & (lay.nfixed < 2))[0]:
            spring[[a[p], b[p]]] = True
        spring &= free
        sub, Ac, adj = self._subspace(problem)
        Phi = local_responses(problem.L1, adj, K, self._patch_hops())
        use = np.nonzero(lay.solve[sub.col_piece])[0]
        cols = lay.general_cols
        Gam = None
        if cols:
            r = np.concatenate([vv for vv, _ in cols])
            c = np.concatenate([np.full(len(vv), j) for j, (vv, _) in enumerate(cols)])
            x = np.concatenate([cc for _, cc in cols])
            Gam = sp.csc_matrix((x, (r, c)), shape=(g.V, len(cols)))
        self.K, self.free, self.spring, self.Gam = K, free, spring, Gam
        self.fixed_idx = np.nonzero(~free)[0]
        self.outside = np.nonzero(~in_solve)[0]
        self._in_solve = in_solve
        self.steps = {s: self._prepare_step(L, spring * step_scale(problem, s), sub, Ac[s], Phi, use,
                                            self._base(problem, sub, Ac[s], s, L))
                      for s, L in problem.steps()}
        self._schur = {}                  # step -> (Zg, LU): built on the first exact solve

    def _subspace(self, problem):
        return problem.subspace()

    def _patch_hops(self):
        return subspace.PATCH_HOPS

    def _base(self, problem, sub, Ac, s, L):
        """The per-graph factor of the step's reduced matrix (subspace.ReducedBase)."""
        return subspace_base.reduced_base(problem, sub, Ac, s, step_scale(problem, s))

    def _reduced(self, L, sw, sub, Ac, Phi, use, base):
        return subspace.Reduced(sub, Ac, L, self.K, Phi, sw, use, rows=self.Gam, base=base,
                                solved=self._in_solve)

    def _reduced_step(self, L, sw, sub, Ac, Phi, use, base=None):
        red = self._reduced(L, sw, sub, Ac, Phi, use, base)
        return {"L": L, "sw": sw, "springs": bool(sw.any()), "red": red}

    def _prepare_step(self, L, sw, sub, Ac, Phi, use, base=None):
        red = self._reduced(L, sw, sub, Ac, Phi, use, base)
        # smoother: exact solves of each individual's trajectory block of L_FF
        # (one banded Cholesky factorization, smoother.py)
        return {"L": L, "sw": sw, "springs": bool(sw.any()), "red": red,
                "smooth": TrajectorySmoother(self.problem, L, self.free, sw)}

    def _operators(self, st):
        """(A, M): (L_FF + S) on the free set, and the two-grid preconditioner."""
        L, sw, red, S = st["L"], st["sw"], st["red"], st["smooth"]
        fixed_idx, springs = self.fixed_idx, st["springs"]

        def A(x):
            y = subspace.matvec(L, x)
            if springs:
                y += sw * x
            y[fixed_idx] = 0
            return y

        def M(r):                                            # smooth, coarse, smooth
            y = S._direct(r)
            y = y + red.coarse(r - A(y))
            return y + S._direct(r - A(y))
        return A, M

    def _schur_of(self, s, A, M):
        """Zg = A^-1 Gamma_F (by PCG), the LU of Gamma_F^H Zg and the largest
        relative residual of Zg's columns, once per step."""
        with self._lock:
            if s not in self._schur:
                GF = self.Gam.toarray() * self.free[:, None]
                runs = [pcg(A, GF[:, j], M, None, RTOL, MAXITER) for j in range(GF.shape[1])]
                Zg = np.stack([x for x, _, _ in runs], 1)
                worst = max(res for _, _, res in runs)
                Km = (GF.conj().T @ Zg).real
                try:
                    lu = lu_factor((Km + Km.T) / 2, check_finite=True)
                except (np.linalg.LinAlgError, ValueError):
                    raise_conflict(self.Gam.toarray(), self.layout.general_labels, 0)
                self._schur[s] = (Zg, lu, worst)
            return self._schur[s]

    def _finish(self, targets, d):
        if len(self.outside):
            d[self.outside] = 0
        return targets.finish(self.problem.graph, self.layout, d)

    def _step(self, s, b, targets, preview, x0, progress=None):
        st = self.steps[s]
        red, L, sw = st["red"], st["L"], st["sw"]
        free, K, Gam = self.free, self.K, self.Gam
        dK, hg = targets.dK, targets.h_general
        if st["springs"]:
            rhs_b = b + sw * targets.prior_translation(self.problem.graph, self.spring)
        else:
            rhs_b = b
        if preview:
            return self._finish(targets, red.solve(rhs_b, dK, hg, fast=True)), None
        dfix = np.zeros(self.problem.V, complex)
        dfix[K] = dK
        A, M = self._operators(st)
        rhs = rhs_b - L @ dfix
        rhs[~free] = 0
        if x0 is None:
            x0 = red.solve(rhs_b, dK, hg)
        x0 = np.where(free, x0, 0)
        maxiter = MAXITER
        cb, start = (progress.callback, progress.count) if progress is not None else (None, 0)
        x, it, res = pcg(A, rhs, M, x0, RTOL, maxiter, cb, start)
        if progress is not None:
            progress.count += it
        if Gam is not None:                                  # general rows: Schur complement
            Zg, lu, worst = self._schur_of(s, A, M)
            res = max(res, worst)
            GH = Gam.conj().T
            lam = lu_solve(lu, hg - (GH @ dfix).real - (GH @ x).real)
            x = x + Zg @ lam
        return self._finish(targets, x + dfix), (it, res, res <= RTOL, maxiter if it >= maxiter else None)


def prepare(problem, constraints, layout=None) -> IterativePrepared:
    """Reduced systems and smoothers for `constraints`' structure on `problem`.
    (layout: `prepared.layout_for(problem, constraints)` if already made.)"""
    return IterativePrepared(problem, constraints, layout or layout_for(problem, constraints))


def local_responses(L: sp.spmatrix, adjacency: sp.spmatrix, K: np.ndarray, hops: int) -> sp.csc_matrix:
    """Phi (V, m): column j is energy-minimal (for L) on the vertices within `hops`
    graph hops of K[j], equals 1 at K[j] and 0 at every other constrained vertex
    and beyond.  All patches are one block-diagonal sparse solve.

    adjacency : (V, V) graph adjacency with its diagonal set (hop matrix)."""
    V, m = L.shape[0], len(K)
    X = sp.csr_matrix((np.ones(m, np.int8), (K, np.arange(m))), shape=(V, m))
    for _ in range(hops):
        X = (adjacency @ X).tocsr()
        X.data[:] = 1
    X = X.tocsc()
    isK = np.zeros(V, bool)
    isK[K] = True
    rows = X.indices
    blk = np.repeat(np.arange(m), np.diff(X.indptr))
    keep = ~isK[rows]
    I, blk = rows[keep], blk[keep]
    n = len(I)
    if n == 0:
        return sp.csc_matrix((np.ones(m), (K, np.arange(m))), shape=(V, m), dtype=complex)
    # the patch blocks of L: entry (I[i], col) kept where col is in the same patch
    keys = blk.astype(np.int64) * V + I
    order = np.argsort(keys)
    sk = keys[order]
    Lr = L[I].tocoo()
    ck = blk[Lr.row].astype(np.int64) * V + Lr.col
    loc = np.minimum(np.searchsorted(sk, ck), n - 1)
    hit = sk[loc] == ck
    M = sp.csc_matrix((Lr.data[hit], (Lr.row[hit], order[loc[hit]])), shape=(n, n))
    b = -np.asarray(L[I, K[blk]]).ravel().astype(complex)
    x = subspace._factor(M).solve(b)
    return sp.csc_matrix((np.r_[x, np.ones(m)], (np.r_[I, K], np.r_[blk, np.arange(m)])),
                         shape=(V, m))
