"""The interactive editor window on VTK, as wiring: it takes the mouse and keys
from VTK and hands them to its parts, each a module of stviz.view --
picking (the vertex under the mouse, the mouse ray), gestures (drags, clip
moves, box selection), keys, playback, display, status and trace.  What the
keys do is stviz.view.commands (no VTK); the background exact solve is
stviz.app.jobs, and what the worker prepares ahead (the graph's solver parts
at opening, a drag at a press) stviz.view.ahead.  The window talks to the session (stviz.app.session), never
to the solver's editor.

* Left-click a vertex: pick it.  Left-drag a vertex: it moves within its own
  time plane (the mouse ray, from the renderer's display-to-world transform,
  intersected with the plane z = z_t), in any camera (iso, top, side), and
  the crowd re-solves on every move through the editor's drag session.
  Dragging a selected vertex moves the whole selection by the same offset.
* Shift-click: add to / remove from the selection; shift-drag on empty space:
  box select.  Ctrl-drag a vertex: move its whole clip.
* Left-drag on empty space turns the camera (trackball), as do the other
  buttons and the wheel.  Hovering a vertex shows its individual's id.
* 'a' draws a path (guide curve) by clicks; its handles stay draggable
  (stviz.view.pathtool).
"""
from __future__ import annotations

import sys
import time

from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
from vtkmodules.vtkRenderingCore import vtkPointPicker

from solver.errors import Cancelled, StvizError
from stviz.app.jobs import Ahead, ExactSolve

from .ahead import AheadView

from .commands import Commands, Selection
from .display import Display
from .edges import EdgeTools
from .gestures import Gestures
from .keys import Keys
from .pathtool import PathTool
from .overlays import Overlays
from .picking import Picking
from .playback import Playback
from .reach import ReachView
from .status import Status
from .trace import Trace


# The background exact solve and the interpreter lock (stviz.app.jobs): every
# POLL_MS the window's timer waits on the job for YIELD_IDLE_S (the worker runs
# meanwhile), or only YIELD_BUSY_S while the person has moved the mouse or
# pressed a key within the last BUSY_S, or while playback runs.  On X the wait
# ends as soon as an event comes in on the window's connection.
POLL_MS = 100
YIELD_IDLE_S = 0.095
YIELD_BUSY_S = 0.015
BUSY_S = 0.3
PROGRESS_S = 1.0            # the running solve's progress redraws the status at most this often,
PROGRESS_SHARE = 0.1        # ... and takes at most this share of the time (a frame of a large
                            # crowd on a software rasteriser takes seconds, holding the lock)


def _x_connection(render_window):
    """The file descriptor of the window's X connection (input on it means an
    event is coming), or None where there is none (not X, no libX11)."""
    try:
        import ctypes
        import ctypes.util
        ptr = render_window.GetGenericDisplayId()          # '_00005581ab12c0_p_void'
        if not isinstance(ptr, str) or not ptr.startswith("_"):
            return None
        addr = int(ptr[1:].split("_")[0], 16)
        if not addr:
            return None
        x11 = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
        x11.XConnectionNumber.argtypes = [ctypes.c_void_p]
        x11.XConnectionNumber.restype = ctypes.c_int
        fd = int(x11.XConnectionNumber(ctypes.c_void_p(addr)))
        return fd if fd >= 0 else None
    except (AttributeError, OSError, ValueError, TypeError):
        return None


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


class EditorView(AheadView, Picking, Gestures, Keys, PathTool, Playback, Display, Status, Trace, ReachView,
                 EdgeTools):
    """Interactive editing of `session` (stviz.app.session.Session), drawn by
    `builder` (stviz.spacetime.SpaceTimeBuilder of session.graph) on `plotter`.

    After each drag move ``timing`` holds the last step's seconds ('solve',
    'update', 'render', 'total'; 'cpu': the process's CPU time of the step)
    and 'refactored' (the solver factored a new constraint set).  With `trace`
    (a file object), every event and the render it caused are logged as JSON
    lines {event, t_event, t_rendered, ms}.
    """

    def __init__(self, plotter, builder, session, slider=True, title=None, log=_stderr, trace=None):
        self.plotter, self.builder, self.session = plotter, builder, session
        session.background = True         # large graphs: new structures solve in the worker
        self.cmd = Commands(session, Selection())
        self.exact = ExactSolve(session)
        self.ahead = Ahead()              # work ahead in the worker (stviz.view.ahead)
        self._exact_timer = None
        self._xfd = False                 # the X connection's descriptor (None: none), found once
        self._input_t = 0.0               # when the person last moved the mouse or pressed a key
        self._progress_t = 0.0            # the last progress line traced
        self._progress_drawn = 0.0        # ... and drawn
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
        self.picker.AddPickList(builder.actors["vertices"])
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
        self._make_room(builder)
        self._keys()
        self._add_reach()
        self._prune_slider = None
        if slider:
            self._add_slider()
            self._add_prune_slider()
        builder.update(self.shown_positions())
        self._refresh()
        self._ahead_graph()               # large graphs: the per-graph parts, in the worker

    STATUS_PX = 40              # the scene is framed above two status lines

    def _status_px(self) -> float:
        return min(self.STATUS_PX, 0.06 * self.plotter.window_size[1])

    def _make_room(self, builder):
        builder.bottom_px = self._status_px()
        builder.camera(builder.preset)

    def _legend_width(self) -> float:
        box = getattr(self.builder, "legend_box", None)
        return 0.0 if box is None else 1.0 - box[0]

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
        changed = fn(*args)
        self._exact_if_needed(render=False)         # drawn just below
        if changed:
            self._rebuild()
        else:
            self.builder.update(self.shown_positions())
            self._refresh()
        if changed:
            self._ahead_graph()                     # a new graph: its parts, in the worker

    # -- the background exact solve (stviz.app.jobs owns its thread) ----------------------
    def _solve_exact_in_background(self, render=True):
        """On a large graph, after a drag or a change of constraints: the exact solve
        (and a new structure's preparation) in a worker thread while the window
        shows the preview or the last solve and stays responsive; a timer hands
        the worker the interpreter lock, shows its progress and adopts the
        answer when it is ready, unless the constraints changed meanwhile."""
        self.exact.start()
        self.message += "; exact solve running"
        self._progress_t = self._progress_drawn = time.perf_counter()
        self._ensure_timer()
        if render:
            self._show_info()
            self._render()

    def _exact_if_needed(self, render=True):
        """Start the background exact solve when what is shown is not the exact
        answer of the constraints and no job already solves them (not during a
        mouse gesture: its release starts it)."""
        if self._drag is not None or self._clip_drag is not None:
            return
        if self.session.needs_exact and not self.exact.current:
            self._solve_exact_in_background(render)

    def _input(self):
        self._input_t = time.perf_counter()

    def wait_exact(self, timeout=600.0) -> bool:
        """Wait for a background exact solve and adopt it (scripts and tests)."""
        return self._shown(self.exact.wait(timeout))

    def _ensure_timer(self):
        """The poll timer of the background jobs (the exact solve, the work ahead)."""
        if self._exact_timer is None:
            self.iren.AddObserver("TimerEvent", self._poll_jobs)
            self._exact_timer = self.iren.CreateRepeatingTimer(POLL_MS)

    def _wake_fd(self):
        if self._xfd is False:
            self._xfd = _x_connection(self.plotter.render_window) \
                if not self.plotter.off_screen else None
        return self._xfd

    def _busy_now(self) -> bool:
        return self._playing or time.perf_counter() - self._input_t < BUSY_S

    def _poll_jobs(self, *_):
        """The poll timer: the exact solve first; the work ahead when none runs."""
        if self.exact.running:
            self._poll_exact()
        if not self.exact.running:
            self._poll_ahead(self._busy_now())
        return False                              # (VTK reads an observer's answer as an int)

    def _poll_exact(self, *_):
        if not self.exact.running:
            return False
        busy = self._busy_now()
        self.exact.yield_to_worker(YIELD_BUSY_S if busy else YIELD_IDLE_S, wake_fd=self._wake_fd())
        outcome = self.exact.poll()
        if outcome is None:
            now = time.perf_counter()
            p = self.exact.progress
            if p is not None and now - self._progress_t >= PROGRESS_S:
                self._progress_t = now
                self._traced("exact progress", now, step=p["step"], iteration=p["iteration"],
                             residual=p["residual"], seconds=round(p["seconds"], 3))
                every = max(PROGRESS_S, getattr(self, "render_s", 0.0) / PROGRESS_SHARE)
                if now - self._progress_drawn >= every:
                    self._progress_drawn = now
                    self._show_info()
                    self._render()
            return False
        return self._shown(outcome)

    def _shown(self, outcome) -> bool:
        """Show what a finished background solve gave; True when it was adopted."""
        if outcome == "failed":
            self.message = f"exact solve failed: {self.exact.error}"
            self._refresh()
            self._traced("exact failed", time.perf_counter(), error=str(self.exact.error))
        if outcome == "stale":
            self._exact_if_needed()
        if outcome != "adopted":
            return False
        if self._drag is None:
            self.builder.update(self.shown_positions())
            took = time.perf_counter() - self.exact.started
            stats = self.session.solve_stats
            if self.session.state == "unconverged":
                self.message = f"exact solve stopped early after {took:.1f} s (r = {stats.residual:.1e})"
            else:
                self.message = f"exact solve done in {took:.1f} s"
            self._refresh()
            self._traced("exact", self.exact.started, iterations=stats.iterations,
                         residual=stats.residual)
        return True
