"""The session's adjustments of issue 20 (no VTK, no numerics): an edit's reach
(the reach the next gestures get, the reach at a vertex, how far the shown
solve reached: solver.edit.reach) and formation edges by hand (§3: "our
system allows users to manually adjust the connectivity"), added, removed
or pruned by length, kept in the session's [graph] options and saved with
the scene.  Part of stviz.app.session.Session; every change is one undo step."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from solver.edit.reach import Spec, check_spec, extent
from solver.errors import StvizError
from solver.scene.replay import edit_stage
from solver.scene.schema import Scene


class Adjustments:
    """The reach and the formation edges of a session (part of Session)."""

    # -- an edit's reach (issue 20, solver.edit.reach) --------------------------------------
    def _own_reach(self):
        """The reach a new gesture's constraints carry: None when it is the scene's
        default (they take that), else the gesture's (unlimited when turned off)."""
        if self.reach == self.scene.reach:
            return None
        return self.reach if self.reach is not None else Spec()

    def set_reach(self, reach, vertices=()) -> None:
        """The reach of the next gestures (a solver.edit.reach.Spec, a {seconds,
        metres} table, or None: the whole piece); the pins and drags on
        `vertices` take it too (one undo step, re-solved)."""
        self.reach = None if reach is None else check_spec(reach, "reach")
        keys = [self.point_key(v) for v in vertices]
        held = [k for k in keys if k in self.layer]
        if not held:
            return
        self.checkpoint(held)
        try:
            for k in held:
                self.layer.put(replace(self.layer[k], reach=self._own_reach(), origin=None))
            self._sync_editor()
        except StvizError:
            self.drop_checkpoint()
            raise
        self._changed()

    def reach_of(self, v: int):
        """The reach that applies at vertex v: its pin's or drag's (its own, else the
        scene's), or for a free vertex the one the next gesture gets; None: the
        whole piece."""
        c = self.layer.get(self.point_key(v))
        return self.reach if c is None else (c.reach if c.reach is not None else self.scene.reach)

    def reach_note(self, v: int) -> str:
        """'' or why the reach at vertex v holds nothing: the constraints on its
        piece without a reach reach all of it (a reach adds to, never cuts, what
        the others reach: solver.edit.reach)."""
        if self.reach_of(v) is None:
            return ""
        g, ed = self.graph, self.stage.editor
        cons = ed.constraints
        r = cons.reach
        piece = g.component[v]
        loose = sum(1 for u in cons.points if g.component[u] == piece and
                    (r is None or r.points.get(u, r.default) is None))
        loose += sum(1 for c in cons.general if piece in set(g.component[c.vertices]) and
                     (r is None or r.general.get(c.key(), r.default) is None))
        if not loose:
            return ""
        return (f"; {loose} other constraint{'s' if loose != 1 else ''} on this piece "
                f"{'have' if loose != 1 else 'has'} no reach and reach all of it, so nothing is "
                f"held (pick them and press n, or set [scene] reach)")

    def reach_extent(self) -> dict:
        """How far the shown solve reached (solver.edit.reach.extent)."""
        ed = self.stage.editor
        return extent(self.graph, ed.constraints, ed.d)

    # -- formation edges (§3: added or removed by hand; issue 20 item 6) ---------------------
    def _graph_scene(self) -> Scene:
        return replace(self.scene, graph=dict(self.graph_options))

    def _regraph(self, options: dict) -> None:
        """The graph rebuilt with [graph] `options`, the constraints kept (their keys
        are individuals and frames), solved; one undo step."""
        old = self.graph_options
        self.checkpoint()
        try:
            self.graph_options = options
            self.stage = edit_stage(self._graph_scene(), self.timeline_before, layer=self.layer,
                                    solve=False)
            self._sync_editor(defer=False)
        except StvizError:
            self.graph_options = old
            self.drop_checkpoint()
            raise
        self._changed()

    def toggle_edge(self, va: int, vb: int) -> bool:
        """Add the formation edge between vertices va and vb of one plane, or remove it
        if the graph has it; saved in [graph] added_edges / removed_edges.  Returns
        True when it was added."""
        g = self.graph
        va, vb = int(va), int(vb)
        if va == vb:
            raise StvizError("a formation edge needs two different vertices: select two")
        sa, sb = int(g.vsample[va]), int(g.vsample[vb])
        if sa != sb:
            raise StvizError(f"a formation edge joins two individuals in one plane; these are at "
                             f"planes {sa + 1} and {sb + 1}")
        a, b = g.ids[g.vagent[va]], g.ids[g.vagent[vb]]
        e = g.formation_edges
        have = bool(np.any(((e[:, 0] == va) & (e[:, 1] == vb)) | ((e[:, 0] == vb) & (e[:, 1] == va))))
        same = lambda x: {str(x[0]), str(x[1])} == {str(a), str(b)} and int(x[2]) == sa
        opts = dict(self.graph_options)
        added = [x for x in opts.get("added_edges", []) if not same(x)]
        removed = [x for x in opts.get("removed_edges", []) if not same(x)]
        if have:
            if len(added) == len(opts.get("added_edges", [])):     # a triangulation's edge
                removed.append([a, b, sa])
        elif len(removed) == len(opts.get("removed_edges", [])):
            added.append([a, b, sa])
        opts["added_edges"], opts["removed_edges"] = added, removed
        for k in ("added_edges", "removed_edges"):
            if not opts[k]:
                del opts[k]
        self._regraph(opts)
        return not have

    def set_prune_length(self, metres) -> int:
        """Remove formation edges longer than `metres` (None: keep all); saved as
        [graph] prune_length.  Returns the number of formation edges now."""
        from solver.validate import check_number
        opts = dict(self.graph_options)
        if metres is None:
            opts.pop("prune_length", None)
        else:
            opts["prune_length"] = check_number(metres, "prune length (m)", positive=True)
        if opts != self.graph_options:
            self._regraph(opts)
        return len(self.graph.formation_edges)
