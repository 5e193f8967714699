"""Direct strategy: the KKT system of §4 by the Schur complement of a factor made
once per graph (few point constraints; up to DIRECT_LIMIT vertices).

Each step's matrix L (L1 of Eq. 4, L2 of Eq. 9) is factored once per graph,
made non-singular by springs of stiffness sA on two far-apart anchor
vertices of every piece (problem.Problem.base):  L_A = L + sA S.  For a
constraint set with rows Gamma (layout.py) the multipliers solve

    (Gamma^H L_A^-1 Gamma) lambda = h - Re(Gamma^H L_A^-1 b)       (KKT, Schur)
    d = L_A^-1 (b + Gamma lambda)

For a piece held at two or more points the springs are cancelled exactly by
extra multiplier columns on the anchors (their Schur block minus 1/sA), so the
result is the exact constrained minimum; a piece held at fewer keeps its
springs and stays at its nearest rigid placement (the gauge).  Per constraint
structure this costs one back-substitution per distinct constrained direction;
a drag move is then two small dense solves per step.

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> from solver.edit import Constraints, Problem
>>> g = MotionGraph(two_rows()); p = Problem(g)
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(9, "drag", g.pos[9] + 1)
>>> prep = prepare(p, c)
>>> sol = prep.solve(prep.targets(c))
>>> round(float(abs(sol.d[9] - 1)), 12), prep.mode
(0.0, 'schur')
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from .diagnose import raise_conflict, unit_cols
from .pieces import PiecewisePrepared
from .prepared import Prepared, layout_for


# Graphs of more than KEEP_COLUMNS_ABOVE vertices (beyond the editor's direct
# limit: long, narrow graphs solved directly, issue 17) are solved piece by
# piece (pieces.py: per-piece factors, each vertex's column kept on its piece,
# a cluster whose rows and values did not change not solved again).  Smaller
# graphs factor the whole graph, as they always did: bit for bit the same answers.
KEEP_COLUMNS_ABOVE = 40000


def solve_cols(fac, cols, Gam):
    """L_A^-1 Gamma, one solve per distinct complex direction (the x and y rows of
    a point share one: the y column is 1j times the x column)."""
    Z = np.zeros_like(Gam)
    first = {}
    todo = []
    for j, (vv, cc) in enumerate(cols):
        if len(vv) == 1:
            k = int(vv[0])
            if k in first:
                continue
            first[k] = j
        todo.append(j)
    if todo:
        unit = Gam[:, todo] / np.array([cols[j][1][0] if len(cols[j][0]) == 1 else 1 for j in todo])
        X = fac.solve(unit)
        for n, j in enumerate(todo):
            vv, cc = cols[j]
            Z[:, j] = X[:, n] * (cc[0] if len(vv) == 1 else 1)
    for j, (vv, cc) in enumerate(cols):
        if len(vv) == 1 and first.get(int(vv[0])) != j:
            src = first[int(vv[0])]
            Z[:, j] = Z[:, src] * (cc[0] / cols[src][1][0])
    return Z


class _Step(NamedTuple):
    Z: np.ndarray
    GamH: np.ndarray
    lu: object


class DirectPrepared(Prepared):
    """Schur complements of one constraint structure on the per-graph factors.

    steps : {step: _Step (Z = L_A^-1 Gamma (V, r), Gamma^H (r, V), LU of the
    Schur complement or None)}; spring : (V,) bool, anchors whose springs stay.
    """
    mode = "schur"

    def __init__(self, problem, constraints, layout):
        super().__init__(problem, constraints, layout)
        g = problem.graph
        a, b = problem.anchors
        lay = layout
        pieces = np.nonzero(lay.solve)[0]
        use = pieces[lay.nfixed[pieces] >= 2]
        anc = []
        for p in use:
            for v in sorted({int(a[p]), int(b[p])}):
                anc += [(np.array([v]), np.array([1.0 + 0j])), (np.array([v]), np.array([1j]))]
        cols = lay.cols
        m = len(cols)
        Gc = unit_cols(cols, g.V)
        Gam = np.hstack([Gc, unit_cols(anc, g.V)]) if anc else Gc
        steps = {}
        for s, (fac, sA) in problem.base().items():
            Z = solve_cols(fac, cols + anc, Gam)                       # L_A^-1 Gamma
            K = (Gam.conj().T @ Z).real
            K = (K + K.T) / 2
            K[m:, m:] -= np.eye(len(anc)) / sA                         # cancel the springs
            try:
                lu = lu_factor(K, check_finite=True) if len(K) else None
            except (np.linalg.LinAlgError, ValueError):
                raise_conflict(Gc, lay.labels, lay.n_points)
            steps[s] = _Step(Z, Gam.conj().T.copy(), lu)
        self.steps = steps
        spring = np.zeros(g.V, bool)
        used = set(use.tolist())
        for p in pieces:
            if p not in used:
                spring[[a[p], b[p]]] = True
        self.spring = spring

    def _step(self, s, b, targets, preview, x0, progress=None):
        g = self.problem.graph
        Z, GamH, lu = self.steps[s]
        fac, sA = self.problem.base()[s]
        if self.spring.any():
            tau = targets.prior_translation(g, self.spring)
            rhs = b + sA * self.spring * tau
        else:
            rhs = b
        x = fac.solve(rhs) if np.any(rhs) else np.zeros(g.V, complex)
        hv = targets.h
        r = -(GamH @ x).real
        r[:len(hv)] += hv
        d = x + Z @ lu_solve(lu, r) if len(r) else x
        keep = self.layout.solve[g.component]
        d[~keep] = 0
        for v, t in targets.fixed.items():        # point constraints hold exactly
            if keep[v]:
                d[v] = t - g.pos[v]
        return targets.finish(g, self.layout, d), None


def prepare(problem, constraints, layout=None) -> Prepared:
    """Factor `constraints`' structure on `problem` (Schur complements; beyond
    KEEP_COLUMNS_ABOVE vertices piece by piece, pieces.py).
    (layout: `prepared.layout_for(problem, constraints)` if already made.)"""
    layout = layout or layout_for(problem, constraints)
    if problem.V > KEEP_COLUMNS_ABOVE:
        return PiecewisePrepared(problem, constraints, layout)
    return DirectPrepared(problem, constraints, layout)
