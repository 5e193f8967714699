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
* Ctrl-drag a vertex (TOML scenes): move its whole clip; the clips' vertices
  follow the mouse in place, the release adds a 'move' edit.

Keys: see HELP.  Every edit gesture (a drag, a pin toggle, a release, a
composition or postprocess operation) is one undo step, however many solver
constraints or edits it made.

On a TOML scene (stviz.scene_session.SceneSession) every gesture is also an
entry of the scene's edit list: constraints as 'pin' / 'drag' / 'release'
edits, the keys k K d m j and the ctrl-drag as composition edits (issue 4),
c and w as 'collisions' / 'postprocess' edits (issue 5).  A composition or
postprocess edit changes the graph, so the scene is rebuilt from the new
timeline; undoing it returns to the state the edit list without it replays
to (kept from before, not recomputed).  A postprocess run reports its
progress in the window's text overlay and on the terminal, and Esc cancels
it (the progress callback lets the window's events through and returns
False), leaving everything as it was.
"""
from __future__ import annotations

import copy
import sys
import time

import numpy as np
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
from vtkmodules.vtkRenderingCore import (vtkActor2D, vtkAreaPicker, vtkPointPicker,
                                         vtkPolyDataMapper2D)
from vtkmodules.util.numpy_support import vtk_to_numpy

from solver.errors import StvizError

from .scene_session import Cancelled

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

SCENE_HELP = """
clips and postprocess (TOML scene; saved in its edit list):
k  split group: the selection's individuals become a clip of their own
K  split clips in time at the highlighted plane (the picked vertex's clip)
d  duplicate the picked vertex's clip, placed beside it
ctrl-drag vertex   move its whole clip      m  merge all clips
j  stitch two clips (the selection's two, or the only two)
c  collision pass      w  postprocess: collisions + time warp + resample
Esc  cancel a running c / w"""

DRAG_START_PIXELS = 3      # a press that moves less is a click, not a drag
GRAZING = 0.02             # rays closer than ~1 degree to a time plane do not drag in it
DUPLICATE_GAP = 1.0        # metres between a clip and its duplicate ('d'), side by side in x
PROGRESS_RENDER_S = 0.1    # a running postprocess redraws its overlay at most this often
PROGRESS_LOG_S = 0.5       # ... and writes a terminal line at most this often


def _stderr(line: str) -> None:
    sys.stderr.write(f"stviz: {line}\n")
    sys.stderr.flush()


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


class EditorView:
    """Interactive editing of `editor`'s graph, drawn by `scene`, on `plotter`.

    plotter : pyvista.Plotter (on-screen, or off-screen with its generic interactor).
    scene   : stviz.scene.SceneBuilder built on that plotter for editor.graph.
    editor  : solver.editor.Editor (already solved once).
    save    : callable() -> path, writes the edits file (key 's'); None: no saving
              (default with a session: session.save).
    slider  : add the time slider widget.
    session : stviz.scene_session.SceneSession of a TOML scene, whose editor is
              `editor`: gestures are recorded in its edit list and the keys of
              SCENE_HELP work; None (a trajectory file): they say so.
    log     : callable(str) for the terminal lines of a postprocess run
              (default: stderr); None silences them.

    After each drag move ``timing`` holds the last step's seconds ('solve',
    'update', 'render', 'total'; 'cpu': the process's CPU time of the step)
    and 'refactored' (the solver factored a new constraint set).
    ``progress_hooks``: callables(stage, iteration, info) called on each
    progress report of a postprocess run (after the window's events).
    """

    def __init__(self, plotter, scene, editor, save=None, slider=True, title=None, session=None,
                 log=_stderr):
        self.plotter, self.scene, self.editor = plotter, scene, editor
        self.graph = editor.graph
        self.session = session
        if session is not None and session.editor is not editor:
            raise StvizError("EditorView: editor must be the session's editor")
        self._save = save if save is not None or session is None else session.save
        self._log = log
        self.progress_hooks: list = []
        self._busy = False            # a postprocess run is in progress
        self._cancel = False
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
        self._press = None            # (x, y, vertex, mode) of a press on a vertex
        self._drag = None             # the drag gesture in progress
        self._clip_drag = None        # the clip move (ctrl-drag) in progress
        self._box = None              # [x0, y0, x1, y1] of a box selection in progress
        self._camera = False          # the camera has the left button
        self._undo: list[dict] = []   # per gesture: editor entries and recorded edits, or states
        self._redo: list[dict] = []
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
        text = HELP + (SCENE_HELP if self.session is not None else "")
        self._help = pl.add_text(text, position=(0.42, 0.02), viewport=True, font_size=8,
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
            "z": self.undo, "y": self.redo, "Z": self.redo,
            "s": self.save, "i": self.select_individual, "l": self.select_plane,
            "bracketleft": lambda: self.step_time(-1), "bracketright": lambda: self.step_time(1),
            "o": lambda: self._toggle_show("original"), "e": lambda: self._toggle_show("edited"),
            "g": lambda: self._toggle("edges"), "t": lambda: self._toggle("planes"),
            "r": self.reset_view, "h": self.toggle_help,
            # issue 4: composition; issue 5: postprocess (TOML scenes)
            "k": self.split_group, "K": self.split_time, "d": self.duplicate_clip,
            "m": self.merge_clips, "j": self.stitch_clips,
            "c": lambda: self.run_postprocess("collisions"),
            "w": lambda: self.run_postprocess("postprocess"),
        }
        for key, fn in keys.items():
            self.plotter.add_key_event(key, lambda fn=fn: self._guard(fn))
        # Esc also works while a postprocess runs (it cancels it)
        self.plotter.add_key_event("Escape", self._escape)

    def _guard(self, fn, *args):
        """Run a handler; our errors become the status line, never an exception in VTK.
        While a postprocess runs, every handler but Esc is ignored."""
        if self._busy:
            return
        try:
            fn(*args)
        except StvizError as e:
            self.message = f"{e}" if isinstance(e, Cancelled) else f"error: {e}"
            self._refresh()

    def _escape(self):
        if self._busy:
            self._cancel = True
            self.message = "cancelling ..."
        else:
            self._guard(self.clear_selection)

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
        if self._busy:
            return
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
        elif self.iren.GetControlKey() and self.session is not None:
            self._press = (x, y, v, "clip")
            self.message = f"clip {self.session.clip_of(v)}"
        else:
            self._press = (x, y, v, "vertex")
            self.message = ""
        self._refresh()

    def _on_move(self, *_):
        if self._busy:
            return
        x, y = self.iren.GetEventPosition()
        if self._press is not None:
            px, py, v, mode = self._press
            if self._drag is None and self._clip_drag is None:
                if max(abs(x - px), abs(y - py)) < DRAG_START_PIXELS:
                    return
                if self.ray_plane(x, y, self.scene.z[v]) is None:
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
            return
        if self._box is not None:
            self._box[2:] = [x, y]
            self._draw_band()
            return
        self.style.OnMouseMove()

    def _on_release(self, *_):
        if self._busy:
            return
        if self._drag is not None:
            self._guard(self._end_drag)
        elif self._clip_drag is not None:
            self._guard(self._end_clip_drag)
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
                      "depth": self.editor.history_depth}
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
        n = self.editor.history_depth - d["depth"]
        if n:
            ed = self.editor
            ops = [self._op("drag", u, ed.fixed[u]) for u in d["group"] if ed.kind.get(u) == "drag"]
            self._push_gesture(n, ops)
            self.message = f"dragged {len(d['group'])} vertex" + ("es" if len(d["group"]) > 1 else "")
        self.scene.set_interactive(False)
        self._refresh()

    def _abort_drag(self):
        d, self._drag = self._drag, None
        for _ in range(self.editor.history_depth - d["depth"]):
            self.editor.undo()
        self._redo.clear()            # the editor's redo list now holds the aborted states
        self._press = None
        self.scene.set_interactive(False)
        self._resolve()

    def _push_gesture(self, n, ops=()):
        """One undo step: `n` editor entries, and the edits `ops` it adds to the
        scene's edit list (recorded now, taken back by undo)."""
        recorded = self.session.record(ops) if self.session is not None and ops else []
        self._undo.append({"kind": "edit", "n": n, "ops": recorded})
        self._redo.clear()

    def _op(self, kind, v, at=None) -> dict:
        """A constraint edit of vertex v as the scene's edit list writes it."""
        g = self.graph
        op = {"op": kind, "agent": g.ids[g.vagent[v]], "sample": int(g.vsample[v])}
        if at is not None:
            op["at"] = [float(complex(at).real), float(complex(at).imag)]
        return op

    # -- moving a clip (ctrl-drag) ----------------------------------------------------------------
    def _begin_clip_drag(self, v):
        name = self.session.clip_of(v)
        self._clip_drag = {"vertex": v, "z": float(self.scene.z[v]), "clip": name,
                           "mask": self.session.clip_vertices(name),
                           "base": self.scene.positions.copy(), "by": 0j}
        self.scene.set_interactive(True, planes={int(self.graph.vsample[v])})

    def _clip_drag_to(self, x, y):
        d = self._clip_drag
        hit = self.ray_plane(x, y, d["z"])
        if hit is None:
            return
        d["by"] = hit - d["base"][d["vertex"]]
        z = d["base"].copy()
        z[d["mask"]] += d["by"]
        self.scene.update(z)                  # in place: no rebuild while moving
        self.message = f"moving clip {d['clip']} by ({d['by'].real:.2f}, {d['by'].imag:.2f}) m"
        self._show_info()
        self._render()

    def _end_clip_drag(self):
        d, self._clip_drag = self._clip_drag, None
        self.scene.set_interactive(False)
        by = d["by"]
        if by == 0:
            self.scene.update(d["base"])
            self._refresh()
            return
        try:
            self._structural([{"op": "move", "clip": d["clip"], "by": [by.real, by.imag]}],
                             f"moved clip {d['clip']} by ({by.real:.2f}, {by.imag:.2f}) m")
        except StvizError:
            self.scene.update(d["base"])
            raise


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

    def _gesture(self, fn, ops=()):
        """Run an edit made of several editor calls as one undo step, then re-solve;
        `ops` are the edits it adds to a scene's edit list."""
        depth = self.editor.history_depth
        try:
            fn()
            self.editor.solve()
        except StvizError:
            for _ in range(self.editor.history_depth - depth):
                self.editor.undo()
            self._redo.clear()
            self._resolve()
            raise
        n = self.editor.history_depth - depth
        if n:
            self._push_gesture(n, ops)
        self._resolve()

    def toggle_pin(self):
        """Pin the targets where they are now; if all are pinned already, unpin them."""
        vs = self._targets()
        ed = self.editor
        if all(ed.kind.get(v) == "pin" for v in vs):
            self._gesture(lambda: [ed.release(*self._ref(v)) for v in vs],
                          [self._op("release", v) for v in vs])
            self.message = f"unpinned {len(vs)}"
        else:
            pos = self.scene.positions
            todo = [v for v in vs if ed.kind.get(v) != "pin"]
            self._gesture(lambda: [ed.pin(*self._ref(v), at=(pos[v].real, pos[v].imag)) for v in todo],
                          [self._op("pin", v, pos[v]) for v in todo])
            self.message = f"pinned {len(vs)}"

    def release(self):
        vs = [v for v in self._targets() if v in self.editor.fixed]
        if vs:
            self._gesture(lambda: [self.editor.release(*self._ref(v)) for v in vs],
                          [self._op("release", v) for v in vs])
        self.message = f"released {len(vs)}"
        self._refresh()

    def undo(self):
        self._idle("undo")
        if not self._undo:
            self.message = "nothing to undo"
            self._resolve()
            return
        step = self._undo.pop()
        if step["kind"] == "state":
            self.session.set_state(step["before"])
            self.message = f"undone: {step['what']}"
            self._adopt_state()
        else:
            for _ in range(step["n"]):
                self.editor.undo()
            if step["ops"]:
                self.session.unrecord(step["ops"])
            self.message = "undone"
            self._resolve()
        self._redo.append(step)

    def redo(self):
        self._idle("redo")
        if not self._redo:
            self.message = "nothing to redo"
            self._resolve()
            return
        step = self._redo.pop()
        if step["kind"] == "state":
            self.session.set_state(step["after"])
            self.message = f"redone: {step['what']}"
            self._adopt_state()
        else:
            for _ in range(step["n"]):
                self.editor.redo()
            if step["ops"]:
                self.session.rerecord(step["ops"])
            self.message = "redone"
            self._resolve()
        self._undo.append(step)

    # -- composition (issue 4) and postprocess (issue 5): edits that change the graph ----------------
    def _need_session(self, what):
        if self.session is None:
            raise StvizError(f"{what} needs a TOML scene file (stviz view SCENE.toml); "
                             f"a trajectory file has no clips or edit list")
        return self.session

    def _idle(self, what):
        """Refuse `what` while a mouse gesture is under way (it holds the graph)."""
        if self._drag is not None or self._clip_drag is not None or self._box is not None:
            raise StvizError(f"{what}: finish the mouse gesture first")

    def _structural(self, ops, what, progress=None):
        """Apply composition / postprocess edits as one undo step and rebuild the scene."""
        ses = self.session
        self._idle(what)
        before = ses.state
        after = ses.apply(ops, progress=progress)
        ses.set_state(after)
        self._undo.append({"kind": "state", "before": before, "after": after, "what": what})
        self._redo.clear()
        self.message = what
        self._adopt_state()

    def _adopt_state(self):
        """Show the session's current state: its graph and editor, in a rebuilt scene."""
        from .scene import SceneBuilder
        ses = self.session
        self.editor = ses.editor
        self.graph = ses.graph
        old = self.scene
        opts = copy.copy(old.options)
        opts.time_scale = old.time_scale              # keep the stack's height per second
        opts.time = float(old.graph.times[old.sample])
        legend = old.actors.get("legend")
        opts.legend = False                           # the same legend: kept, not redrawn
        self.editor.solve()
        old.remove(keep=("legend",))
        self.scene = SceneBuilder(self.plotter, self.graph, self.editor.positions, ses.obstacles,
                                  opts, original=ses.original_positions())
        if legend is not None:
            self.scene.actors["legend"] = legend
            self.scene.options.legend = True
        self.picker.InitializePickList()
        self.picker.AddPickList(self.scene.actors["vertices"])
        self.picked = None
        self.selection.clear()
        g = self.graph
        if self._slider is not None:
            rep = self._slider.GetRepresentation()
            rep.SetMinimumValue(float(g.times[0]))
            rep.SetMaximumValue(float(g.times[-1]) if g.T > 1 else float(g.times[0]) + 1e-9)
            rep.SetValue(float(g.times[self.scene.sample]))
        self.renderer.ResetCameraClippingRange()
        self.scene.update(self.editor.positions)
        self._refresh()

    def _clip_of_target(self, what) -> str:
        ses = self._need_session(what)
        if self.picked is not None:
            return ses.clip_of(self.picked)
        names = ses.state.base.names
        if len(names) == 1:
            return names[0]
        raise StvizError(f"{what}: pick a vertex of the clip (left-click)")

    def split_group(self):
        """'k': the selection's individuals become a clip of their own (split_group)."""
        ses = self._need_session("split group")
        if not self.selection:
            raise StvizError("split group: select individuals first (shift-click, shift-drag, 'i')")
        g = self.graph
        clips = sorted({ses.clip_of(v) for v in self.selection})
        if len(clips) != 1:
            raise StvizError(f"split group: the selection spans clips {', '.join(clips)}; "
                             f"select individuals of one clip")
        name = clips[0]
        tids = list(dict.fromkeys(g.ids[g.vagent[v]] for v in sorted(self.selection)))
        agents = ses.local_ids(name, tids)
        self._structural([{"op": "split_group", "clip": name, "agents": agents}],
                         f"split {len(agents)} individuals off clip {name}")

    def split_time(self):
        """'K': split at the highlighted plane's frame: the picked vertex's clip, else
        every clip that plays across that frame."""
        ses = self._need_session("split in time")
        g = self.graph
        s = self.scene.sample
        frame = int(g.motion.frame0 + g.sample_frames[s])
        if self.picked is not None:
            names = [ses.clip_of(self.picked)]
        else:
            names = [c.name for c in ses.state.base.clips if c.start < frame < c.stop - 1]
            if not names:
                raise StvizError(f"split in time: no clip plays across frame {frame} "
                                 f"(plane {s}); move the slider inside a clip")
        self._structural([{"op": "split_time", "clip": n, "frame": frame} for n in names],
                         f"split {', '.join(names)} at frame {frame} (t = {g.times[s]:.2f} s)")

    def duplicate_clip(self):
        """'d': a copy of the picked vertex's clip, moved beside it (x + its width + a gap)."""
        name = self._clip_of_target("duplicate")
        ses = self.session
        tl = ses.state.base
        new = tl.fresh_name(f"{name}.copy")
        z = ses.timeline().clip(name).placed().positions[..., 0]
        width = float(np.nanmax(z) - np.nanmin(z))
        by = [width + DUPLICATE_GAP, 0.0]
        self._structural([{"op": "duplicate", "clip": name, "name": new},
                          {"op": "move", "clip": new, "by": by}],
                         f"duplicated clip {name} as {new}, {by[0]:.2f} m along x "
                         f"(ctrl-drag to move it)")

    def merge_clips(self):
        """'m': merge every clip of the timeline into one."""
        ses = self._need_session("merge")
        names = ses.state.base.names
        if len(names) < 2:
            raise StvizError("merge: the timeline has only one clip")
        self._structural([{"op": "merge", "clips": names}], f"merged {len(names)} clips")

    def stitch_clips(self):
        """'j': stitch the two clips of the selection (or the timeline's only two),
        the earlier one first."""
        ses = self._need_session("stitch")
        tl = ses.state.base
        names = sorted({ses.clip_of(v) for v in self.selection})
        if len(names) != 2:
            if self.selection or len(tl.names) != 2:
                raise StvizError("stitch: select vertices of exactly two clips "
                                 f"(the selection has {len(names)}; the timeline {len(tl.names)})")
            names = list(tl.names)
        pair = sorted(names, key=lambda n: (tl.clip(n).start, tl.clip(n).stop))
        self._structural([{"op": "stitch", "clips": pair}], f"stitched {pair[0]} and {pair[1]}")

    def run_postprocess(self, kind="collisions"):
        """'c' ('collisions') / 'w' ('postprocess'): §6 on the edited timeline with the
        scene's threshold and obstacles; progress in the overlay and on the terminal;
        Esc cancels (nothing changes)."""
        ses = self._need_session("the postprocess")
        self._idle(kind)
        what = {"collisions": "collision pass", "postprocess": "postprocess (collisions, "
                "time warp, resampling)", "timewarp": "time warp"}[kind]
        say = self._log or (lambda line: None)
        clock = {"start": time.perf_counter(), "render": 0.0, "log": 0.0}
        self._busy, self._cancel = True, False

        def progress(stage, it, info):
            now = time.perf_counter()
            if stage == "collisions":
                line = (f"{what}: pass {it}: {info['pairs']} pairs, {info['penetrations']} "
                        f"penetrations, violation {info['violation']:.3g} m")
            elif stage == "timewarp":
                line = f"{what}: time warp: duration {info['duration']:.2f} s"
            else:
                line = (f"{what}: resampled {info['frames']} frames, {info['pair_frames']} "
                        f"with a pair closer than the threshold")
            line += f"  ({now - clock['start']:.1f} s)"
            if now - clock["log"] >= PROGRESS_LOG_S or stage != "collisions":
                say(line)
                clock["log"] = now
            if now - clock["render"] >= PROGRESS_RENDER_S or it == 0:
                self.message = line + "   Esc: cancel"
                self._show_info()
                self._render()
                clock["render"] = now
            self.iren.ProcessEvents()             # lets Esc (and only Esc) through
            for hook in list(self.progress_hooks):
                hook(stage, it, info)
            return not self._cancel

        say(f"{what}: threshold {ses.scene.threshold:g} m, {len(ses.obstacles)} obstacles; "
            f"Esc in the window cancels")
        try:
            self._structural([{"op": kind}], what, progress=progress)
        except Cancelled:
            say(f"{what}: cancelled")
            raise
        finally:
            self._busy, self._cancel = False, False
        pr = ses.last_post
        col = pr.collisions
        rem = len(col.remaining)
        self.message = (f"{what}: {col.iterations} passes in {pr.timings['total_s']:.1f} s, "
                        + ("no collisions or penetrations left" if not rem else
                           f"{rem} contacts left ({col.reason})"))
        say(self.message)
        if rem:
            for line in col.report().splitlines()[1:6]:
                say(line)
        self._refresh()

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
            n = len(self.session.edits) if self.session is not None else len(self.editor.edits())
            self.message = f"saved {n} edits to {path}"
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
            clip = f"   clip {self.session.clip_of(v)}" if self.session is not None else ""
            lines.append(f"agent {g.ids[g.vagent[v]]}{clip}   plane {g.vsample[v]}   "
                         f"t = {g.times[g.vsample[v]]:.2f} s   ({p.real:.3f}, {p.imag:.3f}) m   {state}")
        n_fix = len(self.editor.fixed)
        clips = f"{len(self.session.state.base)} clips   " if self.session is not None else ""
        lines.append(f"{clips}{n_fix} constrained   {len(self.selection)} selected   {self.message}")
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

    from .scene_session import SceneSession

    check_backend(interactive=True)
    pl = pv.Plotter(window_size=window_size, title=f"stviz - {session.scene_path.name}")
    pl.disable_anti_aliasing()
    scene = SceneBuilder(pl, session.graph, session.editor.positions, session.obstacles,
                         SceneOptions(time_scale=time_scale, colour=colour),
                         original=session.original_positions())
    scene.camera("iso")
    EditorView(pl, scene, session.editor, save=session.save, title=session.scene_path.name,
               session=session if isinstance(session, SceneSession) else None)
    pl.show()
    return 0
