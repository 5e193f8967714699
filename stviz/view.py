"""The interactive editor: picks and drags on the space-time scene become
Editor calls (no numerics here).

* Left-click a vertex: pick it (highlighted; individual, plane, time and
  position shown).  Left-drag a vertex: it moves within its own time plane
  (the mouse ray, from the renderer's display-to-world transform, intersected
  with the plane z = z_t) and the solver re-solves on every mouse move through
  its drag session (the constraint set is factored once, at the first move).
  Dragging a selected vertex moves the whole selection by the same offset.
* Shift-click a vertex: add it to / remove it from the selection.
  Shift-drag on empty space: box select (adds every vertex inside the box).
* Left-drag on empty space rotates the camera, as do the other buttons and
  the wheel (trackball camera).

Keys: see HELP.  Every edit gesture (a drag, a pin toggle, a release) is one
undo step, however many solver constraints it touched.
"""
from __future__ import annotations

import time

import numpy as np
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
from vtkmodules.vtkRenderingCore import (vtkActor2D, vtkAreaPicker, vtkPointPicker,
                                         vtkPolyDataMapper2D)
from vtkmodules.util.numpy_support import vtk_to_numpy

from solver.errors import StvizError

HELP = """\
left-drag vertex   move it in its time plane (the selection moves along)
shift-click        add / remove vertex in selection
shift-drag         box select
p  pin / unpin picked vertex or selection
x  release (unpin, undrag) picked vertex or selection
i  select picked individual's trajectory     l  select picked plane
Esc  clear selection      z / y  undo / redo      s  save edits
[ ]  previous / next time plane (slider)     o / e  original / edited tubes
g  graph edges     t  time planes     r  reset view     h  this help     q  quit"""

DRAG_START_PIXELS = 3      # a press that moves less is a click, not a drag
GRAZING = 0.02             # rays closer than ~1 degree to a time plane do not drag in it


class _EditStyle(vtkInteractorStyleTrackballCamera):
    """Trackball camera whose left button and keys the view takes over.

    An observer on a style replaces the style's own handler for that event
    (vtkInteractorStyle::ProcessEvents), so the view decides per press whether
    to pick/drag or to hand the event back to the camera."""

    def __init__(self, view):
        super().__init__()
        self.AddObserver("LeftButtonPressEvent", view._on_press)
        self.AddObserver("LeftButtonReleaseEvent", view._on_release)
        self.AddObserver("MouseMoveEvent", view._on_move)
        self.AddObserver("CharEvent", lambda *_: None)   # no VTK default keys (e, w, s, p, 3 ...)


def _undo_depth(editor) -> int:
    # Number of undo entries the editor holds.  The solver has no public count
    # yet (a gesture may push several entries: checkpoint + one per new drag);
    # see the report on issue 3 for the addition asked of solver/editor.py.
    return len(editor._history)


class EditorView:
    """Interactive editing of `editor`'s graph, drawn by `scene`, on `plotter`.

    plotter : pyvista.Plotter (on-screen, or off-screen with its generic interactor).
    scene   : stviz.scene.SceneBuilder built on that plotter for editor.graph.
    editor  : solver.editor.Editor (already solved once).
    save    : callable() -> path, writes the edits file (key 's'); None: no saving.
    slider  : add the time slider widget.

    After each drag move ``timing`` holds the last step's seconds ('solve',
    'update', 'render', 'total'; 'cpu': the process's CPU time of the step)
    and 'refactored' (the solver factored a new constraint set).
    """

    def __init__(self, plotter, scene, editor, save=None, slider=True, title=None):
        self.plotter, self.scene, self.editor = plotter, scene, editor
        self.graph = editor.graph
        self._save = save
        self.iren = plotter.iren.interactor
        self.renderer = plotter.renderer
        # plain alpha blending for the few translucent meshes: order-independent
        # transparency costs a third of a frame on a software rasteriser
        self.renderer.SetUseOIT(False)
        self.picker = vtkPointPicker()
        self.picker.SetTolerance(0.01)           # fraction of the window diagonal
        self.picker.PickFromListOn()
        self.picker.AddPickList(scene.actors["vertices"])
        self.style = _EditStyle(self)
        plotter.iren.style = self.style
        self.style.SetDefaultRenderer(self.renderer)
        self.picked: int | None = None
        self.selection: set[int] = set()
        self.message = ""
        self._press = None            # (x, y, vertex) of a press on a vertex
        self._drag = None             # the drag gesture in progress
        self._box = None              # [x0, y0, x1, y1] of a box selection in progress
        self._camera = False          # the camera has the left button
        self._undo: list[int] = []    # editor entries per gesture
        self._redo: list[int] = []
        self.timing: dict = {}
        self._slider = None
        self._build_overlays(title)
        self._keys()
        if slider:
            self._add_slider()
        scene.update(editor.positions)
        self._refresh()

    # -- overlays -------------------------------------------------------------------
    def _build_overlays(self, title):
        pl = self.plotter
        self._help = pl.add_text(HELP, position=(0.42, 0.02), viewport=True, font_size=8,
                                 color=(0.9, 0.9, 0.9), name="help", render=False)
        self._help.prop.background_color = (0.05, 0.05, 0.07)
        self._help.prop.background_opacity = 0.85
        self._help.SetVisibility(False)
        self._hint = pl.add_text((title + "    " if title else "") + "h: keys",
                                 position="lower_right", font_size=8, color=(0.7, 0.7, 0.75),
                                 name="hint", render=False)
        self._info = pl.add_text("", position="lower_left", font_size=8, color=(0.95, 0.95, 0.95),
                                 name="info", render=False)
        # rubber band of a box selection, in display coordinates
        pts = vtkPoints()
        pts.SetNumberOfPoints(4)
        cells = vtkCellArray()
        cells.InsertNextCell(5)
        for i in (0, 1, 2, 3, 0):
            cells.InsertCellPoint(i)
        band = vtkPolyData()
        band.SetPoints(pts)
        band.SetLines(cells)
        mapper = vtkPolyDataMapper2D()
        mapper.SetInputData(band)
        self._band = band
        self._band_actor = vtkActor2D()
        self._band_actor.SetMapper(mapper)
        self._band_actor.GetProperty().SetColor(0.1, 0.95, 0.95)
        self._band_actor.GetProperty().SetLineWidth(1.5)
        self._band_actor.SetVisibility(False)
        self.renderer.AddViewProp(self._band_actor)

    def _add_slider(self):
        g = self.graph
        if g.T < 2:
            return
        self._slider = self.plotter.add_slider_widget(
            lambda value: self._guard(self._slide, value), rng=[float(g.times[0]), float(g.times[-1])],
            value=float(g.times[self.scene.sample]), title="time (s)", pointa=(0.32, 0.93),
            pointb=(0.68, 0.93), style="modern", interaction_event="always", fmt="%.1f",
            title_height=0.02)

    def _slide(self, value):
        s = self.scene.set_time(value)
        self.message = f"plane {s}: t = {self.graph.times[s]:.2f} s"
        self._refresh()

    def step_time(self, delta: int):
        s = self.scene.set_sample(self.scene.sample + delta)
        if self._slider is not None:
            self._slider.GetRepresentation().SetValue(float(self.graph.times[s]))
        self.message = f"plane {s}: t = {self.graph.times[s]:.2f} s"
        self._refresh()

    # -- keys -------------------------------------------------------------------------
    def _keys(self):
        keys = {
            "p": self.toggle_pin, "x": self.release, "Delete": self.release,
            "Escape": self.clear_selection, "z": self.undo, "y": self.redo, "Z": self.redo,
            "s": self.save, "i": self.select_individual, "l": self.select_plane,
            "bracketleft": lambda: self.step_time(-1), "bracketright": lambda: self.step_time(1),
            "o": lambda: self._toggle_show("original"), "e": lambda: self._toggle_show("edited"),
            "g": lambda: self._toggle("edges"), "t": lambda: self._toggle("planes"),
            "r": self.reset_view, "h": self.toggle_help,
        }
        for key, fn in keys.items():
            self.plotter.add_key_event(key, lambda fn=fn: self._guard(fn))

    def _guard(self, fn, *args):
        """Run a handler; our errors become the status line, never an exception in VTK."""
        try:
            fn(*args)
        except StvizError as e:
            self.message = f"error: {e}"
            self._refresh()

    # -- picking and the mouse ray ---------------------------------------------------------
    def pick(self, x, y) -> int | None:
        """The vertex under display position (x, y) (VTK point picker), or None."""
        if self.picker.Pick(x, y, 0, self.renderer) and \
                self.picker.GetActor() is self.scene.actors["vertices"]:
            v = self.picker.GetPointId()
            return int(v) if v >= 0 else None
        return None

    def ray(self, x, y):
        """World points (near, far) of the mouse ray through display position (x, y)."""
        out = []
        for depth in (0.0, 1.0):
            self.renderer.SetDisplayPoint(float(x), float(y), depth)
            self.renderer.DisplayToWorld()
            X, Y, Z, W = self.renderer.GetWorldPoint()
            out.append(np.array([X, Y, Z]) / W)
        return out

    def ray_plane(self, x, y, z) -> complex | None:
        """x + iy where the mouse ray through (x, y) meets the plane at height z
        (None when the ray runs along the plane)."""
        near, far = self.ray(x, y)
        d = far - near
        if abs(d[2]) <= GRAZING * np.linalg.norm(d):
            return None
        s = (z - near[2]) / d[2]
        p = near + s * d
        return complex(p[0], p[1])

    # -- mouse -------------------------------------------------------------------------------
    def _on_press(self, *_):
        x, y = self.iren.GetEventPosition()
        v = self.pick(x, y)
        if v is None:
            if self.iren.GetShiftKey():
                self._box = [x, y, x, y]
                self._draw_band()
                return
            self._camera = True
            self.style.OnLeftButtonDown()
            return
        self.picked = v
        if self.iren.GetShiftKey():
            self.selection ^= {v}
            self.message = f"{len(self.selection)} selected"
        else:
            self._press = (x, y, v)
            self.message = ""
        self._refresh()

    def _on_move(self, *_):
        x, y = self.iren.GetEventPosition()
        if self._press is not None:
            px, py, v = self._press
            if self._drag is None:
                if max(abs(x - px), abs(y - py)) < DRAG_START_PIXELS:
                    return
                if self.ray_plane(x, y, self.scene.z[v]) is None:
                    self.message = "the view runs along the time planes: turn the camera to drag"
                    self._refresh()
                    return
                self._begin_drag(v)
            self._guard(self._drag_to, x, y)
            return
        if self._box is not None:
            self._box[2:] = [x, y]
            self._draw_band()
            return
        self.style.OnMouseMove()

    def _on_release(self, *_):
        if self._drag is not None:
            self._guard(self._end_drag)
        elif self._box is not None:
            self._guard(self._end_box)
        elif self._camera:
            self._camera = False
            self.style.OnLeftButtonUp()
        self._press = None

    # -- a drag gesture -------------------------------------------------------------------------
    def _begin_drag(self, v):
        group = sorted(self.selection) if v in self.selection else [v]
        pos = self.scene.positions
        self._drag = {"vertex": v, "z": float(self.scene.z[v]), "group": group,
                      "base": {u: complex(pos[u]) for u in group},
                      "depth": _undo_depth(self.editor)}
        self.editor.checkpoint()
        self.scene.set_interactive(True, planes={int(self.graph.vsample[u]) for u in group})

    def _drag_to(self, x, y):
        d = self._drag
        t0, c0 = time.perf_counter(), time.process_time()
        hit = self.ray_plane(x, y, d["z"])
        if hit is None:
            return
        g, ed = self.graph, self.editor
        off = hit - d["base"][d["vertex"]]
        try:
            for u in d["group"]:
                target = hit if u == d["vertex"] else d["base"][u] + off
                ed.drag(g.ids[g.vagent[u]], int(g.vsample[u]), (target.real, target.imag))
            ed.solve()
        except StvizError:
            self._abort_drag()
            raise
        t1 = time.perf_counter()
        self.scene.update(ed.positions)
        t2 = time.perf_counter()
        self._show_info()
        self._render()
        t3 = time.perf_counter()
        self.timing = {"solve": t1 - t0, "update": t2 - t1, "render": t3 - t2, "total": t3 - t0,
                       "cpu": time.process_time() - c0, "refactored": bool(ed.stats.get("refactored"))}

    def _end_drag(self):
        d, self._drag = self._drag, None
        n = _undo_depth(self.editor) - d["depth"]
        if n:
            self._push_gesture(n)
            self.message = f"dragged {len(d['group'])} vertex" + ("es" if len(d["group"]) > 1 else "")
        self.scene.set_interactive(False)
        self._refresh()

    def _abort_drag(self):
        d, self._drag = self._drag, None
        for _ in range(_undo_depth(self.editor) - d["depth"]):
            self.editor.undo()
        self._redo.clear()            # the editor's redo list now holds the aborted states
        self._press = None
        self.scene.set_interactive(False)
        self._resolve()

    def _push_gesture(self, n):
        self._undo.append(n)
        self._redo.clear()

    # -- box selection ----------------------------------------------------------------------------
    def _draw_band(self):
        x0, y0, x1, y1 = self._box
        pts = self._band.GetPoints()
        for i, (px, py) in enumerate(((x0, y0), (x1, y0), (x1, y1), (x0, y1))):
            pts.SetPoint(i, px, py, 0)
        pts.Modified()
        self._band_actor.SetVisibility(True)
        self._render()

    def box_select(self, x0, y0, x1, y1) -> set[int]:
        """Vertices inside the display rectangle (VTK area picker's frustum)."""
        x0, x1 = sorted((x0, x1))
        y0, y1 = sorted((y0, y1))
        if x1 - x0 < 2 or y1 - y0 < 2:
            return set()
        ap = vtkAreaPicker()
        ap.AreaPick(x0, y0, x1, y1, self.renderer)
        planes = ap.GetFrustum()
        n = vtk_to_numpy(planes.GetNormals())
        o = vtk_to_numpy(planes.GetPoints().GetData())
        p = np.asarray(self.scene.meshes["vertices"].points)
        # vtkPlanes is an implicit function, <= 0 inside: max over planes of n.(p - o)
        inside = (np.einsum("kj,vj->vk", n, p) - np.sum(n * o, axis=1)).max(axis=1) <= 0
        return set(np.nonzero(inside)[0].tolist())

    def _end_box(self):
        box, self._box = self._box, None
        self._band_actor.SetVisibility(False)
        new = self.box_select(*box)
        self.selection |= new
        self.message = f"box: {len(new)} vertices; {len(self.selection)} selected"
        self._refresh()

    # -- edits by key --------------------------------------------------------------------------------
    def _targets(self) -> list[int]:
        if self.selection:
            return sorted(self.selection)
        if self.picked is not None:
            return [self.picked]
        raise StvizError("pick a vertex first (left-click) or select some (shift-click, shift-drag)")

    def _ref(self, v):
        g = self.graph
        return g.ids[g.vagent[v]], int(g.vsample[v])

    def _gesture(self, fn):
        """Run an edit made of several editor calls as one undo step, then re-solve."""
        depth = _undo_depth(self.editor)
        try:
            fn()
            self.editor.solve()
        except StvizError:
            for _ in range(_undo_depth(self.editor) - depth):
                self.editor.undo()
            self._redo.clear()
            self._resolve()
            raise
        n = _undo_depth(self.editor) - depth
        if n:
            self._push_gesture(n)
        self._resolve()

    def toggle_pin(self):
        """Pin the targets where they are now; if all are pinned already, unpin them."""
        vs = self._targets()
        ed = self.editor
        if all(ed.kind.get(v) == "pin" for v in vs):
            self._gesture(lambda: [ed.release(*self._ref(v)) for v in vs])
            self.message = f"unpinned {len(vs)}"
        else:
            pos = self.scene.positions
            self._gesture(lambda: [ed.pin(*self._ref(v), at=(pos[v].real, pos[v].imag))
                                   for v in vs if ed.kind.get(v) != "pin"])
            self.message = f"pinned {len(vs)}"

    def release(self):
        vs = [v for v in self._targets() if v in self.editor.fixed]
        if vs:
            self._gesture(lambda: [self.editor.release(*self._ref(v)) for v in vs])
        self.message = f"released {len(vs)}"
        self._refresh()

    def undo(self):
        if not self._undo:
            self.message = "nothing to undo"
        else:
            n = self._undo.pop()
            for _ in range(n):
                self.editor.undo()
            self._redo.append(n)
            self.message = "undone"
        self._resolve()

    def redo(self):
        if not self._redo:
            self.message = "nothing to redo"
        else:
            n = self._redo.pop()
            for _ in range(n):
                self.editor.redo()
            self._undo.append(n)
            self.message = "redone"
        self._resolve()

    def clear_selection(self):
        self.selection.clear()
        self.picked = None
        self.message = "selection cleared"
        self._refresh()

    def select_individual(self):
        v = self._targets()[0] if self.picked is None else self.picked
        vs = self.graph.vid[:, self.graph.vagent[v]]
        self.selection |= set(vs[vs >= 0].tolist())
        self.message = f"{len(self.selection)} selected"
        self._refresh()

    def select_plane(self):
        v = self._targets()[0] if self.picked is None else self.picked
        vs = self.graph.vid[self.graph.vsample[v]]
        self.selection |= set(vs[vs >= 0].tolist())
        self.message = f"{len(self.selection)} selected"
        self._refresh()

    def save(self):
        if self._save is None:
            self.message = "saving is off in this view"
        else:
            path = self._save()
            self.message = f"saved {len(self.editor.edits())} edits to {path}"
        self._refresh()

    # -- display options ----------------------------------------------------------------------
    def _toggle_show(self, which):
        shown = {"original": {"original"}, "edited": {"edited"}, "both": {"original", "edited"}}
        s = shown[self.scene.options.show] ^ {which}
        if not s:
            s = {"original", "edited"} - {which}
        show = "both" if len(s) == 2 else s.pop()
        self.scene.set_option(show=show)
        self.message = f"trajectories: {show}"
        self._refresh()

    def _toggle(self, name):
        self.scene.set_option(**{name: not getattr(self.scene.options, name)})
        self._refresh()

    def reset_view(self):
        self.scene.camera("iso")
        self._refresh()

    def toggle_help(self):
        on = not self._help.GetVisibility()
        self._help.SetVisibility(on)
        self._hint.SetVisibility(not on)
        self._render()

    # -- redraw ----------------------------------------------------------------------------------
    def _resolve(self):
        self.editor.solve()
        self.scene.update(self.editor.positions)
        self._refresh()

    def _markers(self):
        kind = self.editor.kind
        self.scene.set_markers(pinned=[v for v, k in kind.items() if k == "pin"],
                               dragged=[v for v, k in kind.items() if k == "drag"],
                               selected=self.selection, picked=self.picked)

    def _show_info(self):
        g, v = self.graph, self.picked
        lines = []
        if v is not None:
            p = self.scene.positions[v]
            state = {"pin": "pinned", "drag": "dragged"}.get(self.editor.kind.get(v), "free")
            lines.append(f"agent {g.ids[g.vagent[v]]}   plane {g.vsample[v]}   "
                         f"t = {g.times[g.vsample[v]]:.2f} s   ({p.real:.3f}, {p.imag:.3f}) m   {state}")
        n_fix = len(self.editor.fixed)
        lines.append(f"{n_fix} constrained   {len(self.selection)} selected   {self.message}")
        self._info.SetText(self._info.LowerLeft, "\n".join(lines))

    def _refresh(self):
        self._markers()
        self._show_info()
        self._render()

    def _render(self):
        self.plotter.render_window.Render()


def run_view(session, window_size=(1280, 800), time_scale=None, colour="individual") -> int:
    """Open the editor window on `session` (blocks until the window closes)."""
    import pyvista as pv

    from .scene import SceneBuilder, SceneOptions
    from .shot import check_backend

    check_backend(interactive=True)
    pl = pv.Plotter(window_size=window_size, title=f"stviz - {session.scene_path.name}")
    pl.disable_anti_aliasing()
    scene = SceneBuilder(pl, session.graph, session.editor.positions, session.obstacles,
                         SceneOptions(time_scale=time_scale, colour=colour))
    scene.camera("iso")
    EditorView(pl, scene, session.editor, save=session.save, title=session.scene_path.name)
    pl.show()
    return 0
