"""§4's editing core as values and prepared solves (the precompute/solve split).

    constraints.py   Constraints: an immutable set, keyed once, by vertex
    problem.py       Problem: the energies of Eq. 4 and 9, once per graph
    layout.py        the constraint rows of a set (Layout) and their values (Targets)
    direct.py        prepare(problem, constraints): Schur complement on a per-graph factor
    pieces.py        the same piece by piece, beyond direct.KEEP_COLUMNS_ABOVE vertices
    gesture.py       the drag preview of a large cluster (no back-substitution per move)
    elimination.py   prepare(...): many point constraints eliminated, free block factored
    iterative.py     prepare(...): beyond DIRECT_LIMIT, subspace preview and two-level PCG
    prepared.py      Prepared.solve(targets): both steps; Solution
    diagnose.py      naming redundant and conflicting constraints
    results.py       SolveStats, ExactSolution

`solver.editor.Editor` is the stateful facade a session drives.

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> from solver.edit import Constraints, Problem, direct
>>> g = MotionGraph(two_rows())
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(9, "drag", g.pos[9] + 1j)
>>> prep = direct.prepare(Problem(g), c)            # precompute: once per structure
>>> d = prep.solve(prep.targets(c)).d               # solve: per move
>>> round(float(abs(d[9] - 1j)), 12)
0.0
"""
from .constraints import Constraints, LinearConstraint
from .layout import Layout, Targets
from .prepared import Prepared, Solution
from .problem import Problem
from .results import ExactSolution, SolveStats
from . import diagnose, direct, elimination, iterative

__all__ = ["Constraints", "ExactSolution", "Layout", "LinearConstraint", "Prepared", "Problem",
           "Solution", "SolveStats", "Targets", "diagnose", "direct", "elimination", "iterative"]
