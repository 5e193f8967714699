"""The editor window's three mouse gestures: dragging vertices within their time
plane (the crowd re-solves on every move), moving a whole clip (ctrl-drag),
and box selection (shift-drag on empty space); a press that does not start
one turns the camera."""
from __future__ import annotations

import time

from solver.errors import StvizError

DRAG_START_PIXELS = 3      # a press that moves less is a click, not a drag


class Gestures:
    """Mouse events and the gestures they start (part of EditorView)."""

    def _on_press(self, *_):
        self._input()
        if self._busy:
            return
        t0 = time.perf_counter()
        self._quit_warned = False
        x, y = self.iren.GetEventPosition()
        if self._path_press(x, y):           # a path point, or a path's handle taken
            self._traced("press", t0)
            return
        v = self.pick(x, y)
        if v is None:
            if self.iren.GetShiftKey():
                self._box = [x, y, x, y]
                self.overlays.draw_band(*self._box)
                self._render()
                return
            self._camera = True
            self.style.OnLeftButtonDown()
            return
        self.cmd.sel.picked = v
        if self.iren.GetShiftKey():
            self.cmd.sel.vertices ^= {v}
            self.message = f"{len(self.selection)} selected"
        elif self.iren.GetControlKey():
            self._press = (x, y, v, "clip")
            self.message = f"clip {self.session.clip_of(v)}"
        else:
            self._press = (x, y, v, "vertex")
            self.message = ""
        self._refresh()
        self._traced("press", t0)

    def _on_move(self, *_):
        self._input()
        if self._busy:
            return
        t0 = time.perf_counter()
        x, y = self.iren.GetEventPosition()
        if self._path_move(x, y):
            self._traced("path drag", t0)
            return
        if self._press is not None:
            px, py, v, mode = self._press
            if self._drag is None and self._clip_drag is None:
                if max(abs(x - px), abs(y - py)) < DRAG_START_PIXELS:
                    return
                if self.ray_plane(x, y, self.builder.z[v]) is None:
                    self.message = "the view runs along the time planes: turn the camera to drag"
                    self._refresh()
                    return
                if mode == "clip":
                    self._begin_clip_drag(v)
                else:
                    self._begin_drag(v)
            if self._clip_drag is not None:
                self._guard(self._clip_drag_to, x, y)
            else:
                self._guard(self._drag_to, x, y)
            self._traced("drag", t0)
            return
        if self._box is not None:
            self._box[2:] = [x, y]
            self.overlays.draw_band(*self._box)
            self._render()
            return
        if self._camera:
            self.style.OnMouseMove()
            return
        self._hover_at(x, y)
        self.style.OnMouseMove()

    def _on_release(self, *_):
        self._input()
        if self._busy:
            return
        t0 = time.perf_counter()
        if self._handle is not None:
            self._guard(self._path_release)
        elif self._drag is not None:
            self._guard(self._end_drag)
        elif self._clip_drag is not None:
            self._guard(self._end_clip_drag)
        elif self._box is not None:
            self._guard(self._end_box)
        elif self._camera:
            self._camera = False
            self.style.OnLeftButtonUp()
        self._press = None
        self._guard(self._exact_if_needed)
        self._traced("release", t0)

    def _begin_drag(self, v):
        self.exact.cancel()             # its answer would be stale; the release starts another
        group = sorted(self.selection) if v in self.selection else [v]
        pos = self.builder.positions
        self._drag = {"vertex": v, "z": float(self.builder.z[v]), "group": group,
                      "base": {u: complex(pos[u]) for u in group}, "targets": {}}
        self.builder.set_interactive(True, planes={int(self.graph.vsample[u]) for u in group},
                                     individuals={int(self.graph.vagent[u]) for u in group})

    def _drag_to(self, x, y):
        d = self._drag
        t0, c0 = time.perf_counter(), time.process_time()
        hit = self.ray_plane(x, y, d["z"])
        if hit is None:
            return
        off = hit - d["base"][d["vertex"]]
        targets = {u: (hit if u == d["vertex"] else d["base"][u] + off) for u in d["group"]}
        try:
            self.session.drag_to(targets, preview=True)
        except StvizError:
            self._abort_drag()
            raise
        d["targets"] = targets
        t1 = time.perf_counter()
        self.builder.update(self.session.positions)
        t2 = time.perf_counter()
        self._show_info()
        self._render()
        t3 = time.perf_counter()
        self.timing = {"solve": t1 - t0, "update": t2 - t1, "render": t3 - t2, "total": t3 - t0,
                       "cpu": time.process_time() - c0,
                       "refactored": bool(self.session.solve_stats.refactored),
                       "state": self.session.state}

    def _end_drag(self):
        d, self._drag = self._drag, None
        self.builder.set_interactive(False)
        if d["targets"]:
            background = self.session.state == "preview"
            try:          # a target outside the walkable area: refused (stviz.app.walkable)
                note = self.session.end_drag(d["targets"], background=background)
            except StvizError:
                self._press = None                # the session is back at its layer
                self._exact_if_needed(render=False)
                self.builder.update(self.session.positions)
                raise
            n = len(d["group"])
            self.message = f"dragged {n} " + ("vertices" if n > 1 else "vertex") \
                + self.session.reach_note(d["vertex"]) + (note or "")
            if background:
                self._solve_exact_in_background(render=False)      # drawn just below
        self.builder.update(self.session.positions)
        self._refresh()

    def _abort_drag(self):
        self._drag = None
        self._press = None
        self.session.abort_drag()
        self.builder.set_interactive(False)
        self._exact_if_needed(render=False)
        self.builder.update(self.session.positions)
        self._refresh()

    def _begin_clip_drag(self, v):
        self.exact.cancel()
        name = self.session.clip_of(v)
        self._clip_drag = {"vertex": v, "z": float(self.builder.z[v]), "clip": name,
                           "mask": self.session.clip_vertices(name),
                           "base": self.builder.positions.copy(), "by": 0j}
        self.builder.set_interactive(True, planes={int(self.graph.vsample[v])})

    def _clip_drag_to(self, x, y):
        d = self._clip_drag
        hit = self.ray_plane(x, y, d["z"])
        if hit is None:
            return
        d["by"] = hit - d["base"][d["vertex"]]
        z = d["base"].copy()
        z[d["mask"]] += d["by"]
        self.builder.update(z)                  # in place: no rebuild while moving
        self.message = f"moving clip {d['clip']} by ({d['by'].real:.2f}, {d['by'].imag:.2f}) m"
        self._show_info()
        self._render()

    def _end_clip_drag(self):
        d, self._clip_drag = self._clip_drag, None
        self.builder.set_interactive(False)
        if d["by"] == 0:
            self.builder.update(d["base"])
            self._refresh()
            return
        try:
            self._run(self.cmd.move_clip, d["clip"], d["by"])
        except StvizError:
            self.builder.update(d["base"])
            raise

    def _end_box(self):
        box, self._box = self._box, None
        self.overlays.hide_band()
        new = self.box_select(*box)
        self.cmd.sel.vertices |= new
        self.message = f"box: {len(new)} vertices; {len(self.selection)} selected"
        self._refresh()

    def _idle(self, what):
        if self._drag is not None or self._clip_drag is not None or self._box is not None:
            raise StvizError(f"{what}: finish the mouse gesture first")
