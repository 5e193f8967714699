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

from .download import FORMATS, file_name, motion_bytes
from .plan import plan_data
from .rules import LiveRules, state_key

VIEW_CLASS = "stviz-view"          # the view element's class (the page's script finds it)
PRESETS = ("iso", "top", "side", "slice", "plan")
#: the drag's frames: half the pixels each way, a coarser JPEG; the full frame on release
INTERACTIVE_RATIO = 0.5
INTERACTIVE_QUALITY = 50
STILL_QUALITY = 90
ENCODE_WAIT_S = 0.5                # at most this long for trame-vtk's JPEG of a frame
POLL_S = 0.1                       # the background exact solve and playback are polled this often
RULES_AUTO_MAX = 20_000            # graph vertices up to which the rules are measured after each
                                   # change (beyond: on request; measuring holds the interpreter
                                   # for seconds, which a drag meanwhile would wait for)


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
        self._traced("drag", t0, moves=moves)

    def _on_release(self, *args):
        if self._pending is not None:      # the last move is drawn, and its targets kept
            self._draw_pending()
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

    def tick(self):
        """What the window's timers do: adopt a finished exact solve, advance playback."""
        self._poll_exact()
        if self._playing:
            now = time.perf_counter()
            dt, self._play_t = now - self._play_t, now
            self.play_step(dt)

    def quit(self):                # the page never closes the server
        self.message = "close the tab (the server keeps the session until Ctrl-C)"
        self._refresh()


class Page:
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
        self.rules_auto = session.graph.V <= RULES_AUTO_MAX
        self._plan_key = None
        self._ui()
        self.view.push = self._push
        self.view.defer = lambda fn: asyncio.get_event_loop().call_soon(fn)
        self.view.hold = self._hold
        self.server.controller.on_server_ready.add(self._start_ticks)

    # -- the frames -----------------------------------------------------------------------
    def _push(self):
        """After a change: the status into the page's state; the frame to the tabs."""
        self._sync_state()
        if self.server.protocol is None:
            self.plotter.render_window.Render()
        elif not self._push_now():
            self.remote.update()

    def _delivery(self):
        """trame-vtk's image delivery protocol (vtkWebPublishImageDelivery), or None."""
        if getattr(self, "_images", None) is None:
            from trame_vtk.modules.vtk.protocols.publish_image_delivery import vtkWebPublishImageDelivery
            root = self.server.protocol
            links = root.getLinkProtocols() if hasattr(root, "getLinkProtocols") else []
            self._images = next((p for p in links if isinstance(p, vtkWebPublishImageDelivery)), None)
        return self._images

    def _push_now(self) -> bool:
        """The new frame to the page now: rendered, encoded (trame-vtk encodes in a
        thread and would send it on a later animation tick, or half a second
        later) and published at once.  False when trame-vtk does not track the
        view yet (no tab has shown it)."""
        d = self._delivery()
        rw = self.plotter.render_window
        if d is None:
            return False
        vid = str(d.get_global_id(rw))
        if vid not in d.tracking_views:
            return False
        self._own_gestures(d)
        rw.GetInteractor().EnableRenderOff()      # no second render of the same frame by VTK's
        d.app.InvalidateCache(rw)                 # interactor after the event (trame-vtk's own push does this)
        track = d.tracking_views[vid]
        if "originalSize" in track:
            # render and start the encoding without publishing: trame-vtk's push_render
            # would first send the previous frame's image (the encoder's latest
            # output) and the new one only on a later call
            ratio = track.get("ratio", 1)
            ask = {"view": vid, "mtime": track["mtime"], "quality": track["quality"],
                   "size": [int(s * ratio + 0.5) for s in track["originalSize"]]}
            end = time.perf_counter() + ENCODE_WAIT_S
            while d.still_render(ask)["stale"] and time.perf_counter() < end:   # encoding
                time.sleep(0.002)
        before = track["mtime"]
        d.push_render(vid, ignore_animation=True)
        end = time.perf_counter() + ENCODE_WAIT_S
        while track["mtime"] == before and time.perf_counter() < end:   # not sent yet
            time.sleep(0.003)
            d.push_render(vid, ignore_animation=True)
        self._hold()
        return True

    def _hold(self):
        """This event's frame is sent (or a later one will be): trame-vtk's own push
        after the mouse event is skipped until the loop runs again."""
        if not self._sent:
            self._sent = True
            asyncio.get_event_loop().call_soon(self._unsent)

    _sent = False                  # this handler has sent its frame

    def _unsent(self):
        self._sent = False

    def _own_gestures(self, d):
        """trame-vtk re-renders and re-sends the view ~30 times a second while a mouse
        button is down (its animation, for VTK's own camera gestures); a press on a
        vertex or a box selection sends its frames itself (_push_now), so the
        animation would only send each frame twice: it runs for camera turns only."""
        if getattr(d, "_stviz_own", False):
            return
        start, push, view = d.start_view_animation, d.push_render, self.view

        def start_unless_ours(view_id="-1"):
            if view._press is None and view._box is None:
                start(view_id)

        def push_unless_sent(v_id, *args, **kw):
            # the mouse event's own push after its handler (trame-vtk's UpdateEvent):
            # the handler has sent this frame already; rendering it again costs a frame
            if self._sent and not args and not kw:
                return
            push(v_id, *args, **kw)
        d.start_view_animation = start_unless_ours
        d.push_render = push_unless_sent
        d._stviz_own = True

    def _sync_state(self):
        v, ses, g = self.view, self.session, self.session.graph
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
        """"solve: preview / exact", plane k of T, n present, the constraints, the selection."""
        v, ses, g = self.view, self.session, self.session.graph
        s = int(v.builder.sample)
        present = len(g.plane(s))
        post = "" if not ses.post else ("   postprocess: stale" if ses.stale else "   postprocess: up to date")
        return (f"solve: {ses.state}   plane {s + 1} of {g.T} (t = {g.times[s]:.2f} s)   "
                f"{present} present   {ses.n_constraints} constrained   "
                f"{len(v.selection)} selected{post}   {'saved' if ses.saved else 'unsaved changes'}")

    def constraint_rows(self) -> list[dict]:
        """The live constraint layer as rows: vertex, individual, frame, kind, target."""
        ses, g = self.session, self.session.graph
        rows = []
        pinned = set(ses.pinned())
        for v in sorted(ses.constrained()):
            p = ses.positions[v]
            rows.append({"vertex": int(v), "individual": str(g.ids[g.vagent[v]]),
                         "frame": int(g.motion.frame0 + g.sample_frames[g.vsample[v]]),
                         "kind": "pin" if v in pinned else "drag",
                         "target": f"({p.real:.2f}, {p.imag:.2f})"})
        return rows

    # -- what the page asks -----------------------------------------------------------------
    def _do(self, what, *args):
        """A page action, as the window's keys run them (errors become the status line)."""
        t0 = time.perf_counter()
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
            self.view._guard(self.view._slide, value)

    #: the browser's key names that are not VTK's key symbols
    KEYSYMS = {" ": "space", "[": "bracketleft", "]": "bracketright", "+": "plus", "=": "equal",
               "-": "minus", "/": "slash", "Enter": "Return", "Backspace": "BackSpace",
               "Delete": "Delete", "Escape": "Escape"}

    def _key(self, key):
        """A key the page's script passed on: the window's own key handler (its
        bindings, Escape, typing an id after '/'), as VTK would call it."""
        key = str(key)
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

    def _live_panels(self, force_rules=False):
        """The rules panel and the plan playback's data, after a change has settled."""
        idle = self._idle()
        st = self.server.state
        if force_rules or self.rules_auto or self.rules.measured is not None:
            if force_rules and self.rules.measured is None:
                self.rules.measured = ()              # measured on request from now on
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
        """The edited motion as a file's bytes (the page's download); None and the
        status line says why when it cannot be written."""
        v = self.view
        try:
            name, data, _ = motion_bytes(self.session, str(suffix), v.builder.options.colour)
        except StvizError as e:
            v.message = f"error: {e}"
            v._refresh()
            return None
        v.message = f"download: {name} ({len(data)} bytes)" + (
            "; the postprocess is stale: this is the constraints' solve" if self.session.stale else "")
        self._sync_state()
        v._traced("download", time.perf_counter(), file=name, bytes=len(data))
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

    # -- the page ---------------------------------------------------------------------------
    def _ui(self):
        from trame.ui.vuetify3 import SinglePageWithDrawerLayout
        from trame.widgets import client, html, vuetify3 as v3
        from trame_pyvista import PyVistaRemoteView

        ctrl, st = self.server.controller, self.server.state
        g = self.session.graph
        st.trame__title = f"stviz - {self.title}"
        self._sync_state()
        ctrl.act = self._do
        ctrl.release_row = self._release_row
        ctrl.select_row = self._select_row
        self.server.trigger("key")(self._key)
        self.server.trigger("page_ready")(self._page_ready)
        self.server.trigger("download")(self._download)
        ctrl.measure_rules = lambda: self._live_panels(force_rules=True)
        st.rules, st.rules_busy, st.rules_error = [], self.rules_auto, ""
        st.plan = plan_data(self.session, self.view.shown_positions())
        self._plan_key = state_key(self.session)
        ctrl.slide = self._slide
        t0, t1 = float(g.times[0]), float(g.times[-1]) if g.T > 1 else float(g.times[0]) + 1.0

        with SinglePageWithDrawerLayout(self.server) as layout:
            layout.title.set_text(f"stviz - {self.title}")
            with layout.toolbar.clear() as tb:
                v3.VAppBarNavIcon(click="main_drawer = !main_drawer")
                v3.VToolbarTitle(f"stviz - {self.title}", classes="flex-grow-0 mr-4")
                for p in PRESETS:
                    v3.VBtn(p, click=(ctrl.act, f"['camera', '{p}']"), variant="text", size="small",
                            classes=f"stviz-camera-{p}")
                v3.VDivider(vertical=True, classes="mx-2")
                v3.VBtn(icon=("playing ? 'mdi-pause' : 'mdi-play'",), click=(ctrl.act, "['play']"),
                        size="small", classes="stviz-play")
                v3.VBtn("{{ speed }}x", click=(ctrl.act, "['speed', 1]"), variant="text", size="small",
                        classes="stviz-speed")
                v3.VSlider(v_model=("time", t0), min=t0, max=t1, step=(t1 - t0) / 1000 or 0.001,
                           hide_details=True, density="compact", style="max-width: 260px",
                           classes="stviz-time mx-2",
                           update_modelValue=(ctrl.slide, "[$event]"))
                v3.VDivider(vertical=True, classes="mx-2")
                v3.VBtn("undo", click=(ctrl.act, "['undo']"), variant="text", size="small",
                        disabled=("!can_undo",), classes="stviz-undo")
                v3.VBtn("redo", click=(ctrl.act, "['redo']"), variant="text", size="small",
                        classes="stviz-redo")
                v3.VBtn("pin", click=(ctrl.act, "['pin']"), variant="text", size="small",
                        classes="stviz-pin")
                v3.VBtn("release", click=(ctrl.act, "['release']"), variant="text", size="small",
                        classes="stviz-release")
                v3.VBtn("colour", click=(ctrl.act, "['colour']"), variant="text", size="small",
                        classes="stviz-colour")
                v3.VBtn("collisions", click=(ctrl.act, "['postprocess']"), variant="text", size="small",
                        title="the postprocess's collision pass (holds every pin and drag)",
                        classes="stviz-postprocess")
                v3.VBtn("save", click=(ctrl.act, "['save']"), variant="tonal", size="small",
                        classes="stviz-save")
                with v3.VMenu():
                    with v3.Template(v_slot_activator="{ props }"):
                        v3.VBtn("download", v_bind="props", variant="text", size="small",
                                classes="stviz-download", title="the edited motion as a file")
                    with v3.VList(density="compact"):
                        v3.VListItem(v_for="d in downloads", key="d.suffix", title=("d.label",),
                                     subtitle=("d.name",), classes=("'stviz-download-' + d.suffix.slice(1)",),
                                     click="trigger('download', [d.suffix]).then((b) => "
                                           "{ if (b && b.byteLength) utils.download(d.name, b, d.mime); })")
            with layout.drawer as drawer:
                drawer.width = 320
                html.Div("constraints ({{ constraints.length }})", classes="text-subtitle-2 pa-2")
                with v3.VList(density="compact", classes="stviz-constraints",
                              style="max-height: 24vh; overflow-y: auto"):
                    with v3.VListItem(v_for="c in constraints", key="c.vertex",
                                      click=(ctrl.select_row, "[c.vertex]"),
                                      classes="stviz-constraint"):
                        html.Span("{{ c.kind }} individual {{ c.individual }}, frame {{ c.frame }} "
                                  "at {{ c.target }}", classes="text-body-2")
                        with v3.Template(v_slot_append=True):
                            v3.VBtn(icon="mdi-close", size="x-small", variant="text",
                                    title="release", classes="stviz-release-row",
                                    click=(ctrl.release_row, "[c.vertex]"))
                v3.VDivider()
                with html.Div(classes="d-flex align-center pa-2"):
                    html.Span("rules", classes="text-subtitle-2")
                    html.Span("measuring ...", v_if="rules_busy", classes="text-caption ml-2 stviz-rules-busy")
                    v3.VBtn("measure", v_if="!rules_busy && !rules.length", size="x-small", variant="text",
                            classes="ml-2 stviz-rules-measure", click=ctrl.measure_rules)
                html.Div("{{ rules_error }}", v_if="rules_error", classes="text-caption text-error px-2")
                with v3.VList(density="compact", classes="stviz-rules"):
                    with v3.VListItem(v_for="r in rules", key="r.name", classes="stviz-rule"), \
                            html.Div(title=("r.rule + (r.note ? ' - ' + r.note : '')",)):
                        html.Span("{{ r.passed ? '\u2713' : '\u2717' }} ", classes=(
                            "r.passed ? 'text-success' : 'text-error'",))
                        html.Span("{{ r.label }}: ", classes="text-body-2")
                        html.Span("{{ r.value }}", classes="text-body-2 stviz-rule-value")
                v3.VDivider()
                with html.Div(classes="d-flex align-center pa-2"):
                    html.Span("plan playback", classes="text-subtitle-2")
                    v3.VBtn(icon="mdi-play-pause", size="x-small", variant="text", classes="ml-2 stviz-plan-play",
                            click="window.stviz.plan.toggle()")
                    html.Span("", classes="text-caption ml-2 stviz-plan-time")
                html.Canvas(width=296, height=170, classes="stviz-plan mx-2",
                            style="background: #15151b; border-radius: 4px")
            with layout.content:
                with html.Div(classes="fill-height d-flex flex-column", style="height: calc(100vh - 96px)"):
                    with html.Div(classes=f"{VIEW_CLASS} flex-grow-1", style="position: relative"):
                        self.remote = PyVistaRemoteView(self.plotter, interactive_ratio=INTERACTIVE_RATIO, still_ratio=1,
                                                        interactive_quality=INTERACTIVE_QUALITY, still_quality=STILL_QUALITY)
            with layout.footer.clear() as footer:
                footer.height = 40
                html.Div("{{ status }}   {{ message }}{{ detail ? '\\n' + detail : '' }}",
                         classes="stviz-status text-caption",
                         style="white-space: pre; overflow: hidden; line-height: 1.25")
            client.Script(_SCRIPT)


#: The page's script: the view's place reported once it shows an image (the
#: trace's 'ready' line), the window's keys passed on, and the frame times the
#: latency measurement reads (window.stviz.frames: when each new image showed).
_SCRIPT = r"""
(function () {
  const S = window.stviz = {frames: [], moves: []};
  function view() { return document.querySelector('.%(cls)s'); }
  function image() { const v = view(); return v && v.querySelector('img'); }
  function watch() {
    const img = image();
    if (!img || !window.trame || !img.naturalWidth) { setTimeout(watch, 100); return; }
    img.addEventListener('load', () => S.frames.push(performance.now()));
    const r = view().getBoundingClientRect();
    S.ready = [r.left, r.top, r.width, r.height];
    window.trame.trigger('page_ready', [S.ready, window.devicePixelRatio]);
    view().addEventListener('mousemove', e => S.moves.push(e.timeStamp), true);
  }
  document.addEventListener('keydown', e => {
    const t = e.target;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA')) return;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    if (!window.trame) return;
    window.trame.trigger('key', [e.key]);
    if (e.key === ' ' || e.key === '/') e.preventDefault();     // the page would scroll / find
  });
  watch();
  // the plan-view playback: the state's 'plan' (stviz.serve.plan) drawn plane by
  // plane on the side panel's canvas, looping, at the page's playback speed
  const P = S.plan = {playing: true, t: 0, last: null, frame: -1, data: null, drawn: 0,
                      toggle() { this.playing = !this.playing; }};
  function drawPlan(c, d, k) {
    const g = c.getContext('2d'), W = c.width, H = c.height, b = d.box;
    const sc = Math.min(W / Math.max(b[2] - b[0], 1e-6), H / Math.max(b[3] - b[1], 1e-6));
    const ox = (W - sc * (b[2] - b[0])) / 2, oy = (H - sc * (b[3] - b[1])) / 2;
    const X = (x) => ox + sc * (x - b[0]), Y = (y) => H - oy - sc * (y - b[1]);
    g.fillStyle = '#15151b'; g.fillRect(0, 0, W, H);
    g.fillStyle = '#55555f';
    for (const o of d.obstacles) {
      g.beginPath();
      if (o.polygon) { o.polygon.forEach(([x, y], i) => i ? g.lineTo(X(x), Y(y)) : g.moveTo(X(x), Y(y))); g.closePath(); }
      else if (o.circle) g.arc(X(o.circle[0]), Y(o.circle[1]), sc * o.circle[2], 0, 2 * Math.PI);
      else if (o.box) g.rect(X(o.box[0]), Y(o.box[3]), sc * (o.box[2] - o.box[0]), sc * (o.box[3] - o.box[1]));
      g.fill();
    }
    const r = Math.max(1.5, sc * d.radius);
    for (const [x, y, n] of d.planes[k]) {
      g.fillStyle = d.colours[n %% d.colours.length];
      g.beginPath(); g.arc(X(x), Y(y), r, 0, 2 * Math.PI); g.fill();
    }
  }
  function plan(now) {
    const c = document.querySelector('.stviz-plan');
    const st = window.trame && window.trame.state;
    const d = st && st.get('plan');
    if (c && d && d.planes && d.planes.length) {
      if (P.last !== null && P.playing) P.t += (now - P.last) / 1000 * (st.get('speed') || 1);
      P.last = now;
      const T = d.times, end = T[T.length - 1];
      if (P.t > end + 0.5) P.t = T[0];
      let k = 0;
      while (k + 1 < T.length && T[k + 1] <= P.t) k++;
      if (k !== P.frame || d !== P.data) {
        drawPlan(c, d, k);
        P.frame = k; P.data = d; P.drawn++;
        c.dataset.frame = String(k);
        const lab = document.querySelector('.stviz-plan-time');
        if (lab) lab.textContent = 't = ' + T[k].toFixed(1) + ' s  (' + (k + 1) + ' / ' + T.length + ')';
      }
    }
    requestAnimationFrame(plan);
  }
  requestAnimationFrame(plan);
})();
""" % {"cls": VIEW_CLASS}
