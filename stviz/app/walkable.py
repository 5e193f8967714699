"""Pins and drags against the scene's walkable area at gesture time (issue 20):
a pin or a drag's release whose target lies outside the area, or nearer a
wall than the body radius (threshold / 2), is refused with the postprocess's
own words (solver.post.walls.held_outside) naming the individual and frame,
and nothing is added to the layer; a session opened with clamp=True
(``--clamp``) moves the target to the nearest point that radius inside
(solver.post.walls.nearest_inside) and says so.  A drag's moves are not
checked (the preview may go outside); its release is."""
from __future__ import annotations

import numpy as np

from solver.errors import StvizError
from solver.post.walls import held_outside, nearest_inside, outside_walkable


class KeepInside:
    """Part of stviz.app.session.Session."""

    def _inside(self, items) -> tuple[list, str]:
        """(kind, vertex, (x, y) or None) items -> (the items, a note): refused
        (StvizError) or, with the scene's clamp, pins and drags moved inside."""
        area, items = self.scene.walkable, list(items)
        held = [k for k, (kind, _v, _val) in enumerate(items) if kind in ("pin", "drag")]
        if area is None or not held:
            return items, ""
        r = float(self.scene.threshold) / 2
        pos = self.graph.pos
        z = np.array([pos[items[k][1]] if items[k][2] is None else complex(*items[k][2]) for k in held])
        bad = np.nonzero(outside_walkable(area.with_radius(r), z))[0]
        if not len(bad):
            return items, ""
        if not getattr(self.scene, "clamp", False):
            kind, v, _ = items[held[bad[0]]]
            tid, frame = self.vertex_key(v)
            more = f" ({len(bad)} such points)" if len(bad) > 1 else ""
            raise StvizError(f"the {kind} of individual {tid} at frame {frame} "
                             f"{held_outside(area.with_radius(r), z[bad[0]])}{more}")
        q = nearest_inside(area, z[bad], r)
        notes = []
        for j, k in enumerate(bad):
            kind, v, _ = items[held[k]]
            items[held[k]] = (kind, v, (float(q[j].real), float(q[j].imag)))
            tid, frame = self.vertex_key(v)
            notes.append(f"the {kind} of individual {tid} at frame {frame} moved from "
                         f"({z[k].real:.4g}, {z[k].imag:.4g}) to ({q[j].real:.4g}, {q[j].imag:.4g}), "
                         f"{abs(q[j] - z[k]):.3g} m")
        more = f" (and {len(notes) - 1} more)" if len(notes) > 1 else ""
        return items, (f"; --clamp: {notes[0]}{more}, to stay {r:g} m inside the {area.name}")

    def _drag_inside(self, targets: dict) -> tuple[dict, str]:
        """A drag's final targets {vertex: complex} -> (targets, note), as _inside;
        refused: the editor back to the layer first (the drag's preview dropped)."""
        try:
            items, note = self._inside([("drag", v, (z.real, z.imag)) for v, z in targets.items()])
        except StvizError:
            self.abort_drag()
            raise
        return {v: complex(*val) for _k, v, val in items}, note
