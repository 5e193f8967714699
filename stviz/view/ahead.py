"""The editor window's work ahead (issue 17): what the worker prepares before
the person asks for it, so nobody waits for what could have been prepared.

* At opening, on a graph beyond the direct limit: the per-graph solver parts
  (Session.graph_ahead: the energies, the subspace and its Galerkin matrices,
  the ReducedBase and trajectory band factors), so the first constraint set
  does not build them.  Again after a change of graph.
* On a press on a vertex (the moment a drag becomes likely, and the vertex
  known; the constraint set alone does not say which vertex will move): the
  drag of that vertex, or of the selection it belongs to (Session.drag_ahead:
  the drag's constraint structure, kept by the editor for the first move; on
  one big piece its gesture too), so the first move finds it prepared.  A press
  while the exact solve runs waits for it; a gesture that starts before the
  job ends is solved as without it (the job only fills the solver's caches:
  its answer is never adopted, stviz.app.jobs.Ahead).

The jobs share the window's poll timer with the exact solve (window.py): it
hands them the interpreter lock while the event loop waits, the status line
says what is being prepared, and the trace logs 'ahead start' / 'ahead done'.
"""
from __future__ import annotations

import time


class AheadView:
    """Jobs ahead in the worker (part of EditorView; self.ahead: jobs.Ahead)."""

    def _ahead_graph(self):
        """Ask for the graph's per-graph parts (nothing on a small graph)."""
        self.ahead.forget()
        ses = self.session
        self.ahead.want("graph", ses.graph_ahead, "the solver's per-graph parts")
        self._ahead_start()

    def _on_press(self, *args):
        super()._on_press(*args)
        press = self._press
        if press is None or press[3] != "vertex" or self._busy:
            return
        v = press[2]
        group = tuple(sorted(self.selection)) if v in self.selection else (v,)
        ses = self.session
        ids = sorted({str(ses.graph.ids[ses.graph.vagent[u]]) for u in group})
        label = f"the drag of individual {ids[0]}" if len(ids) == 1 else \
            f"the drag of {len(group)} vertices"
        # keyed by the constraints value (compared as the object it is): pressing
        # again on the same vertex under the same constraints asks nothing new
        self.ahead.want("drag", lambda: ses.drag_ahead(list(group)), label,
                        key=(ses.constraint_value, group))
        self._ahead_start()

    def _ahead_start(self):
        """Start the waiting job now unless the exact solve runs (it then starts
        when that one ends); the poll timer runs while a job runs."""
        what = self.ahead.start_next(hold=self.exact.running)
        if what is not None:
            p = self.ahead.progress
            self._traced("ahead start", time.perf_counter(), job=what, label=p["label"])
            self._ensure_timer()

    def _poll_ahead(self, busy: bool):
        """One tick of the poll timer for the jobs ahead (none while the exact
        solve runs): hand the worker the lock, take a finished job, start the next."""
        if not self.ahead.running:
            self._ahead_start()
        if not self.ahead.running:
            return
        from .window import YIELD_BUSY_S, YIELD_IDLE_S
        self.ahead.yield_to_worker(YIELD_BUSY_S if busy else YIELD_IDLE_S, wake_fd=self._wake_fd())
        done = self.ahead.poll()
        if done is None:
            now = time.perf_counter()
            if now - self._progress_drawn >= max(1.0, getattr(self, "render_s", 0.0) / 0.1):
                self._progress_drawn = now
                self._show_info()
                self._render()
            return
        t0 = time.perf_counter()
        extra = {"job": done["what"], "seconds": round(done["seconds"], 3),
                 "parts": self.session.prepared_parts()}
        if done["error"] is not None:
            extra["error"] = str(done["error"])
        self._show_info()
        self._render()
        self._traced("ahead done", t0, **extra)          # (rendered: the status line without it)
        self._ahead_start()

    def ahead_text(self) -> str:
        """What the status line says of the work ahead ('' when none runs)."""
        p = self.ahead.progress
        if p is None:
            return ""
        return f"   preparing {p['label']} ({p['seconds']:.0f} s)"

    def _drag_to(self, x, y):
        """A drag move, and whether it was served by what was kept (the trace's
        drag line: 'first' move of the gesture, 'new_solved' clusters and
        'new_gestures' made by it; None where there is no piece cache)."""
        first = not self._drag["targets"]
        before = self.session.kept_keys()
        super()._drag_to(x, y)
        after = self.session.kept_keys()
        if self.timing:
            b = before or (frozenset(), frozenset())
            self.timing["kept"] = {"first": first,
                                   "new_solved": None if after is None else len(after[0] - b[0]),
                                   "new_gestures": None if after is None else len(after[1] - b[1])}
