"""The page's layout: the trame widgets of the toolbar, the side panel (the
constraint list, the rules, the plan playback), the view and the footer, the
page's script, and the rows and status line they show (text only; what the
controls do is stviz.serve.page)."""
from __future__ import annotations

VIEW_CLASS = "stviz-view"          # the view element's class (the page's script finds it)
PRESETS = ("iso", "top", "side", "slice", "plan")
#: the drag's frames: half the pixels each way, a coarser JPEG; the full frame on release
INTERACTIVE_RATIO = 0.5
INTERACTIVE_QUALITY = 50
STILL_QUALITY = 90


def status_line(view, session) -> str:
    """"solve: preview / exact", plane k of T, n present, the constraints, the selection."""
    v, ses, g = view, session, session.graph
    s = int(v.builder.sample)
    present = len(g.plane(s))
    post = "" if not ses.post else ("   postprocess: stale" if ses.stale else "   postprocess: up to date")
    return (f"solve: {ses.state}   plane {s + 1} of {g.T} (t = {g.times[s]:.2f} s)   "
            f"{present} present   {ses.n_constraints} constrained   "
            f"{len(v.selection)} selected{post}   {'saved' if ses.saved else 'unsaved changes'}")

def constraint_rows(session) -> list[dict]:
    """The live constraint layer as rows: vertex, individual, frame, kind, target;
    a path: a row of its own (vertex "path k", its followers, frames A..B)."""
    ses, g = session, session.graph
    rows = []
    pinned = set(ses.pinned())
    for v in sorted(ses.constrained()):
        p = ses.positions[v]
        rows.append({"vertex": int(v), "individual": str(g.ids[g.vagent[v]]),
                     "frame": int(g.motion.frame0 + g.sample_frames[g.vsample[v]]),
                     "kind": "pin" if v in pinned else "drag",
                     "target": f"({p.real:.2f}, {p.imag:.2f})"})
    for k, c in enumerate(c for c in ses.layer.values() if c.kind == "path"):
        who = c.value[4]
        rows.append({"vertex": f"path {k}", "frame": int(c.frame), "kind": "path",
                     "individual": (f"group {who[1]}" if who and who[0] == "group" else
                                    "all" if who else ", ".join(map(str, c.agent))),
                     "target": f"{len(c.value[1])} points to frame {int(c.value[0])}"})
    return rows


def build(page):
    """The page's widgets on `page.server` (a stviz.serve.page.Page), bound to its
    controller; `page.remote` is the view widget."""
    from trame.ui.vuetify3 import SinglePageWithDrawerLayout
    from trame.widgets import client, html
    from trame_pyvista import PyVistaRemoteView

    ctrl = page.server.controller
    g = page.session.graph
    t0, t1 = float(g.times[0]), float(g.times[-1]) if g.T > 1 else float(g.times[0]) + 1.0
    self = page
    with SinglePageWithDrawerLayout(self.server) as layout:
        layout.title.set_text(f"stviz - {self.title}")
        _toolbar(page, ctrl, t0, t1, layout)
        _drawer(page, ctrl, layout)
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
        client.Script(SCRIPT)


def _toolbar(page, ctrl, t0, t1, layout):
    from trame.widgets import vuetify3 as v3
    self = page
    with layout.toolbar.clear():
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


def _drawer(page, ctrl, layout):
    from trame.widgets import html, vuetify3 as v3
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
            v3.VBtn("{{ plan_all ? 'crowd' : 'all' }}", size="x-small", variant="text",
                    classes="ml-auto stviz-plan-all", click="plan_all = !plan_all",
                    title=("plan_all ? 'follow the crowd' : 'the whole motion and the obstacles'",))
        html.Canvas(width=296, height=170, classes="stviz-plan mx-2",
                    style="background: #15151b; border-radius: 4px")


#: The page's script: the view's place reported once it shows an image (the
#: trace's 'ready' line), the window's keys passed on, and the frame times the
#: latency measurement reads (window.stviz.frames: when each new image showed).
SCRIPT = r"""
(function () {
  const S = window.stviz = {frames: [], moves: [], seen: []};
  function view() { return document.querySelector('.%(cls)s'); }
  function image() { const v = view(); return v && v.querySelector('img'); }
  function watch() {
    const img = image();
    if (!img || !window.trame || !img.naturalWidth) { setTimeout(watch, 100); return; }
    img.addEventListener('load', () => S.frames.push(performance.now()));
    const r = view().getBoundingClientRect();
    S.ready = [r.left, r.top, r.width, r.height];
    window.trame.trigger('page_ready', [S.ready, window.devicePixelRatio]);
    view().addEventListener('mousemove', e => { S.moves.push(e.timeStamp); S.seen.push(performance.now()); }, true);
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
  function drawPlan(c, d, k, all) {
    // framed on the crowd at plane k (stviz.serve.plan's focus), or on everything
    const g = c.getContext('2d'), W = c.width, H = c.height;
    const b = (all || !d.focus || !d.focus[k]) ? d.box : d.focus[k];
    const sc = Math.min(W / Math.max(b[2] - b[0], 1e-6), H / Math.max(b[3] - b[1], 1e-6));
    const ox = (W - sc * (b[2] - b[0])) / 2, oy = (H - sc * (b[3] - b[1])) / 2;
    const X = (x) => ox + sc * (x - b[0]), Y = (y) => H - oy - sc * (y - b[1]);
    P.map = {scale: sc, x0: b[0], y0: b[1], ox: ox, oy: oy, H: H};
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
      const all = !!st.get('plan_all');
      if (k !== P.frame || d !== P.data || all !== P.all) {
        drawPlan(c, d, k, all);
        P.frame = k; P.data = d; P.all = all; P.drawn++;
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
