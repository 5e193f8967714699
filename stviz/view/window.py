"""The interactive editor window on VTK, as wiring: it takes the mouse and keys
from VTK and hands them to its parts, each a module of stviz.view --
picking (the vertex under the mouse, the mouse ray), gestures (drags, clip
moves, box selection), keys, playback, display, status and trace.  What the
keys do is stviz.view.commands (no VTK); the background exact solve is
stviz.app.jobs.  The window talks to the session (stviz.app.session), never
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
"""
from __future__ import annotations

import sys
import time

from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
from vtkmodules.vtkRenderingCore import vtkPointPicker

from solver.errors import Cancelled, StvizError
from stviz.app.jobs import ExactSolve

from .commands import Commands, Selection
from .display import Display
from .gestures import Gestures
from .keys import Keys
from .overlays import Overlays
from .picking import Picking
from .playback import Playback
from .status import Status
from .trace import Trace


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


class EditorView(Picking, Gestures, Keys, Playback, Display, Status, Trace):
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
        self.cmd = Commands(session, Selection())
        self.exact = ExactSolve(session)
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
        if slider:
            self._add_slider()
        builder.update(self.shown_positions())
        self._refresh()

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
        if fn(*args):
            self._rebuild()
        else:
            self.builder.update(self.shown_positions())
            self._refresh()

    # -- the background exact solve (stviz.app.jobs owns its thread) ----------------------
    def _solve_exact_in_background(self):
        """After a drag on a large graph: the exact solve in a worker thread while
        the window shows the preview (and stays responsive); a timer adopts the
        answer when it is ready, unless the constraints changed meanwhile."""
        self.exact.start()
        self.message += "; exact solve running"
        if getattr(self, "_exact_timer", None) is None:
            self.iren.AddObserver("TimerEvent", self._poll_exact)
            self._exact_timer = self.iren.CreateRepeatingTimer(100)

    def wait_exact(self, timeout=600.0) -> bool:
        """Wait for a background exact solve and adopt it (scripts and tests)."""
        return self._shown(self.exact.wait(timeout))

    def _poll_exact(self, *_):
        return self._shown(self.exact.poll())

    def _shown(self, outcome) -> bool:
        """Show what a finished background solve gave; True when it was adopted."""
        if outcome == "failed":
            self.message = f"exact solve failed: {self.exact.error}"
            self._refresh()
        if outcome != "adopted":
            return False
        if self._drag is None:
            self.builder.update(self.shown_positions())
            self.message = f"exact solve done in {time.perf_counter() - self.exact.started:.1f} s"
            self._refresh()
            self._traced("exact", self.exact.started)
        return True

