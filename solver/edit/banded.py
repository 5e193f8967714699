"""Banded strategy: graphs beyond DIRECT_LIMIT whose factor is nevertheless
small, because they are long in time and narrow in space - real crowds where
people come and go (issue 17).

A space-time graph orders into a band along time: eliminating plane after
plane, the front holds about two planes' vertices, so a factor of L_FF has
about sum_t n_t (n_t + n_t+1) nonzeros (n_t: vertices of plane t; METIS nested
dissection does as well or better).  On the real-structured crowds (planes of
21 vertices on average) that is ~25 per vertex: 92k vertices factor in a few
seconds, while 1000 x 100 with 1000 people per plane would need 2e8.  Where
`estimated_fill` is within FILL_LIMIT the editor picks this strategy:

* the preview while dragging is the iterative strategy's subspace solve
  (iterative.py, subspace.py: space-time B-splines; PREVIEW = "trajectory"
  selects the measured alternative that follows each trajectory's life,
  subspace.TrajectorySubspace plus each individual's own similarity modes);
* the exact answer is the elimination strategy's (elimination.py: the free
  block L_FF factored with METIS nested dissection, both steps), built on the
  first exact solve of a constraint structure and kept for later ones; so
  it is exact (a direct solve), never an unconverged PCG.

Measured against the two-grid PCG of iterative.py: docs/design.md.

>>> from solver import MotionGraph
>>> from solver.dev.synth import marching_group
>>> from solver.edit import Constraints, Problem
>>> g = MotionGraph(marching_group(4, 61, seed=1)); p = Problem(g)
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(9, "drag", g.pos[9] + 1)
>>> prep = prepare(p, c)
>>> sol = prep.solve(prep.targets(c))
>>> round(float(abs(sol.d[9] - 1)), 12), prep.mode, sol.info["converged"]
(0.0, 'banded', True)
"""
from __future__ import annotations

import numpy as np

from scipy.linalg import lu_solve

from . import elimination
from .iterative import RTOL, IterativePrepared
from .prepared import layout_for

# Estimated factor nonzeros (one triangle, per step) up to which the banded
# strategy is used beyond DIRECT_LIMIT: LU of both steps ~ 4 x 16 bytes each.
FILL_LIMIT = 20e6
# The preview's subspace: "bspline" (subspace.Subspace, as the iterative
# strategy) or "trajectory" (per-trajectory splines + similarity modes) on
# graphs whose mean plane holds at most TRAJECTORY_PLANES vertices.  Measured
# on real-structured x11 (66k vertices; docs/design.md): both ~1.4 % RMS off
# the exact answer, but the trajectory basis's reduced matrix (20k columns,
# 53 nonzeros a row) took 45x longer to prepare, so the B-splines are used.
PREVIEW = "bspline"
TRAJECTORY_PLANES = 64.0
# Graph hops of the constrained vertices' local responses in the preview
# (subspace.PATCH_HOPS is 2): small planes make the patches small, and the
# B-splines, one node set per plane on sparse planes, are coarse there.
PATCH_HOPS = 2


def plane_sizes(graph) -> np.ndarray:
    return np.bincount(graph.vsample, minlength=graph.T)


def estimated_fill(graph) -> float:
    """Nonzeros of one triangular factor of L in a time-band order:
    sum_t n_t (n_t + n_t+1)."""
    n = plane_sizes(graph).astype(float)
    return float(np.sum(n * (n + np.r_[n[1:], 0.0])))


def wants_trajectories(graph) -> bool:
    """The preview's subspace follows trajectories: small planes (mean of the
    occupied planes at most TRAJECTORY_PLANES vertices)."""
    if PREVIEW != "trajectory":
        return False
    n = plane_sizes(graph)
    n = n[n > 0]
    return bool(len(n)) and float(n.mean()) <= TRAJECTORY_PLANES


class BandedPrepared(IterativePrepared):
    """The iterative strategy's preview, and the elimination strategy's exact solve."""
    mode = "banded"

    def __init__(self, problem, constraints, layout):
        self._constraints = constraints        # an immutable value
        self._elim = None
        super().__init__(problem, constraints, layout)

    def _subspace(self, problem):
        return problem.subspace("trajectory" if wants_trajectories(problem.graph) else "bspline")

    def _patch_hops(self):
        return PATCH_HOPS

    def _prepare_step(self, L, sw, sub, Ac, Phi, use, base=None):
        return self._reduced_step(L, sw, sub, Ac, Phi, use, base)       # no PCG smoother

    def exact(self):
        """The elimination strategy's Prepared of this structure (factored once)."""
        with self._lock:
            if self._elim is None:
                self._elim = elimination.prepare(self.problem, self._constraints, self.layout)
            return self._elim

    def _step(self, s, b, targets, preview, x0, progress=None):
        if preview:
            return super()._step(s, b, targets, True, x0, progress)
        el = self.exact()
        g = self.problem.graph
        fac, LFK, Z, GFH, GKH, lu, sA = el.steps[s]
        F = el.F
        tau = targets.prior_translation(g, el.spring)
        dK = targets.dK
        rhs = b[F] - LFK @ dK + sA * el.spring[F] * tau[F]
        x = fac.solve(rhs)
        nr = np.linalg.norm(rhs)
        res = float(np.linalg.norm(rhs - fac.M @ x) / nr) if nr > 0 else 0.0
        if lu is not None:
            r = targets.h_general - (GKH @ dK).real - (GFH @ x).real
            x = x + Z @ lu_solve(lu, r)
        d = np.zeros(g.V, complex)
        d[F] = x
        d[el.K] = dK
        # a direct solve: no iterations; its relative residual, reported as PCG's is
        return targets.finish(g, self.layout, d), (0, res, res <= RTOL, None)


def prepare(problem, constraints, layout=None) -> BandedPrepared:
    """The subspace preview of `constraints`' structure (the exact factor comes on
    the first exact solve).  (layout: `prepared.layout_for(problem, constraints)`.)"""
    return BandedPrepared(problem, constraints, layout or layout_for(problem, constraints))
