"""The solve half of the precompute/solve split, shared by the three strategies.

A strategy's `prepare(problem, constraints)` factors what depends on *which*
vertices and rows are constrained and returns a `Prepared`; `Prepared.solve`
then takes the *values* (targets and right-hand sides, a `Targets`) and runs
both steps of §4 without refactoring:

    step 1 (§4.1):  min E1 (Eq. 4) under the constraints            -> d1
    fits   (§4.2):  r = rigid fit of each original triangle to z + d1 (Eq. 8)
    step 2 (§4.2):  min E2 (Eq. 9) with E_SC's targets r (u - v) (Eq. 10) -> d

A Prepared is never changed by a solve (a lazily built part is built once,
under a lock), so one may be solved from several threads at once.

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> from solver.edit import Constraints, Problem, elimination
>>> g = MotionGraph(two_rows())
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(9, "drag", g.pos[9] + 1)
>>> prep = elimination.prepare(Problem(g), c)
>>> sol = prep.solve(prep.targets(c))              # both steps
>>> sol.d1.shape, sol.rotations is not None, round(float(abs(sol.d[9] - 1)), 12)
((20,), True, 0.0)
>>> moved = c.with_point(9, "drag", g.pos[9] + 2)  # a drag move: same structure, no refactoring
>>> round(float(abs(prep.solve(prep.targets(moved)).d[9] - 2)), 12)
0.0
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import StvizError
from .diagnose import check_independent
from .layout import Layout, Targets


@dataclass(frozen=True)
class Solution:
    """Both steps' displacements for one constraint set and its targets.

    d1 : (V,) complex, step 1's result G' - G (Eq. 4); d : (V,) complex, the
    final displacement (Eq. 9; d1 without scale compensation); rotations :
    the Eq. 8 fits (None without step 2); info : step1_s (s) and, for an exact
    iterative solve, iterations (per step) and residual (relative).
    """
    d1: np.ndarray
    d: np.ndarray
    rotations: object = None
    info: dict = field(default_factory=dict)


class Progress:
    """One exact solve's progress callback and its running iteration count (per
    solve, so a Prepared stays unchanged by its solves)."""

    def __init__(self, callback):
        self.callback, self.count = callback, 0


def layout_for(problem, constraints) -> Layout:
    """The constraint rows on the problem's graph, checked: every row has a
    non-zero coefficient and the rows are independent (diagnose.py)."""
    layout = Layout(problem.graph, constraints)
    for j, (vv, cc) in enumerate(layout.cols):
        if not np.any(cc):
            raise StvizError(f"{layout.labels[j]} has no non-zero coefficient")
    targets = Targets(problem.graph, layout, constraints)
    z = problem.graph.pos
    extent = float(np.hypot(np.ptp(z.real), np.ptp(z.imag))) if len(z) else None
    check_independent(layout.cols, layout.labels, layout.n_points, targets.h, extent)
    return layout


class Prepared:
    """One constraint structure, factored.  Subclasses give `mode` and `_step`."""
    mode = "?"

    def __init__(self, problem, constraints, layout):
        self.problem, self.layout, self.key = problem, layout, constraints.key
        self._lock = threading.Lock()

    def targets(self, constraints) -> Targets:
        """The values of `constraints` (which must have this structure)."""
        if constraints.key != self.key:
            raise StvizError("these constraints are not the ones prepared (their structure differs)")
        return Targets(self.problem.graph, self.layout, constraints)

    def solve(self, targets: Targets, preview: bool = False, warm=None, callback=None) -> Solution:
        """Both steps for `targets`.  preview and warm ((d1, d) to start from) are
        for the iterative strategy; the direct ones are exact and ignore them.

        callback(iteration, relative_residual) -> bool (True: stop, raising
        solver.errors.Cancelled) follows an exact solve: an iterative step calls
        it after every PCG iteration, numbered on from step 1's count through
        step 2 (one count for the whole solve); a direct solve calls it once at
        the end, (0, 0.0).  A preview does not call it.
        info: step1_s; for an exact solve converged (bool), and for an
        iterative one iterations (per step), residual (the largest relative
        residual reached) and maxiter (the cap that stopped it, if any)."""
        p = self.problem
        t = time.perf_counter()
        x0 = (None, None) if warm is None or preview else warm
        cb = None if preview else callback
        progress = Progress(cb) if cb is not None else None      # this solve's own count
        d1, it1 = self._step(1, p.rhs(1), targets, preview, x0[0], progress)
        info = {"step1_s": time.perf_counter() - t}
        r = None
        if p.scale_compensation:
            r = p.fit.rotations(d1, displacement=True)             # Eq. 8 on G'
            b2 = p.fit.rhs_of(r)                                    # Eq. 10: (r - 1)(u - v)
            if p.b_extra[2] is not None:
                b2 = b2 + p.b_extra[2]
            d, it2 = self._step(2, b2, targets, preview, x0[1], progress)
        else:
            d, it2 = d1, None
        if not np.all(np.isfinite(d)):
            raise StvizError("the constraints give no finite solution: "
                             + "; ".join(sorted(set(self.layout.labels))[:3] or ["(none)"]))
        its = [x for x in (it1, it2) if x is not None]
        if its:
            info["iterations"] = [x[0] for x in its]
            info["residual"] = max(x[1] for x in its)
            info["converged"] = all(x[2] for x in its)
            caps = [x[3] for x in its if x[3] is not None]
            if caps:
                info["maxiter"] = max(caps)
        elif not preview:
            info["converged"] = True
            if cb is not None and cb(0, 0.0):
                from ..errors import Cancelled
                raise Cancelled("the exact solve was cancelled")
        return Solution(d1, d, r, info)

    def _step(self, s, b, targets, preview, x0, progress=None):
        """(d (V,) complex, (iterations, residual, converged, the cap if it stopped
        the run else None) or None) of step s with rhs b; progress: a Progress
        or None."""
        raise NotImplementedError
