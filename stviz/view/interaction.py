"""The interactive editor on VTK: mouse, picking, the mouse ray, keys, playback.
What the keys do is stviz.view.commands (no VTK); this module turns events
into those commands and into drags, and redraws.

* Left-click a vertex: pick it.  Left-drag a vertex: it moves within its own
  time plane (the mouse ray, from the renderer's display-to-world transform,
  intersected with the plane z = z_t), in any camera (iso, top, side), and
  the crowd re-solves on every move through the editor's drag session.
  Dragging a selected vertex moves the whole selection by the same offset.
* Shift-click: add to / remove from the selection; shift-drag on empty space:
  box select.  Ctrl-drag a vertex: move its whole clip.
* Left-drag on empty space turns the camera (trackball), as do the other
  buttons and the wheel.  Hovering a vertex shows its individual's id.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np
from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
from vtkmodules.vtkRenderingCore import vtkAreaPicker, vtkPointPicker
from vtkmodules.util.numpy_support import vtk_to_numpy

from solver.errors import Cancelled, StvizError

from .commands import Commands, Selection
from .overlays import Overlays

DRAG_START_PIXELS = 3      # a press that moves less is a click, not a drag
GRAZING = 0.02             # rays closer than ~1 degree to a time plane do not drag in it
PROGRESS_RENDER_S = 0.1    # a running postprocess redraws its overlay at most this often
PROGRESS_LOG_S = 0.5       # ... and writes a terminal line at most this often
PLAY_TICK_MS = 40          # playback timer
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
COLOURS = ("individual", "group", "clip")


def _stderr(line: str) -> None:
    sys.stderr.write(f"stviz: {line}\n")
    sys.stderr.flush()


class _EditStyle(vtkInteractorStyleTrackballCamera):
    """Trackball camera whose left button and keys the view takes over.  An
    observer on a style replaces the style's own handler for that event, so the
    view decides per press whether to pick/drag or to hand the event back to
    the camera; VTK's own character keys (e, w, s, p, 3 ...) are off."""

    def __init__(self, view):
        super().__init__()
        self.AddObserver("LeftButtonPressEvent", view._on_press)
        self.AddObserver("LeftButtonReleaseEvent", view._on_release)
        self.AddObserver("MouseMoveEvent", view._on_move)
        self.AddObserver("CharEvent", lambda *_: None)


class EditorView:
    """Interactive editing of `session` (stviz.session.Session), drawn by `scene`
    (stviz.spacetime.SpaceTimeBuilder of session.graph) on `plotter`.

    After each drag move ``timing`` holds the last step's seconds ('solve',
    'update', 'render', 'total'; 'cpu': the process's CPU time of the step)
    and 'refactored' (the solver factored a new constraint set).  With `trace`
    (a file object), every event and the render it caused are logged as JSON
    lines {event, t_event, t_rendered, ms}.
    """

    def __init__(self, plotter, scene, session, slider=True, title=None, log=_stderr, trace=None):
        self.plotter, self.scene, self.session = plotter, scene, session
        self.cmd = Commands(session, Selection())
        self._log = log
        self._trace = trace
        self.progress_hooks: list = []
        self._busy = False
        self._cancel = False
        self._quit_warned = False
        self.closed = False
        self.iren = plotter.iren.interactor
        self.renderer = plotter.renderer
        # plain alpha blending: order-independent transparency costs a third of a
        # frame on a software rasteriser
        self.renderer.SetUseOIT(False)
        self.picker = vtkPointPicker()
        self.picker.SetTolerance(0.01)           # fraction of the window diagonal
        self.picker.PickFromListOn()
        self.picker.AddPickList(scene.actors["vertices"])
        self.style = _EditStyle(self)
        plotter.iren.style = self.style
        self.style.SetDefaultRenderer(self.renderer)
        self._press = None
        self._drag = None
        self._clip_drag = None
        self._box = None
        self._camera = False
        self._typing = None           # the id being typed after '/'
        self._hover = None
        self._playing = False
        self._speed = 1.0
        self._timer = None
        self._play_t = None
        self.timing: dict = {}
        self._slider = None
        self.overlays = Overlays(plotter, title, reserved_right=self._legend_width)
        self._make_room(scene)
        self._keys()
        if slider:
            self._add_slider()
        scene.update(self.shown_positions())
        self._refresh()

    STATUS_PX = 40              # the scene is framed above two status lines

    def _status_px(self) -> float:
        return min(self.STATUS_PX, 0.06 * self.plotter.window_size[1])

    def _make_room(self, scene):
        scene.bottom_px = self._status_px()
        scene.camera(scene.preset)

    def _legend_width(self) -> float:
        box = getattr(self.scene, "legend_box", None)
        return 0.0 if box is None else 1.0 - box[0]

    # -- what is edited ---------------------------------------------------------------
    @property
    def editor(self):
        return self.session.editor

    @property
    def graph(self):
        return self.session.graph

    @property
    def picked(self):
        return self.cmd.sel.picked

    @property
    def selection(self) -> set:
        return self.cmd.sel.vertices

    @property
    def message(self) -> str:
        return self.cmd.message

    @message.setter
    def message(self, text):
        self.cmd.message = text

    # -- time ------------------------------------------------------------------------------
    def _add_slider(self):
        g = self.graph
        if g.T < 2:
            return
        self._slider = self.plotter.add_slider_widget(
            lambda value: self._guard(self._slide, value), rng=[float(g.times[0]), float(g.times[-1])],
            value=float(g.times[self.scene.sample]), title="time (s)", pointa=(0.32, 0.93),
            pointb=(0.68, 0.93), style="modern", interaction_event="always", fmt="%.1f",
            title_height=0.02)
        self._slider.KeyPressActivationOff()          # VTK's 'i' would hide it

    def _slide(self, value):
        s = self.scene.set_time(value)
        self.message = f"plane {s + 1} of {self.graph.T}: t = {self.graph.times[s]:.2f} s"
        self._refresh()

    def step_time(self, delta: int):
        s = self.scene.set_sample(self.scene.sample + delta)
        self._sync_slider()
        self.message = f"plane {s + 1} of {self.graph.T}: t = {self.graph.times[s]:.2f} s"
        self._refresh()

    def _sync_slider(self):
        if self._slider is not None:
            self._slider.GetRepresentation().SetValue(float(self.scene.time))

    def toggle_play(self):
        """Play / pause: the highlighted moment moves through time at `speed`x."""
        self._playing = not self._playing
        if self._playing:
            g = self.graph
            if self.scene.time >= float(g.times[-1]) - 1e-9:
                self.scene.set_time_continuous(float(g.times[0]))
            self._play_t = time.perf_counter()
            if self._timer is None:
                self.iren.AddObserver("TimerEvent", self._on_timer)
            self._timer = self.iren.CreateRepeatingTimer(PLAY_TICK_MS)
        elif self._timer is not None:
            self.iren.DestroyTimer(self._timer)
        self.message = f"{'playing' if self._playing else 'paused'} at {self._speed:g}x"
        self._refresh()

    def play_step(self, seconds: float):
        """Advance playback by `seconds` of wall time (what the timer does)."""
        g = self.graph
        t = self.scene.time + seconds * self._speed
        if t >= float(g.times[-1]):
            t = float(g.times[-1])
            if self._playing:
                self.toggle_play()
        self.scene.set_time_continuous(t)
        self._sync_slider()
        self._refresh()

    def _on_timer(self, *_):
        if not self._playing:
            return
        now = time.perf_counter()
        dt, self._play_t = now - self._play_t, now
        self.play_step(dt)

    def change_speed(self, up: bool):
        k = int(np.argmin(np.abs(np.array(SPEEDS) - self._speed)))
        self._speed = SPEEDS[min(k + 1, len(SPEEDS) - 1) if up else max(k - 1, 0)]
        self.message = f"playback speed {self._speed:g}x"
        self._refresh()

    # -- keys -----------------------------------------------------------------------------
    def _keys(self):
        pos = lambda: self.scene.positions
        keys = {
            "p": lambda: self._run(self.cmd.toggle_pin, pos()),
            "x": lambda: self._run(self.cmd.release), "Delete": lambda: self._run(self.cmd.release),
            "z": lambda: self._run(self.cmd.undo), "y": lambda: self._run(self.cmd.redo),
            "Z": lambda: self._run(self.cmd.redo),
            "s": lambda: self._run(self.cmd.save),
            "i": lambda: self._run(self.cmd.select_individual),
            "l": lambda: self._run(self.cmd.select_plane),
            "bracketleft": lambda: self.step_time(-1), "bracketright": lambda: self.step_time(1),
            "space": self.toggle_play,
            "plus": lambda: self.change_speed(True), "equal": lambda: self.change_speed(True),
            "minus": lambda: self.change_speed(False),
            "o": lambda: self._toggle_show("original"), "e": lambda: self._toggle_show("edited"),
            "g": lambda: self._toggle("edges"), "t": lambda: self._toggle("planes"),
            "f": lambda: self._toggle("fade"),
            "C": self.cycle_colour,
            "r": lambda: self.set_camera("iso"),
            "1": lambda: self.set_camera("iso"), "2": lambda: self.set_camera("top"),
            "3": lambda: self.set_camera("side"), "4": lambda: self.set_camera("slice"),
            "5": lambda: self.set_camera("plan"),
            "h": self.toggle_help,
            "slash": self.start_find,
            "k": lambda: self._run(self.cmd.split_group),
            "K": lambda: self._run(self.cmd.split_time, self.scene.sample),
            "d": lambda: self._run(self.cmd.duplicate_clip),
            "m": lambda: self._run(self.cmd.merge_clips),
            "j": lambda: self._run(self.cmd.stitch_clips),
            "c": lambda: self.run_postprocess("collisions"),
            "w": lambda: self.run_postprocess("postprocess"),
            "q": self.quit,
        }
        self._bindings = keys
        # our keys only: pyvista's defaults (b box, v view, C cell picking, q
        # without asking, Up/Down zoom, +/- sizes) are replaced
        self.plotter.iren.clear_key_event_callbacks()
        self.iren.AddObserver("KeyPressEvent", self._on_key, 1.0)

    def _on_key(self, *_):
        sym = self.iren.GetKeySym()
        t0 = time.perf_counter()
        if sym not in ("q", "Escape"):
            self._quit_warned = False          # the warning holds for the next key only
        if sym == "Escape":
            self._escape()
        elif self._typing is not None:
            self._type(sym)
        elif self._busy:
            return
        elif sym in self._bindings:
            self._guard(self._bindings[sym])
        elif self._trace is None:
            return                              # not ours: nothing (traced, for the tests)
        self._traced(f"key {sym}", t0, **({"seen": self.seen()} if self._trace else {}))

    def _guard(self, fn, *args):
        """Run a handler; our errors become the status line, never an exception in VTK."""
        if self._busy:
            return
        try:
            fn(*args)
        except (StvizError, Cancelled) as e:
            self.message = f"{e}" if isinstance(e, Cancelled) else f"error: {e}"
            self._refresh()

    def _run(self, fn, *args):
        """A command of commands.py; rebuild the meshes if it changed the graph."""
        self._idle(fn.__name__.replace("_", " "))
        if fn(*args):
            self._adopt()
        else:
            self.scene.update(self.shown_positions())
            self._refresh()

    def _escape(self):
        if self._busy:
            self._cancel = True
            self.message = "cancelling ..."
        elif self._typing is not None:
            self._typing = None
            self.message = "find cancelled"
            self._refresh()
        elif self._quit_warned:                # "q (or Esc) again quits"
            self.quit()
        elif self.selection or self.picked is not None:
            self._guard(self.cmd.clear_selection)
            self._refresh()
        else:
            self.quit()

    def quit(self):
        """q / Esc: close the window; with unsaved edits, warn once first."""
        if not self.session.saved and self.session.can_undo and not self._quit_warned:
            self._quit_warned = True
            self.message = "unsaved edits: s saves; q (or Esc) again quits without saving"
            self._refresh()
            return
        self.closed = True
        if self._timer is not None:
            self.iren.DestroyTimer(self._timer)
        self.iren.TerminateApp()
        self.plotter.iren.terminate_app() if hasattr(self.plotter.iren, "terminate_app") else None

    # -- finding an individual --------------------------------------------------------------
    def start_find(self):
        self._typing = ""
        self.message = "find id: (type it, Enter; Esc cancels)"
        self._refresh()

    def _type(self, sym):
        if sym in ("Return", "KP_Enter"):
            text, self._typing = self._typing, None
            self._guard(self._find, text)
            return
        if sym == "BackSpace":
            self._typing = self._typing[:-1]
        else:
            ch = self.iren.GetKeyCode()
            if ch and ch.isprintable():
                self._typing += ch
        self.message = f"find id: {self._typing}"
        self._refresh()

    def _find(self, text):
        v = self.cmd.find(text)
        s = int(self.graph.vsample[v])
        self.scene.set_sample(s)
        self._sync_slider()
        self._refresh()

    # -- picking and the mouse ray -------------------------------------------------------------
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

    # -- mouse -----------------------------------------------------------------------------------
    def _on_press(self, *_):
        if self._busy:
            return
        t0 = time.perf_counter()
        self._quit_warned = False
        x, y = self.iren.GetEventPosition()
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
        if self._busy:
            return
        t0 = time.perf_counter()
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

    def _hover_at(self, x, y):
        v = self.pick(x, y)
        if v == self._hover:
            return
        self._hover = v
        self.scene.set_hover(v)
        self._show_info()
        self._render()

    def _on_release(self, *_):
        if self._busy:
            return
        t0 = time.perf_counter()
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
        self._traced("release", t0)

    # -- a drag gesture ------------------------------------------------------------------------------
    def _begin_drag(self, v):
        group = sorted(self.selection) if v in self.selection else [v]
        pos = self.scene.positions
        self._drag = {"vertex": v, "z": float(self.scene.z[v]), "group": group,
                      "base": {u: complex(pos[u]) for u in group}, "targets": {}}
        self.scene.set_interactive(True, planes={int(self.graph.vsample[u]) for u in group},
                                   agents={int(self.graph.vagent[u]) for u in group})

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
        self.scene.update(self.editor.positions)
        t2 = time.perf_counter()
        self._show_info()
        self._render()
        t3 = time.perf_counter()
        self.timing = {"solve": t1 - t0, "update": t2 - t1, "render": t3 - t2, "total": t3 - t0,
                       "cpu": time.process_time() - c0,
                       "refactored": bool(self.editor.stats.get("refactored")),
                       "state": self.editor.stats.get("state", "exact")}

    def _end_drag(self):
        d, self._drag = self._drag, None
        self.scene.set_interactive(False)
        if d["targets"]:
            background = self.session.state == "preview"
            self.session.end_drag(d["targets"], background=background)
            n = len(d["group"])
            self.message = f"dragged {n} " + ("vertices" if n > 1 else "vertex")
            if background:
                self._solve_exact_in_background()
        self.scene.update(self.editor.positions)
        self._refresh()

    def _solve_exact_in_background(self):
        """After a drag on a large graph: the exact solve in a worker thread while
        the window shows the preview (and stays responsive); a timer adopts the
        answer when it is ready, unless the constraints changed meanwhile."""
        import threading
        box = {}
        job = threading.Thread(target=lambda: box.setdefault("sol", self.session.exact_later()),
                               daemon=True)
        self._exact_job = (job, box, time.perf_counter())
        job.start()
        self.message += "; exact solve running"
        if getattr(self, "_exact_timer", None) is None:
            self.iren.AddObserver("TimerEvent", self._poll_exact)
            self._exact_timer = self.iren.CreateRepeatingTimer(100)

    def wait_exact(self, timeout=600.0) -> bool:
        """Wait for a background exact solve and adopt it (scripts and tests)."""
        job = getattr(self, "_exact_job", None)
        if job is None:
            return False
        job[0].join(timeout)
        return self._poll_exact()

    def _poll_exact(self, *_):
        job = getattr(self, "_exact_job", None)
        if job is None or job[0].is_alive():
            return False
        self._exact_job = None
        sol = job[1].get("sol")
        ok = sol is not None and self.session.adopt(sol)
        if ok and self._drag is None:
            self.scene.update(self.shown_positions())
            self.message = f"exact solve done in {time.perf_counter() - job[2]:.1f} s"
            self._refresh()
            self._traced("exact", job[2])
        return ok

    def _abort_drag(self):
        self._drag = None
        self._press = None
        self.session.abort_drag()
        self.scene.set_interactive(False)
        self.scene.update(self.editor.positions)
        self._refresh()

    # -- moving a clip (ctrl-drag) ------------------------------------------------------------------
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
        if d["by"] == 0:
            self.scene.update(d["base"])
            self._refresh()
            return
        try:
            self._run(self.cmd.move_clip, d["clip"], d["by"])
        except StvizError:
            self.scene.update(d["base"])
            raise

    # -- box selection --------------------------------------------------------------------------------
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
        inside = (np.einsum("kj,vj->vk", n, p) - np.sum(n * o, axis=1)).max(axis=1) <= 0
        return set(np.nonzero(inside)[0].tolist())

    def _end_box(self):
        box, self._box = self._box, None
        self.overlays.hide_band()
        new = self.box_select(*box)
        self.cmd.sel.vertices |= new
        self.message = f"box: {len(new)} vertices; {len(self.selection)} selected"
        self._refresh()

    # -- edits that change the graph ---------------------------------------------------------------
    def _idle(self, what):
        if self._drag is not None or self._clip_drag is not None or self._box is not None:
            raise StvizError(f"{what}: finish the mouse gesture first")

    def _adopt(self):
        """Show the session's current graph: rebuild the scene's meshes."""
        from stviz.spacetime import SpaceTimeBuilder
        ses = self.session
        old = self.scene
        opts = old.options.copy()
        opts.time_scale = old.time_scale              # keep the stack's height per second
        opts.time = float(old.time)
        old.remove()
        self.scene = SpaceTimeBuilder(self.plotter, ses.graph, self.editor.positions, ses.obstacles,
                                      opts, original=ses.original_positions(), clips=ses.clip_of)
        self.scene.bottom_px = self._status_px()
        self.picker.InitializePickList()
        self.picker.AddPickList(self.scene.actors["vertices"])
        self.cmd.sel.clear()
        g = self.graph
        if self._slider is not None:
            rep = self._slider.GetRepresentation()
            rep.SetMinimumValue(float(g.times[0]))
            rep.SetMaximumValue(float(g.times[-1]) if g.T > 1 else float(g.times[0]) + 1e-9)
            rep.SetValue(float(self.scene.time))
        self.renderer.ResetCameraClippingRange()
        self.scene.update(self.shown_positions())
        self._refresh()

    def run_postprocess(self, kind="collisions"):
        """'c' / 'w': §6 with progress in the overlay and on the terminal; Esc cancels."""
        self._idle(kind)
        say = self._log or (lambda line: None)
        clock = {"start": time.perf_counter(), "render": 0.0, "log": 0.0}
        self._busy, self._cancel = True, False

        def progress(stage, it, info):
            now = time.perf_counter()
            if stage == "collisions":
                line = (f"{kind}: pass {it}: {info['pairs']} pairs, {info['penetrations']} "
                        f"penetrations, violation {info['violation']:.3g} m")
            elif stage == "timewarp":
                line = f"{kind}: time warp: duration {info['duration']:.2f} s"
            else:
                line = (f"{kind}: resampled {info['frames']} frames, {info['pair_frames']} "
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

        say(f"{kind}: threshold {self.session.scene.threshold:g} m, {len(self.session.obstacles)} "
            f"obstacles; Esc in the window cancels")
        try:
            self.cmd.run_postprocess(kind, progress=progress)
        except Cancelled:
            say(f"{kind}: cancelled")
            raise
        finally:
            self._busy, self._cancel = False, False
        say(self.message)
        self.scene.update(self.shown_positions())
        self._refresh()

    # -- display options ------------------------------------------------------------------------------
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
        self.message = f"{name}: {'on' if getattr(self.scene.options, name) else 'off'}"
        self._refresh()

    def cycle_colour(self):
        k = COLOURS.index(self.scene.options.colour) if self.scene.options.colour in COLOURS else 0
        self.scene.set_colour(COLOURS[(k + 1) % len(COLOURS)])
        self.message = f"colour by {self.scene.options.colour}"
        self._refresh()

    def set_camera(self, preset):
        self.scene.camera(preset)
        self.message = f"camera: {preset}"
        self._refresh()

    def reset_view(self):
        self.set_camera("iso")

    def toggle_help(self):
        self.overlays.toggle_help()
        self._render()

    # -- redraw ------------------------------------------------------------------------------------------
    def shown_positions(self):
        """What the edited tubes show: the postprocess result when it is up to date,
        else the constraints' solve."""
        z = self.session.post_positions()
        return self.editor.positions if z is None else z

    def _markers(self):
        ed = self.editor
        self.scene.set_markers(pinned=ed.pinned(), dragged=ed.dragged(), selected=self.selection,
                               picked=self.picked)

    def _show_info(self):
        g, v, ses = self.graph, self.picked, self.session
        lines = []
        if v is not None:
            p = self.scene.positions[v]
            kind = "pinned" if v in set(self.editor.pinned()) else \
                "dragged" if v in set(self.editor.dragged()) else "free"
            lines.append(f"agent {g.ids[g.vagent[v]]}   clip {ses.clip_of(v)}   plane "
                         f"{g.vsample[v] + 1} of {g.T}   t = {g.times[g.vsample[v]]:.2f} s   "
                         f"({p.real:.2f}, {p.imag:.2f}) m   {kind}")
        if self._hover is not None and self._hover != v:
            h = self._hover
            lines.append(f"under the mouse: agent {g.ids[g.vagent[h]]} (plane {g.vsample[h] + 1})")
        state = self.editor.stats.get("state", "exact")
        post = "" if not ses.post else ("   postprocess: stale (c / w runs it)" if ses.stale
                                        else "   postprocess: up to date")
        nc = len(ses.clip_names)
        lines.append(f"{nc} clip{'s' if nc != 1 else ''}   {self.editor.n_constraints} constrained   "
                     f"{len(self.selection)} selected   solve: {state}{post}   {self.message}")
        self.overlays.set_info("\n".join(lines))

    def _refresh(self):
        self._markers()
        self._show_info()
        self._render()

    def _render(self):
        self.plotter.render_window.Render()

    def _traced(self, what, t0, **extra):
        """One trace line: the event, when its handler started and when its frame was
        rendered (wall clock, seconds since the epoch, comparable across processes)."""
        if self._trace is None:
            return
        t1 = time.perf_counter()
        wall = time.time()
        rec = {"event": what, "wall_event": wall - (t1 - t0), "wall_rendered": wall,
               "ms": round(1000 * (t1 - t0), 3), "state": self.editor.stats.get("state", "exact")}
        if what == "drag" and self.timing:
            rec.update({k: round(1000 * v, 3) for k, v in self.timing.items()
                        if k in ("solve", "update", "render")})
        rec.update(extra)
        self._trace.write(json.dumps(rec) + "\n")
        self._trace.flush()

    def seen(self) -> dict:
        """What a key could have changed behind our back (VTK's own key handlers):
        the slider shown, how actors are drawn (wireframe / surface / points),
        stereo, the interactor style, the camera; and what is edited."""
        cam = self.renderer.GetActiveCamera()
        reps = sorted({int(a.GetProperty().GetRepresentation()) for a in self.renderer.GetActors()
                       if a.GetVisibility()})
        return {"slider": None if self._slider is None else bool(self._slider.GetEnabled()),
                "representations": reps,
                "stereo": bool(self.plotter.render_window.GetStereoRender()),
                "style": type(self.iren.GetInteractorStyle()).__name__,
                "camera": [round(float(x), 6) for x in cam.GetPosition() + cam.GetFocalPoint()],
                "props": int(self.renderer.GetViewProps().GetNumberOfItems()),
                "clips": list(self.session.clip_names),
                "constraints": int(len(self.session.layer)),
                "closed": self.closed, "message": self.message}

    def trace_ready(self):
        """Trace line 'ready': the window size and where (window pixels, origin top
        left, as X and xdotool count) some vertices are drawn: every constrained
        one and a few free ones, so a driver can press on them."""
        w, h = self.plotter.window_size
        g = self.graph
        held = sorted(self.editor.constrained())
        free = [v for v in np.linspace(0, g.V - 1, 12).astype(int) if v not in set(held)]
        probe = {}
        for v in held[:50] + free:
            p = self.scene.meshes["vertices"].points[v]
            self.renderer.SetWorldPoint(float(p[0]), float(p[1]), float(p[2]), 1.0)
            self.renderer.WorldToDisplay()
            x, y, _ = self.renderer.GetDisplayPoint()
            if 0 <= x < w and 0 <= y < h and self.pick(int(round(x)), int(round(y))) == v:
                probe[int(v)] = [int(round(x)), int(h - 1 - round(y))]
        self._traced("ready", time.perf_counter(), window=[w, h], probe=probe,
                     held=[int(v) for v in held])
