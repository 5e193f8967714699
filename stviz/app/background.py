"""The session's side of the background exact solve (stviz.app.jobs runs it):
what the caller should solve, the job that solves it, and adopting its answer.

In a background session (the window's, `Session.background`) a change of
constraints on a graph beyond the direct limit is not solved in the caller's
thread when its structure is new: `exact_job()` then prepares the structure
in the worker too, and `state` is 'pending' until the answer is adopted.
"""
from __future__ import annotations

import numpy as np


class _PrepareAndSolve:
    """The exact solve of a constraint set whose structure is not prepared yet:
    both the preparation and the solve run in `run()` (the worker's thread), so
    the window is not frozen by a new structure (a pinned plane: tens of seconds
    at 100k vertices, issue 17)."""

    def __init__(self, editor, constraints, keep=False):
        self.editor, self.constraints, self.keep = editor, constraints, keep

    def run(self, callback=None):
        from solver._threads import single_threaded_blas
        from solver.edit.results import ExactJob
        from solver.editor import prepare_structure
        # the graph's energies too, when none are built yet (seconds at 100k
        # vertices); should the window's thread need them meanwhile it builds its
        # own, and the answer is then prepared on the other (adopt accepts it)
        p, cons = self.editor.problem(), self.constraints
        with single_threaded_blas():
            prep = prepare_structure(p, cons)
        sol = ExactJob(cons, prep, prep.targets(cons), None).run(callback=callback)
        if self.keep:                 # a drag ahead: its structure is the first move's
            self.editor.keep_ahead(prep)
        return sol


class _PrepareGraph:
    """The per-graph parts of the strategy a graph beyond the direct limit gets
    (solver.edit.iterative.prepare_graph: the subspace, its Galerkin matrices,
    the ReducedBase and trajectory band factors; the banded strategy's
    subspace; the energies alone for the direct strategies), built by `run()`
    in the window's worker at opening, so the first constraint set does not
    pay for them.  Nothing the session shows changes."""

    what = "graph"

    def __init__(self, editor):
        self.editor = editor

    def run(self, callback=None):
        from solver._threads import single_threaded_blas
        from solver.edit import banded, iterative
        from solver.editor import strategy_of
        with single_threaded_blas():
            p = self.editor.problem()                    # (once, under the editor's lock)
            n = len(self.editor.constraints.points)
            kind = strategy_of(p, max(n, 1))
            if kind is iterative:
                iterative.prepare_graph(p)
            elif kind is banded:
                p.subspace("trajectory" if banded.wants_trajectories(p.graph) else "bspline")
        return kind.__name__.rpartition(".")[2]


class _PrepareAhead:
    """The preparation of a constraint structure the editor may take next (a
    drag about to start on the iterative path: its reduced systems and
    smoothers), made by `run()` in a worker and kept by the editor
    (Editor.keep_ahead) for that structure's first solve; nothing is solved,
    nothing shown changes."""

    def __init__(self, editor, constraints):
        self.editor, self.constraints = editor, constraints

    def run(self, callback=None):
        from solver._threads import single_threaded_blas
        from solver.editor import prepare_structure
        p, cons = self.editor.problem(), self.constraints
        with single_threaded_blas():                 # as Editor.prepared makes it
            prep = prepare_structure(p, cons)
        self.editor.keep_ahead(prep)
        return prep.mode


class BackgroundSolve:
    """Part of Session: the background exact solve's interface."""

    @property
    def needs_exact(self) -> bool:
        """The positions are not the exact answer of the constraints yet (a preview,
        or a background session's pending change): run the exact solve."""
        return self.state in ("preview", "pending")

    def _large(self) -> bool:
        import solver.editor as E
        return self.graph.V > E.DIRECT_LIMIT

    def exact_job(self):
        """A snapshot of the exact solve of the current constraints
        (solver.edit.results.ExactJob; in a background session whose structure is
        not prepared, a job that prepares it too): `run(callback=None)` may go
        in a worker thread while the session keeps changing; `adopt(job.run())`
        shows it."""
        ed = self.stage.editor
        if self.background and not ed.is_prepared():
            return _PrepareAndSolve(ed, ed.constraints)
        return ed.exact_job()

    def graph_ahead(self):
        """A job building the graph's per-graph solver parts (`run()` in a worker
        thread; see _PrepareGraph), or None within the direct limit (nothing
        per-graph is worth preparing there)."""
        return _PrepareGraph(self.stage.editor) if self._large() else None

    def prepared_parts(self) -> dict | None:
        """What the graph's energies hold of the per-graph parts
        (solver.edit.iterative.graph_parts), None before the energies are built;
        nothing is built here."""
        from solver.edit.iterative import graph_parts
        p = self.stage.editor._problem
        if p is None or p.version != self.graph.version:
            return None
        return graph_parts(p)

    def kept_keys(self):
        """(solved clusters' keys, gestures' keys) the energies' piece cache holds
        (solver.edit.pieces.kept_keys), None when there is none: a drag move that
        adds to neither was served by what was kept."""
        from solver.edit.pieces import kept_keys
        p = self.stage.editor._problem
        return None if p is None else kept_keys(p)

    def drag_ahead(self, vertices):
        """A job preparing a drag of `vertices` before its first move: the
        constraints with a drag on each where it is shown now, prepared and
        solved exactly by `run(callback=None)` (in a worker thread: nothing the
        session reads is changed, and its answer answers other constraints than
        the session's, so it is never adopted).  It leaves in the problem's
        caches what the gesture's first move needs (solver/edit/pieces.py keeps
        per problem the clusters, their answers and the dragged point's
        gesture), so that move previews without a back-substitution.  On the
        iterative path (the two-level PCG) the job only prepares that
        structure (its reduced systems and smoothers: a new set's cost) and
        the editor keeps it for the first move (Editor.keep_ahead).  None when
        there is nothing to prepare: a graph within the direct limit, a drag
        the piece-by-piece strategy would not preview (on no piece of more than
        pieces.PREVIEW_ABOVE vertices), a reach, or every vertex already held
        (a drag then changes only targets)."""
        from solver.edit import banded, direct, iterative, pieces
        from solver.edit import reach as R
        from solver.editor import DIRECT_LIMIT, strategy_for
        ed = self.stage.editor
        held = ed.constraints.points
        if not self._large() or all(int(v) in held for v in vertices):
            return None
        g = self.graph
        if ed.constraints.reach is not None:
            return None
        size = np.bincount(g.component, minlength=g.n_components)
        kind = strategy_for(g.V, len(held) + len(vertices),
                            banded.estimated_fill(g) if g.V > DIRECT_LIMIT else None)
        if kind is not iterative and (
                kind is not direct or g.V <= direct.KEEP_COLUMNS_ABOVE
                or not any(size[g.component[int(v)]] > pieces.PREVIEW_ABOVE for v in vertices)):
            return None
        cons, pos, own = ed.constraints, ed.positions, self._own_reach()
        for v in vertices:
            spec = None if own is None else R.check_spec(own, f"reach of individual {g.ids[g.vagent[v]]}")
            cons = R.with_spec(cons.with_point(int(v), "drag", complex(pos[v])), spec, vertex=int(v))
        return _PrepareAhead(ed, cons) if kind is iterative else _PrepareAndSolve(ed, cons, keep=True)

    def exact_later(self):
        """The exact solution of the current constraints (runs it now)."""
        return self.exact_job().run()

    def adopt(self, sol) -> bool:
        """Show an exact solution computed in the background; False when the
        constraints changed meanwhile (it is then stale and dropped)."""
        ok = self.stage.editor.adopt(sol)
        if ok:
            self._unsolved = None
        return ok
