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

    def _step(self, s, b, targets, preview, x0, progress=None):
        g = self.problem.graph
        fac, LFK, Z, GFH, GKH, lu, sA = self.steps[s]
        F, K = self.F, self.K
        tau = targets.prior_translation(g, self.spring)
        dK = targets.dK
        # held vertices (solver.edit.reach shares this step) have d = 0: they add
        # nothing to b_F - L_FK d_K (Eq. 4 in step 1, Eq. 9 with Eq. 10's targets in step 2)
        rhs = b[F] - LFK @ dK + sA * self.spring[F] * tau[F]
        x = fac.solve(rhs) if len(F) else np.zeros(0, complex)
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
