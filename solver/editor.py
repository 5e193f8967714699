"""Paper §4: two-step editing of a group motion graph under constraints.

`Editor` is the stateful facade over solver/edit/: it holds the current
`Constraints` (an immutable value, replaced on each edit), the graph's
`Problem` (the energies, once per graph) and the `Prepared` solve of the
current constraint structure, chosen by size:

* up to DIRECT_LIMIT vertices and at most ELIMINATE_ABOVE point constraints:
  direct.py (Schur complement of a per-graph factor);
* up to DIRECT_LIMIT with more point constraints: elimination.py;
* beyond DIRECT_LIMIT, where a direct factor is still small (graphs long in
  time and narrow in space, like real crowds): the direct strategies, piece
  by piece (edit/pieces.py; a drag on a piece of more than
  pieces.PREVIEW_ABOVE vertices previews, edit/gesture.py), or with
  BANDED = "banded" banded.py (subspace preview, exact answer by a direct
  factorization);
* beyond DIRECT_LIMIT otherwise: iterative.py (subspace preview, two-level PCG).

A drag move changes targets only, so it re-solves both steps without
refactoring.  The Editor keeps no undo history (the session has its own).

Background exact solve: `exact_solution()` may run in a worker thread while
the main thread pins, drags, releases and previews.  It reads the current
constraints once (a value no edit changes), solves them on their own
Prepared, and writes nothing the main thread reads; `adopt()` shows the result
only if the constraints are still the same.  Measured design notes:
docs/design.md.
"""
from __future__ import annotations

import copy
import threading
import time

import numpy as np

from .errors import StvizError
from .graph import MotionGraph
from .validate import check_number, check_point
from ._threads import single_threaded_blas
from .edit import constraints as C
from .edit import banded, direct, elimination, iterative
from .edit import reach as R
from .edit.constraints import Constraints, LinearConstraint
from .edit.iterative import RTOL
from .edit.prepared import layout_for
from .edit.problem import Problem
from .edit.results import ExactJob, ExactSolution, SolveStats

# Above this many vertices the sparse factor would not fit a workstation: the
# editor solves in the space-time subspace and by two-level PCG (docs/design.md).
DIRECT_LIMIT = 40000
# With more point constraints than this, eliminating them and refactoring the
# free block is cheaper than one back-substitution per constrained vertex.
ELIMINATE_ABOVE = 24
# Beyond DIRECT_LIMIT, a graph of more than BANDED_ABOVE vertices whose direct
# factor is small (long in time, narrow in space: banded.estimated_fill within
# banded.FILL_LIMIT) gets the banded strategy: subspace preview, exact answer by
# a direct factorization.  (Below BANDED_ABOVE a lowered DIRECT_LIMIT still
# forces the two-level PCG, which tests rely on.)
BANDED_ABOVE = 20000
# What such a banded graph gets: "direct" (the direct strategies, elimination or
# Schur as below DIRECT_LIMIT: every move exact, measured on real_structured(17),
# 101k vertices, against "banded" in one hour on the loaded 2-core machine: new
# 41-point set 4.2 s against 1.7 s, drag move 0.18-0.25 s exact against 0.52 s
# preview 11 % RMS off, exact after release 0 s against 37 s, peak 1.8 GB against
# 2.3 GB) or "banded" (banded.py: the subspace preview, exact by elimination).
BANDED = "direct"
# On such a graph the Schur strategy (direct.py, which keeps each constrained
# vertex's column across constraint sets) up to this many point constraints,
# elimination beyond.
NARROW_SCHUR_MAX = 400

__all__ = ["DIRECT_LIMIT", "ELIMINATE_ABOVE", "RTOL", "Editor", "ExactJob", "ExactSolution",
           "LinearConstraint", "SolveStats", "strategy_for", "strategy_of"]


def _state(info: dict) -> str:
    """'exact', or 'unconverged' for an exact solve that stopped above its tolerance."""
    return "exact" if info.get("converged", True) else "unconverged"


def unconverged_message(stats) -> str:
    """One line for an unconverged exact solve (`stats.state == 'unconverged'`)."""
    cap = f" at the iteration cap of {stats.maxiter} per step" if stats.maxiter else ""
    return (f"the exact solve did not converge: it stopped{cap} at a relative residual of "
            f"{stats.residual:.3g} (required {RTOL:g}); no result was written")


def strategy_for(n_vertices: int, n_points: int, fill: float | None = None):
    """The strategy module for a graph of `n_vertices` with `n_points` point
    constraints on solved pieces; fill: `banded.estimated_fill` of the graph, if
    known (reads DIRECT_LIMIT, ELIMINATE_ABOVE, BANDED_ABOVE and
    banded.FILL_LIMIT now)."""
    if n_vertices > DIRECT_LIMIT:
        narrow = fill is not None and n_vertices > BANDED_ABOVE and fill <= banded.FILL_LIMIT
        if not narrow:
            return iterative
        if BANDED == "banded":
            return banded
        return elimination if n_points > NARROW_SCHUR_MAX else direct
    return elimination if n_points > ELIMINATE_ABOVE else direct


def strategy_of(problem, n_points: int):
    """strategy_for the graph of `problem` (its banded fill estimated when it
    is beyond DIRECT_LIMIT): the one choice the editor and the window's worker
    share."""
    fill = banded.estimated_fill(problem.graph) if problem.V > DIRECT_LIMIT else None
    return strategy_for(problem.V, n_points, fill)


def prepare_structure(problem, cons):
    """The Prepared solve of `cons`' structure on `problem`: the reach's when a
    reach holds vertices (issue 20: held outside it), else the strategy's for
    its number of point constraints.  The editor's, and its workers' (the
    background exact solve, the drag prepared ahead: stviz.app.background)."""
    layout = layout_for(problem, cons)
    prep = R.prepare(problem, cons) if cons.reach is not None else None
    if prep is None:
        prep = strategy_of(problem, len(layout.K)).prepare(problem, cons, layout)
    return prep


class Editor:
    """Edit a MotionGraph with pins, drags and general linear constraints.

    >>> from solver import MotionGraph
    >>> from solver.dev.synth import two_rows
    >>> graph = MotionGraph(two_rows())
    >>> ed = Editor(graph, alpha=1.0, beta=1.0)
    >>> ed.pin(0, 0); ed.drag(0, graph.T - 1, (4.0, 2.0))
    >>> P = ed.solve()          # (T, N, 2), NaN where absent
    >>> P.shape, round(float(ed.constraint_residual()), 12), ed.stats.state
    ((4, 5, 2), 0.0, 'exact')

    alpha, beta   : weights of E_T and E_ST in step 1 (Eq. 4);
    alpha2, beta2 : alpha', beta' of step 2 (Eq. 9), default alpha, beta;
    scale_compensation : run step 2 (default True);
    temporal_c : optional (K,) complex local coordinates replacing those of the
        temporal features (§5's stitching blends them).
    Individuals are given by id (`agent` parameters), planes by index
    (`sample`); targets are (x, y) in metres.
    """

    def __init__(self, graph: MotionGraph, alpha: float = 1.0, beta: float = 1.0,
                 alpha2: float | None = None, beta2: float | None = None,
                 scale_compensation: bool = True, temporal_c=None):
        if not isinstance(graph, MotionGraph):
            raise StvizError(f"Editor needs a MotionGraph, got {type(graph).__name__}")
        alpha2 = alpha if alpha2 is None else alpha2
        beta2 = beta if beta2 is None else beta2
        for name, val in (("alpha", alpha), ("beta", beta), ("alpha2", alpha2), ("beta2", beta2)):
            check_number(val, name, lo=0)
        self.graph = graph
        self.alpha, self.beta, self.alpha2, self.beta2 = map(float, (alpha, beta, alpha2, beta2))
        self.scale_compensation = bool(scale_compensation)
        self.temporal_c = None if temporal_c is None else np.asarray(temporal_c, complex)
        self.constraints = Constraints()
        self.stats = SolveStats()
        self._problem = None
        self._problem_lock = threading.Lock()   # one Problem built, whichever thread asks first
        self._prepared = None          # the Prepared of the last structure solved
        self._ahead = None             # a Prepared made ahead (keep_ahead), for the next structure
        self._preview = None           # (structure key, d1, d, problem) of the last preview
        self._shown = None             # (problem, d1, d, rotations) of what positions hold

    # -- energies and preparation ------------------------------------------------------
    def problem(self) -> Problem:
        """The energies of the graph as it is now (rebuilt when its version changes;
        built once when two threads ask at once: the window's worker prepares them
        ahead, stviz.app.jobs)."""
        p = self._problem
        if p is not None and p.version == self.graph.version:
            return p
        with self._problem_lock:
            p = self._problem
            if p is None or p.version != self.graph.version:
                p = Problem(self.graph, self.alpha, self.beta, self.alpha2, self.beta2,
                            self.scale_compensation, self.temporal_c)
                self._problem = p
            return p

    def _build_energies(self):
        self.problem()

    def _subspace(self):
        return self.problem().subspace()

    L1 = property(lambda self: self.problem().L1)
    L2 = property(lambda self: self.problem().L2)
    l2 = property(lambda self: self.problem().l2)
    fit = property(lambda self: self.problem().fit)

    @property
    def _mode(self):
        prep = self._prepared
        return None if prep is None else prep.mode

    def prepared(self, problem, cons):
        """(the Prepared solve of `cons`' structure, whether it was prepared now)."""
        prep = self._prepared
        if prep is not None and prep.problem is problem and prep.key == cons.key:
            if self._ahead is not None and self._ahead.key == cons.key:
                self._ahead = None          # made ahead, but this one came first
            return prep, False
        ahead, self._ahead = self._ahead, None
        if ahead is not None and ahead.problem is problem and ahead.key == cons.key:
            self._prepared = ahead          # prepared ahead in a worker (keep_ahead)
            return ahead, True
        del ahead
        self._prepared = None               # let the old factors go before the new are made
        prep = self._prepared = prepare_structure(problem, cons)
        return prep, True

    def keep_ahead(self, prep) -> None:
        """Keep `prep` (a Prepared made ahead, in any thread, for a structure the
        constraints may take next: a drag about to start) for the next solve of
        that structure; the next solve of any structure lets it go."""
        self._ahead = prep

    def is_prepared(self) -> bool:
        """The current constraints' structure is prepared on the current graph (a
        solve of it costs no preparation)."""
        prep = self._prepared
        p = self._problem
        return prep is not None and p is not None and p.version == self.graph.version \
            and prep.problem is p and prep.key == self.constraints.key

    # -- constraints (each edit replaces the Constraints value) ---------------------------
    def _v(self, agent, sample):
        return self.graph.vertex(agent, sample)

    def pin(self, agent, sample, at=None, reach=None):
        """Hold individual `agent` at plane `sample` at `at` (default: its original
        position); reach: how far it moves the crowd (solver.edit.reach.Spec or a
        {seconds, metres} table; None: the default reach, `set_reach`)."""
        v = self._v(agent, sample)
        target = self.graph.pos[v] if at is None else check_point(at, f"pin target of individual {agent}")
        self.constraints = R.with_spec(self.constraints.with_point(v, "pin", target),
                                       self._spec(reach, agent), vertex=v)

    def drag(self, agent, sample, xy, reach=None):
        """Move individual `agent` at plane `sample` to `xy` (a drag of a held vertex
        changes only its target: the prepared solve is reused); reach as for pin."""
        v = self._v(agent, sample)
        target = check_point(xy, f"drag target of individual {agent}")
        self.constraints = R.with_spec(self.constraints.with_point(v, "drag", target),
                                       self._spec(reach, agent), vertex=v)

    @staticmethod
    def _spec(reach, agent):
        return None if reach is None else R.check_spec(reach, f"reach of individual {agent}")

    def set_reach(self, reach=None):
        """The default reach of every constraint without its own (issue 20): outside
        every constraint's reach the motion is held.  None: no default."""
        spec = None if reach is None else R.check_spec(reach, "reach")
        self.constraints = R.with_spec(self.constraints, spec, default=True)

    def release(self, agent, sample):
        """Remove the pin or drag on a vertex."""
        v = self._v(agent, sample)
        self.constraints = R.with_spec(self.constraints.without_point(v), None, vertex=v)

    def clear(self, history=None):
        """Remove every constraint (`history` is accepted for old callers and ignored:
        the Editor keeps no undo history)."""
        self.constraints = Constraints()

    def set_constraints(self, constraints: Constraints):
        """Replace the whole constraint set (a value made elsewhere, e.g. a session's)."""
        self.constraints = constraints

    @property
    def fixed(self) -> dict:
        """vertex -> target (complex) of every pin and drag (a copy)."""
        return self.constraints.targets()

    @property
    def kind(self) -> dict:
        """vertex -> 'pin' or 'drag' (a copy)."""
        return self.constraints.kinds()

    @property
    def general(self) -> list:
        return list(self.constraints.general)

    def pinned(self) -> list[int]:
        return [v for v, k in self.kind.items() if k == "pin"]

    def dragged(self) -> list[int]:
        return [v for v, k in self.kind.items() if k == "drag"]

    def constrained(self) -> set[int]:
        """Vertices held by a point constraint (pin or drag)."""
        return set(self.constraints.points)

    @property
    def n_constraints(self) -> int:
        """Point constraints plus general linear constraints."""
        return len(self.constraints)

    def _add(self, c: LinearConstraint, reach=None, agent=None):
        spec = self._spec(reach, agent)          # checked before anything changes
        cons = self.constraints.with_general(c)
        self.constraints = cons if spec is None else R.with_spec(cons, spec, general=c.key())

    def constrain_velocity(self, agent, sample, velocity, reach=None):
        """(v_{s+1} - v_s) / dt = velocity (m/s) at a plane (backward at the last)."""
        self._add(C.velocity(self.graph, agent, sample, velocity), reach, agent)

    def constrain_relative(self, agent, other, sample, offset=None, reach=None):
        """v_agent - v_other = offset at a plane (default: the original offset)."""
        self._add(C.relative(self.graph, agent, other, sample, offset), reach, agent)

    def constrain_line(self, agent, sample, point, direction, reach=None):
        """Keep a vertex on the line through `point` along `direction`."""
        self._add(C.line(self.graph, agent, sample, point, direction), reach, agent)

    def constrain_linear(self, terms, rhs, label="linear constraint", real=False):
        """sum of coeff * position over terms (individual id, plane index, coeff) = rhs (complex
        coefficients act on x + iy; real=True: only the real part)."""
        self._add(C.linear(self.graph, terms, rhs, label, real))

    def constraint_entries(self) -> list[dict]:
        """The constraints as plain dicts, by individual id (for saving)."""
        g = self.graph
        out = [{"op": k, "agent": g.ids[g.vagent[v]], "sample": int(g.vsample[v]), "at": [t.real, t.imag]}
               for v, (k, t) in self.constraints.points.items()]
        return out + [copy.deepcopy(c.edit) for c in self.constraints.general]

    # -- solving ------------------------------------------------------------------------
    def solve(self, preview: bool = False) -> np.ndarray:
        """Both steps; returns edited sampled positions shaped (T, N, 2), NaN where absent.

        preview=False: the exact two-step solve of §4 (direct up to DIRECT_LIMIT
        vertices; beyond, two-level PCG to a relative residual of RTOL).
        preview=True: beyond DIRECT_LIMIT the subspace preview (a small solve per
        move); on smaller graphs the exact solve, which is as fast.
        `stats.state` says which one `positions` holds ('unconverged': the
        iterative solve stopped above RTOL, `stats.residual` says where),
        `stats.mode` the strategy."""
        self.solve_in_place(preview)
        return self.graph.to_array(self.positions)

    def solve_in_place(self, preview: bool = False) -> None:
        """As solve(), without building the (T, N, 2) array (read `positions`): on a
        long real scene that array is frames x individuals, 330 MB filled per
        drag move at 92k vertices (issue 17)."""
        with single_threaded_blas():
            self._solve(preview)

    def _solve(self, preview):
        t0 = time.perf_counter()
        cons = self.constraints
        problem = self.problem()
        t1 = time.perf_counter()
        try:
            prep, fresh = self.prepared(problem, cons)
            t2 = time.perf_counter()
            move = bool(preview)          # a drag move: a direct strategy may answer it by
            preview = move and (prep.mode in ("iterative", "banded")   # superposition
                                or getattr(prep, "previews", False))   # (elimination._Responses)
            warm = None
            last = self._preview
            if not preview and self._same_structure(last, prep):
                warm = (last[1], last[2])
            targets = prep.targets(cons)
            targets.move = move
            sol = prep.solve(targets, preview=preview, warm=warm)
        except StvizError:
            self._prepared = None
            self._shown = None
            raise
        t3 = time.perf_counter()
        preview = sol.info.get("preview", preview)   # (a piecewise solve may be exact anyway)
        if preview:
            self._preview = (prep.key, sol.d1, sol.d, prep.problem)
        self._shown = (problem, sol.d1, sol.d, sol.rotations)
        info = sol.info
        self.stats = SolveStats(state="preview" if preview else _state(info), mode=prep.mode,
                                refactored=fresh, assemble_s=t1 - t0, factor_s=t2 - t1,
                                step1_s=info["step1_s"], step2_s=max(t3 - t2 - info["step1_s"], 0.0),
                                iterations=info.get("iterations"), residual=info.get("residual"),
                                converged=info.get("converged"), maxiter=info.get("maxiter"))

    @staticmethod
    def _same_structure(preview, prep) -> bool:
        """The preview (key, d1, d, problem) is of `prep`'s structure and graph."""
        return preview is not None and preview[0] == prep.key and preview[3] is prep.problem

    # -- the exact answer in the background ---------------------------------------------------
    def exact_job(self) -> ExactJob:
        """A snapshot of the exact solve of the constraints as they are now: their
        Prepared (prepared here if new), the Constraints value, its Targets and the
        preview to start from.  `run()` it in any thread: nothing an edit changes
        is read again."""
        cons = self.constraints
        problem = self.problem()
        with single_threaded_blas():
            prep, _ = self.prepared(problem, cons)
        last = self._preview
        warm = (last[1], last[2]) if self._same_structure(last, prep) else None
        return ExactJob(cons, prep, prep.targets(cons), warm)

    def exact_solution(self) -> ExactSolution:
        """`exact_job().run()`: the exact two-step solve of the constraints as they
        are at the call, without changing `positions` or `stats` (show it with
        `adopt`).  Safe in a worker thread while the main thread pins, drags,
        releases and previews: it reads `constraints` once (a value no edit
        changes) and solves on that set's own Prepared."""
        return self.exact_job().run()

    def adopt(self, sol: ExactSolution) -> bool:
        """Show `sol` if it answers the current constraints (same structure, targets
        and right-hand sides, same graph); False, and nothing changes, if not."""
        problem = sol.prepared.problem
        if problem.graph is not self.graph or problem.version != self.graph.version:
            return False
        if not sol.constraints.same(self.constraints):
            return False
        s = sol.solution
        self._shown = (problem, s.d1, s.d, s.rotations)
        if self._prepared is None or self._prepared.key != sol.prepared.key \
                or self._prepared.problem is not problem:
            self._prepared = sol.prepared     # prepared in the background: keep it for the next solve
        old = self.stats
        self.stats = SolveStats(state=_state(s.info), mode=sol.prepared.mode, refactored=old.refactored,
                                assemble_s=old.assemble_s, factor_s=old.factor_s,
                                step1_s=s.info["step1_s"], step2_s=old.step2_s,
                                iterations=s.info.get("iterations"), residual=s.info.get("residual"),
                                converged=s.info.get("converged"), maxiter=s.info.get("maxiter"))
        return True

    # -- results --------------------------------------------------------------------------
    @property
    def d(self) -> np.ndarray:
        """(V,) complex displacement of the last solve (zeros before any)."""
        sh = self._shown
        return np.zeros(self.graph.V, complex) if sh is None else sh[2]

    @property
    def d1(self) -> np.ndarray:
        sh = self._shown
        return np.zeros(self.graph.V, complex) if sh is None else sh[1]

    @property
    def positions(self) -> np.ndarray:
        """(V,) complex edited positions of the last solve."""
        return self.graph.pos + self.d

    def intermediate(self) -> np.ndarray:
        """Step 1's graph G' of the last solve, (T, N, 2)."""
        return self.graph.to_array(self.graph.pos + self.d1)

    def energy(self, z=None, step: int = 1) -> float:
        """E1 (Eq. 4) or E2 (Eq. 9) of positions z (V,) complex (default: the last
        solve's).  E2 measures the spatial edges against the last solve's Eq. 8
        fits (before any solve: r = 1).  E = d^H L d - 2 Re(d^H b) + const."""
        problem = self.problem()
        d = (self.positions if z is None else np.asarray(z, complex)) - self.graph.pos
        sh = self._shown
        rot = sh[3] if sh is not None and sh[0].version == problem.version else None
        return problem.energy(d, step, rot)

    def constraint_residual(self, z=None) -> float:
        """Largest violation of any constraint (metres or m/s) at positions z."""
        z = self.positions if z is None else z
        r = [abs(z[v] - t) for v, t in self.fixed.items()]
        for c in self.constraints.general:
            r += list(np.abs((c.coeffs @ z[c.vertices]).real - c.rhs))
        return float(max(r)) if r else 0.0
