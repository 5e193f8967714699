"""The editor's page: a trame app whose space-time view is rendered on the
server (trame-pyvista's PyVistaRemoteView of an off-screen plotter) and
edited by the desktop window's own parts (stviz.view.EditorView): the
browser's mouse events reach the view's interactor style on the server, so
picking, the drag in the vertex's plane, box selection and the level of
detail while dragging are the window's code.  Only the transport differs:
the toolbar, the constraint list and the status line are trame widgets
calling the same stviz.view.commands on the same stviz.app.session.Session;
the download, the rules panel and the plan playback are download.py,
rules.py and plan.py.

Every handler runs on the server's one event loop, so the changes of two tabs
are serialized; both tabs show the one view.
"""
from __future__ import annotations

import asyncio
import time

from solver.errors import Cancelled, StvizError
from stviz.view.window import EditorView

from . import layout
from .download import FORMATS, download_for, file_name
from .frames import ENCODE_WAIT_S, Delivery, DragFrames  # noqa: F401
from .layout import PRESETS
from .plan import plan_data
from .rules import LiveRules, state_key

POLL_S = 0.1                       # the background exact solve and playback are polled this often
# During a drag the footer's state (status, picked vertex) goes to the page this
# long after a move (the latest values then; at most this often), and at the
# release: each state message makes the page re-render its footer before it can
# show the next frame (5 ms of battlefield's 6 600-vertex drag, measured in
# Chromium: 17 -> 12 ms from the frame's arrival to its showing)
DRAG_STATE_S = 0.25


class PageView(EditorView):
    """EditorView whose frames go to the page: a render also pushes the image
    to every tab (trame-vtk renders and encodes it)."""

    push = None                    # set by Page: push the current frame to the page
    _render_ms = 0.0               # rendering (and sending) since the last trace line

    def _render(self):
        t = time.perf_counter()
        if self.push is not None:
            self.push()
        else:
            super()._render()
        self._render_ms += 1000 * (time.perf_counter() - t)

    # -- drag moves, coalesced: the browser sends every mouse move without waiting for
    # the last one's frame; a move only notes where the mouse is, and the loop draws
    # the latest once it is free (the moves that came in meanwhile are skipped)
    _pending = None                # (x, y, t0, moves): the latest move not drawn yet
    _skip_trace = False
    defer = None                   # set by Page: call fn soon on the server's loop
    hold = None                    # set by Page: this event's frame is handled (no re-render)

    def _drag_to(self, x, y):
        if self.defer is None:
            return super()._drag_to(x, y)
        first = self._pending is None
        moves = 1 if first else self._pending[3] + 1
        self._pending = (x, y, time.perf_counter(), moves)
        self._skip_trace = True
        self.hold()
        if first:
            self.defer(self._draw_pending)

    def _draw_pending(self):
        p, self._pending = self._pending, None
        if p is None or self._drag is None:
            return
        x, y, t0, moves = p
        self._guard(super()._drag_to, x, y)
        self._skip_trace = False
        self._traced("drag", t0, moves=moves, cpu=round(1000 * self.timing.get("cpu", 0.0), 3))

    end_frames = None              # set by Page: the drag's frames are over (stviz.serve.frames)
    on_gesture = None              # set by Page: a mouse button is down (the rules' worker waits)

    def _gesturing(self):
        if self.on_gesture is not None:
            self.on_gesture()

    def _on_press(self, *args):
        self._gesturing()
        super()._on_press(*args)

    def _on_move(self, *args):
        if self._press is not None or self._box is not None or self._camera or self._drag is not None:
            self._gesturing()
        super()._on_move(*args)

    def _on_release(self, *args):
        if self._pending is not None:      # the last move is drawn, and its targets kept
            self._draw_pending()
        if self.end_frames is not None:
            self.end_frames()
        self._gesturing()
        super()._on_release(*args)

    def _traced(self, what, t0, **extra):
        """The window's trace line, with the event's render time ('render', ms) on
        every line (a drag's comes from its timing); a drag move's line when it is
        drawn ('moves': how many moves it answers)."""
        if what == "drag" and self._skip_trace:
            self._skip_trace = False
            return
        if what != "drag":
            extra.setdefault("render", round(self._render_ms, 3))
        self._render_ms = 0.0
        super()._traced(what, t0, **extra)

    def _show_info(self):
        """The window's status lines, shown once: in the page's footer, not in the view."""
        super()._show_info()
        self.overlays.info.SetVisibility(False)

    # the window's timers (playback, the background solve) are the page's loop here
    def _solve_exact_in_background(self):
        self.exact.start()
        self.message += "; exact solve running"

    def _play_timer(self, on):
        pass                        # tick() is polled by the server's loop

    def _ensure_timer(self):
        pass                        # the jobs' poll is tick(), from the server's loop

    def tick(self):
        """What the window's timers do: adopt a finished exact solve, take the work
        ahead (stviz.view.ahead), advance playback."""
        self._poll_jobs()
        if self._playing:
            now = time.perf_counter()
            dt, self._play_t = now - self._play_t, now
            self.play_step(dt)

    def quit(self):                # the page never closes the server
        self.message = "close the tab (the server keeps the session until Ctrl-C)"
        self._refresh()


class Page(Delivery):
    """The trame app on `session`: `server` (a trame Server, not started),
    `view` (the PageView), `plotter`.  `trace`: a file object for the trace
    lines (stviz.view.trace), `log`: where terminal lines go."""

    def __init__(self, session, size=(960, 640), time_scale=None, colour="individual",
                 trace=None, log=None, name=None):
        import pyvista as pv
        from trame.app import get_server

        from stviz.backend import check_backend
        from stviz.spacetime import DrawOptions, SpaceTimeBuilder

        check_backend(interactive=False)
        self.session = session
        self.trace = trace
        self.title = name or (session.save_path.name if session.save_path is not None
                              else session.scene.name)
        self.server = get_server(f"stviz-{id(self):x}", client_type="vue3")
        self.server.hot_reload = False
        self.plotter = pv.Plotter(off_screen=True, window_size=list(size))
        self.plotter.disable_anti_aliasing()
        builder = SpaceTimeBuilder(self.plotter, session.graph, session.positions, session.obstacles,
                                   DrawOptions(time_scale=time_scale, colour=colour,
                                               body_radius=session.scene.threshold / 2),
                                   original=session.original_positions(), clips=session.clip_of)
        builder.camera("iso")
        self.view = PageView(self.plotter, builder, session, slider=False, title=self.title,
                             log=log, trace=trace)
        self._ready = False
        self.rules = LiveRules(session)
        self._plan_key = None
        self._ui()
        self.frames = DragFrames(self.plotter.render_window, self._still_props)
        self.view.push = self._push
        self.view.end_frames = self.frames.reset
        self.view.on_gesture = self.rules.pause
        self.view.defer = lambda fn: asyncio.get_event_loop().call_soon(fn)
        self.view.hold = self._hold
        self.server.controller.on_server_ready.add(self._start_ticks)

    # -- the frames -----------------------------------------------------------------------
    def _push(self):
        """After a change: the status into the page's state; the frame to the tabs
        (a drag move's frame first, so the page shows it before it updates the footer)."""
        if self._gesture() and self.server.protocol is not None and self._push_now():
            self._drag_state()
            return
        self._sync_state()
        if self.server.protocol is None:
            self.plotter.render_window.Render()
        elif not self._push_now():
            self.remote.update()

    _state_later = None            # the pending trailing update (an asyncio handle)

    def _drag_state(self):
        """The footer's state during a drag: DRAG_STATE_S after a move, with the
        latest values then (one pending update at a time), so it never goes out
        beside a move's frame when the moves pause, and at most that often."""
        if self._state_later is not None:
            return

        def later():
            self._state_later = None
            self._sync_state()
        self._state_later = asyncio.get_event_loop().call_later(DRAG_STATE_S, later)

    def _still_props(self):
        """What a drag does not change (stviz.serve.frames): (3D parts, 2D parts)."""
        a, ov = self.view.builder.actors, self.view.overlays
        return ([a.get(n) for n in ("axes", "flat_axes", "original", "motion_edges")],
                [a.get(n) for n in ("legend", "time_label", "flat_labels")] + [ov.hint, ov.help])

    def _gesture(self) -> bool:
        v = self.view
        return v._drag is not None or v._clip_drag is not None

    def _sync_state(self):
        v, ses = self.view, self.session
        st = self.server.state
        with st:
            st.status = self.status_line()
            st.message = v.message
            if v._drag is None and v._clip_drag is None:  # not per drag move: the list
                rows = self.constraint_rows()             # (the dragged vertex's target) is
                if rows != getattr(self, "_rows", None):  # sent on release; a long list costs
                    self._rows = rows                     # the page a re-render of its own
                    st.constraints = rows
            st.can_undo = bool(ses.can_undo)
            st.can_redo = bool(getattr(ses, "can_redo", True))
            st.playing = bool(v._playing)
            st.speed = v._speed
            st.time = float(v.builder.time)
            st.plane = int(v.builder.sample)
            st.saved = bool(ses.saved)
            st.colour = v.builder.options.colour
            st.detail = "\n".join(v.overlays.text.split("\n")[:-1])   # the picked vertex, the hover
            st.downloads = [{"suffix": k, "label": lab, "name": file_name(ses, k), "mime": mime}
                            for k, (lab, mime) in FORMATS.items()]

    def status_line(self) -> str:
        return layout.status_line(self.view, self.session)

    def constraint_rows(self) -> list[dict]:
        return layout.constraint_rows(self.session)

    # -- what the page asks -----------------------------------------------------------------
    def _do(self, what, *args):
        """A page action, as the window's keys run them (errors become the status line)."""
        t0 = time.perf_counter()
        self.rules.pause()
        v = self.view
        try:
            if what == "camera":
                v.set_camera(str(args[0]) if args and args[0] in PRESETS else "iso")
            elif what == "play":
                v.toggle_play()
            elif what == "speed":
                v.change_speed(bool(args and args[0]))
            elif what == "step":
                v.step_time(1 if args and args[0] > 0 else -1)
            elif what == "colour":
                v.cycle_colour()
            elif what == "undo":
                v._run(v.cmd.undo)
            elif what == "redo":
                v._run(v.cmd.redo)
            elif what == "pin":
                v._run(v.cmd.toggle_pin, v.builder.positions)
            elif what == "release":
                v._run(v.cmd.release)
            elif what == "save":
                v._run(v.cmd.save)
            elif what == "postprocess":
                v.run_postprocess("collisions")
            else:
                return
        except (StvizError, Cancelled) as e:
            v.message = f"error: {e}"
            v._refresh()
        v._traced(what, t0)

    def _release_row(self, vertex):
        v = self.view
        try:
            vertex = int(vertex)
        except (TypeError, ValueError):
            return
        if vertex not in self.session.constrained():
            return
        v.cmd.sel.clear()
        v.cmd.sel.picked = vertex
        self._do("release")

    def _select_row(self, vertex):
        try:
            vertex = int(vertex)
        except (TypeError, ValueError):
            return
        if not 0 <= vertex < self.session.graph.V:
            return
        v = self.view
        v.cmd.sel.picked = vertex
        v.builder.set_sample(int(self.session.graph.vsample[vertex]))
        v._refresh()

    def _slide(self, value):
        try:
            value = float(value)
        except (TypeError, ValueError):
            return
        if abs(value - float(self.view.builder.time)) > 1e-9:
            self.rules.pause()
            self.view._guard(self.view._slide, value)

    #: the browser's key names that are not VTK's key symbols
    KEYSYMS = {" ": "space", "[": "bracketleft", "]": "bracketright", "+": "plus", "=": "equal",
               "-": "minus", "/": "slash", "Enter": "Return", "Backspace": "BackSpace",
               "Delete": "Delete", "Escape": "Escape"}

    def _key(self, key):
        """A key the page's script passed on: the window's own key handler (its
        bindings, Escape, typing an id after '/'), as VTK would call it."""
        key = str(key)
        self.rules.pause()
        sym = self.KEYSYMS.get(key, key)
        if len(sym) != 1 and sym not in self.KEYSYMS.values():
            return                              # arrows, F-keys ...: not the window's
        v = self.view
        v.iren.SetKeySym(sym)
        v.iren.SetKeyCode(key if len(key) == 1 else "\0")
        v._on_key()

    def _page_ready(self, rect=None, dpr=1.0, **_):
        """The page drew the view: the trace's 'ready' line, where the view element
        is in page pixels and where some vertices are drawn in it."""
        if self.trace is None or self._ready or not rect:
            return
        self._ready = True
        left, top, width, height = (float(x) for x in rect)
        w, h = self.plotter.window_size
        # the page's y, down from the view's top, is VTK's h - y; the window's
        # probe (as X counts) h - 1 - y
        probe = {v: [round(left + x * width / w, 1), round(top + (y + 1) * height / h, 1)]
                 for v, (x, y) in self.view.probe().items()}
        self.view._traced("ready", time.perf_counter(), view=[left, top, width, height],
                          window=[w, h], probe=probe, held=[int(v) for v in sorted(self.session.constrained())])

    def _idle(self) -> bool:
        v = self.view
        return (v._press is None and v._drag is None and v._box is None and v._clip_drag is None
                and not v._busy and not v._playing)

    def _live_panels(self):
        """The rules panel and the plan playback's data, after a change has settled
        (the rules at any size: their measurement gives way to the page's events)."""
        idle = self._idle()
        st = self.server.state
        new = self.rules.poll(idle)
        if new or st.rules_busy != self.rules.busy:
            with st:
                st.rules = self.rules.rows
                st.rules_busy = self.rules.busy
                st.rules_error = self.rules.error or ""
        if idle:
            key = state_key(self.session)
            if key != self._plan_key:
                self._plan_key = key
                with st:
                    st.plan = plan_data(self.session, self.view.shown_positions())

    def _download(self, suffix):
        data = download_for(self.view, self.session, suffix)
        self._sync_state()
        return data

    def _start_ticks(self, **_):
        async def loop():
            size, resized = None, False
            while True:
                await asyncio.sleep(POLL_S)
                v = self.view
                try:
                    v.tick()
                    self._live_panels()
                    # the window back at full size after a gesture's half-size frames:
                    # the status lines wrapped again for it, and the full frame sent
                    now = tuple(self.plotter.window_size)
                    resized, size = resized or now != size, now
                    if resized and v._press is None and v._drag is None and v._box is None:
                        resized = False
                        v._refresh()
                except Exception as e:                 # never kill the loop
                    v.message = f"error: {e}"
        self._tick_task = asyncio.get_event_loop().create_task(loop())

    def _ui(self):
        ctrl, st = self.server.controller, self.server.state
        st.trame__title = f"stviz - {self.title}"
        self._sync_state()
        ctrl.act = self._do
        ctrl.release_row, ctrl.select_row = self._release_row, self._select_row
        self.server.trigger("key")(self._key)
        self.server.trigger("page_ready")(self._page_ready)
        self.server.trigger("download")(self._download)
        st.rules, st.rules_busy, st.rules_error = [], True, ""
        st.plan = plan_data(self.session, self.view.shown_positions())
        st.plan_all = False                  # the plan canvas follows the crowd ('all': everything)
        self._plan_key = state_key(self.session)
        ctrl.slide = self._slide
        layout.build(self)
