"""Formation edges by hand in the editor window (issue 20 item 6; the paper's
§3: "our system allows users to manually adjust the connectivity"): `E` adds
or removes the edge between two selected vertices of one plane, and a slider
removes the formation edges longer than L metres.  Both are saved in the
scene's [graph] section (added_edges / removed_edges, prune_length) and
replayed; each is one undo step (stviz.app.session.toggle_edge,
set_prune_length)."""
from __future__ import annotations

import time

import numpy as np

PRUNE_POINTS = ((0.75, 0.87), (0.97, 0.87))     # where the slider is (viewport fractions)


class EdgeTools:
    """The pruning slider and the edge key (part of EditorView)."""

    def prune_range(self):
        """(lo, hi) metres of the slider: hi (or more) keeps every edge."""
        g = self.graph
        e = g.formation_edges
        length = np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]]) if len(e) else np.array([1.0])
        now = self.session.graph_options.get("prune_length")
        hi = 1.05 * max(float(length.max()), float(now or 0.0))
        lo = max(0.05 * hi, min(float(np.median(length)) / 4, hi / 2))
        return lo, hi

    def _add_prune_slider(self):
        lo, hi = self._prune_rng = self.prune_range()
        now = self.session.graph_options.get("prune_length")
        self._prune_slider = self.plotter.add_slider_widget(
            lambda value: self._guard(self.prune_to, value), rng=[lo, hi],
            value=float(now) if now is not None else hi, title="prune edges longer than (m)",
            pointa=PRUNE_POINTS[0], pointb=PRUNE_POINTS[1], style="modern",
            interaction_event="end", fmt="%.2f", title_height=0.018)
        self._prune_slider.KeyPressActivationOff()

    def prune_to(self, value):
        """The slider let go at `value` metres (its top end: no pruning)."""
        lo, hi = self._prune_rng
        metres = None if value >= hi * (1 - 1e-6) else float(value)
        if metres == self.session.graph_options.get("prune_length"):
            return
        self._run(self.cmd.prune_edges, metres)
        self._traced("prune", time.perf_counter(), metres=metres, edges=int(len(self.graph.formation_edges)))

    def toggle_edge(self):
        """E: add / remove the formation edge between the two selected vertices."""
        self._run(self.cmd.toggle_edge)
        self._traced("edge", time.perf_counter(), edges=int(len(self.graph.formation_edges)),
                     options={k: v for k, v in self.session.graph_options.items()})
