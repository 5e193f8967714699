"""Elimination strategy: many point constraints (a pinned plane, a dragged
selection), up to DIRECT_LIMIT vertices.

The point-constrained vertices K are eliminated (fixed degrees of freedom,
exactly equivalent to Lagrange multipliers on them) and the free block F is
factored once per constraint structure, instead of one back-substitution per
constrained vertex as the direct strategy does.  Per step, with the general
rows Gamma (layout.py) by Lagrange multipliers:

    M = L_FF + sA S_F                  (springs only on pieces held at < 2 points)
    x0 = M^-1 (b_F - L_FK dK + sA S_F tau_F)
    (Gamma_F^H M^-1 Gamma_F) lambda = h - Re(Gamma_K^H dK) - Re(Gamma_F^H x0)
    d_F = x0 + M^-1 Gamma_F lambda,  d_K = dK

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> from solver.edit import Constraints, Problem
>>> g = MotionGraph(two_rows()); p = Problem(g)
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(9, "drag", g.pos[9] + 1)
>>> prep = prepare(p, c)
>>> sol = prep.solve(prep.targets(c))
>>> round(float(abs(sol.d[9] - 1)), 12), prep.mode
(0.0, 'eliminate')
"""
from __future__ import annotations

import threading
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lu_factor, lu_solve

from ..linsolve import Factored
from .diagnose import raise_conflict, unit_cols
from .prepared import Prepared, layout_for
from .problem import spring_scale


class _Step(NamedTuple):
    """One step's factors: M = L_FF + sA S_F factored, L_FK, Z = M^-1 Gamma_F,
    Gamma_F^H, Gamma_K^H, the Schur complement's LU (None without general rows), sA."""
    fac: Factored
    LFK: object
    Z: np.ndarray
    GFH: np.ndarray
    GKH: np.ndarray
    lu: object
    sA: float


#: a drag move's step 1 without a back-substitution (`_Responses`) while at most
#: this many point targets differ from the last full solve's
RESPONSE_MAX_MOVED = 16


class _Responses:
    """Step 1 of a drag, answered by superposition.  Step 1's free block solves
    M x = b_F - L_FK d_K + sA S_F tau_F (Eq. 4 with K eliminated), linear in the
    point targets d_K: from the last full solve (the anchor: d_K^0, tau^0 and its
    x^0) a move that changes only the targets J gives

        x = x^0 - Y_J (d_K - d_K^0)_J,     Y_j = M^-1 L_FK e_j,

    the columns Y_j made once per target (a dragged vertex, its selection) and
    kept.  Step 2 (Eq. 9) is solved as before: its right-hand side is not linear
    in the targets (the Eq. 8 fits).  A move that changes tau (a piece held by
    springs) or more than RESPONSE_MAX_MOVED targets is solved in full and
    becomes the anchor.  The solves may come from several threads: the anchor is
    one tuple replaced whole, the columns a dict, both under a lock."""

    def __init__(self):
        self.lock = threading.Lock()
        self.anchor = None              # (dK, rhs0, x) of the last full step-1 solve
        self.cols = {}                  # K index -> Y_j

    def moved(self, dK, rhs0):
        """The anchor and the targets J that differ from it, or None (solve in full):
        rhs0 = b_F + sA S_F tau_F must be the anchor's (tau, and Eq. 4's b)."""
        a = self.anchor
        if a is None or not np.array_equal(a[1], rhs0):
            return None
        J = np.nonzero(dK != a[0])[0]
        return (a, J) if len(J) <= RESPONSE_MAX_MOVED else None


class EliminatedPrepared(Prepared):
    """The free block factored for one constraint structure.

    F, K : free and point-constrained vertices of the solved pieces; steps :
    {step: _Step}; spring : (V,) bool.
    """
    mode = "eliminate"

    def __init__(self, problem, constraints, layout):
        super().__init__(problem, constraints, layout)
        g = problem.graph
        lay = layout
        a, b = problem.anchors
        in_solve = lay.solve[g.component]
        is_fixed = np.zeros(g.V, bool)
        is_fixed[lay.fixed_v] = True
        F = np.nonzero(in_solve & ~is_fixed)[0]
        K = lay.K
        spring = np.zeros(g.V, bool)
        for p in np.nonzero(lay.solve & (lay.nfixed < 2))[0]:
            spring[[a[p], b[p]]] = True
        spring &= ~is_fixed
        self.spring, self.F, self.K = spring, F, K
        cols = lay.general_cols
        Gc = unit_cols(cols, g.V)
        GF, GK = Gc[F], Gc[K]
        steps = {}
        for s, L in problem.steps():
            sA = spring_scale(L)
            LF = L[F]
            M = LF[:, F] + sp.diags(sA * spring[F])
            fac = Factored(M, perm=steps[1].fac.perm if s == 2 else None)
            Z = fac.solve(GF) if len(cols) else np.zeros((len(F), 0), complex)
            lu = None
            if len(cols):
                Km = (GF.conj().T @ Z).real
                try:
                    lu = lu_factor((Km + Km.T) / 2, check_finite=True)
                except (np.linalg.LinAlgError, ValueError):
                    raise_conflict(Gc, lay.general_labels)
            steps[s] = _Step(fac, LF[:, K].tocsr(), Z, GF.conj().T.copy(), GK.conj().T.copy(), lu, sA)
        self.steps = steps
        self._responses = _Responses()

    def _free_step1(self, rhs0, LFK, fac, dK):
        """Step 1's free block x (before the general rows' correction): by the
        kept responses when the move allows (_Responses), else in full (the new
        anchor).  rhs0 = b_F + sA S_F tau_F."""
        R = self._responses
        got = R.moved(dK, rhs0)
        if got is None:
            x = fac.solve(rhs0 - LFK @ dK)
            with R.lock:
                R.anchor = (dK.copy(), rhs0, x)
            return x
        (dK0, _, x0), J = got
        if not len(J):
            return x0
        new = [int(j) for j in J if int(j) not in R.cols]
        if new:
            Y = fac.solve(np.ascontiguousarray(LFK[:, new].toarray(), dtype=complex))
            with R.lock:
                for k, j in enumerate(new):
                    R.cols[j] = Y[:, k]
        Y = np.stack([R.cols[int(j)] for j in J], axis=1)
        return x0 - Y @ (dK[J] - dK0[J])

    def _step(self, s, b, targets, preview, x0, progress=None):
        g = self.problem.graph
        fac, LFK, Z, GFH, GKH, lu, sA = self.steps[s]
        F, K = self.F, self.K
        tau = targets.prior_translation(g, self.spring)
        dK = targets.dK
        # held vertices (solver.edit.reach shares this step) have d = 0: they add
        # nothing to b_F - L_FK d_K (Eq. 4 in step 1, Eq. 9 with Eq. 10's targets in step 2)
        if not len(F):
            x = np.zeros(0, complex)
        elif s == 1 and targets.move:
            # a drag move (Targets.move: the editor's preview request, which a direct
            # strategy answers exactly): the kept responses answer it, equal to the
            # full solve to rounding; a solve that is kept -- release, undo, replay --
            # is the full one, so it is the same bits however the drag went
            x = self._free_step1(b[F] + sA * self.spring[F] * tau[F], LFK, fac, np.asarray(dK, complex))
        else:
            x = fac.solve(b[F] - LFK @ dK + sA * self.spring[F] * tau[F])
        if lu is not None:
            r = targets.h_general - (GKH @ dK).real - (GFH @ x).real
            x = x + Z @ lu_solve(lu, r)
        d = np.zeros(g.V, complex)
        d[F] = x
        d[K] = dK
        return targets.finish(g, self.layout, d), None


def prepare(problem, constraints, layout=None) -> EliminatedPrepared:
    """Eliminate `constraints`' point vertices and factor the free block.
    (layout: `prepared.layout_for(problem, constraints)` if already made.)"""
    return EliminatedPrepared(problem, constraints, layout or layout_for(problem, constraints))
