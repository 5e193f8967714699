"""How fast the page answers a drag: a real Chromium (Playwright, Debian's
/usr/bin/chromium) drags a vertex of a served session, one mouse move at a
time, and the page itself times each move from the browser's mouse event to
the next frame it shows (the view image's load), one move at a time (each
after a pause, so no frame of an earlier move is counted).  `python -m stviz.serve.latency
SCENE [MOVES]` prints the median and p90 in milliseconds; a developer's
measurement, never a test's assertion."""
from __future__ import annotations

import json
import statistics
import sys
import time

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]

#: the page's websocket messages with binary data (the frames' images): when each
#: arrived (window.__stviz_binary), to split the sent-to-shown time
_WATCH_SOCKETS = """(() => {
  const Real = window.WebSocket, got = window.__stviz_binary = [];
  window.WebSocket = function (...a) {
    const ws = new Real(...a);
    ws.addEventListener('message', (e) => { if (typeof e.data !== 'string') got.push(performance.now()); });
    return ws;
  };
  window.WebSocket.prototype = Real.prototype;
  Object.assign(window.WebSocket, {CONNECTING: 0, OPEN: 1, CLOSING: 2, CLOSED: 3});
  const src = window.__stviz_src = [];
  new MutationObserver((ms) => { for (const m of ms) if (m.target.tagName === 'IMG') src.push(performance.now()); })
    .observe(document, {subtree: true, attributes: true, attributeFilter: ['src']});
})();"""

#: what the page timed: its clock's origin, the mouse moves (event time, and when
#: the page saw them), the frames shown, the binary messages, the image's src changes
_TIMES = """() => ({origin: performance.timeOrigin, moves: window.stviz.moves, seen: window.stviz.seen,
  frames: window.stviz.frames, binary: window.__stviz_binary || [], src: window.__stviz_src || []})"""

_NEXT_FRAME = """(t) => new Promise((done) => {
  const S = window.stviz, end = performance.now() + 10000;
  const look = () => {
    const f = S.frames.find((f) => f > t);
    if (f !== undefined) done(f - t);
    else if (performance.now() > end) done(null);
    else setTimeout(look, 1);
  };
  look();
})"""


def page_latency(session, moves=30, viewport=(1280, 800), step_px=(4, -2), shots=None) -> dict:
    """Drag a free vertex of `session` in a served page by `moves` mouse moves;
    {'median_ms', 'p90_ms', 'ms': [...], 'V', 'server': {...trace medians}}.
    `shots`: a path prefix for screenshots before, during and after."""
    import tempfile

    from playwright.sync_api import sync_playwright

    from . import App

    with tempfile.TemporaryDirectory() as tmp:
        trace_path = f"{tmp}/latency.trace"
        fh = open(trace_path, "a", encoding="utf-8")
        app = App(session, port=0, trace=fh)
        url = app.start()
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
                page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
                page.add_init_script(_WATCH_SOCKETS)
                page.goto(url)
                page.wait_for_function("window.stviz && window.stviz.ready", timeout=300_000)
                ready, end = None, time.monotonic() + 300
                while ready is None and time.monotonic() < end:     # the server writes it
                    time.sleep(0.5)                                # when it gets to it
                    ready = next((r for r in map(json.loads, open(trace_path, encoding="utf-8"))
                                  if r["event"] == "ready"), None)
                if ready is None:
                    raise RuntimeError("the page never reported the view ('ready')")
                # the rules panel measures the scene once after opening (seconds on a large
                # one, holding the interpreter): the drag is timed after it
                page.wait_for_function("!window.trame.state.get('rules_busy')", timeout=300_000)
                time.sleep(1.0)
                free = [int(v) for v in ready["probe"] if int(v) not in ready["held"]]
                v = free[len(free) // 2]
                x, y = ready["probe"][str(v)]
                if shots:
                    page.screenshot(path=f"{shots}-before.png")
                page.mouse.move(x, y)
                page.mouse.down()
                ms = []
                for k in range(1, moves + 1):
                    # vtk.js passes a move on only within 200 ms of the previous one
                    # (the first after a pause starts a move, not sent): a primer
                    # (not sent, after the pause below), then the timed move
                    page.mouse.move(x + step_px[0] * k - 1, y + step_px[1] * k)
                    time.sleep(0.03)
                    page.mouse.move(x + step_px[0] * k, y + step_px[1] * k)
                    t = page.evaluate("window.stviz.moves[window.stviz.moves.length - 1]")
                    got = page.evaluate(_NEXT_FRAME, t)
                    if got is not None:
                        ms.append(got)
                    time.sleep(0.25)            # idle: the next primer is not sent
                    if shots and k == moves // 2:
                        page.screenshot(path=f"{shots}-dragging.png")
                times = page.evaluate(_TIMES)
                page.mouse.up()
                release = time.perf_counter()
                try:                          # the release's full frame and status shown
                    page.wait_for_function("document.querySelector('.stviz-status').innerText"
                                           ".includes('unsaved changes')", timeout=120_000)
                except Exception:
                    pass
                release_ms = 1000 * (time.perf_counter() - release)
                time.sleep(1.0)
                if shots:
                    page.screenshot(path=f"{shots}-after.png")
                browser.close()
        finally:
            app.stop()
            fh.close()
        drags = [json.loads(ln) for ln in open(trace_path, encoding="utf-8")]
    out = _summary(session, moves, ms, drags, times["origin"], times["moves"], times["frames"])
    out["server"].update(_arrivals(drags, times))
    out["release_to_status_ms"] = round(release_ms, 1)
    return out


def _arrivals(drags, times) -> dict:
    """Where the browser's time goes: the mouse event to the page seeing it (its
    input alignment), the sent frame to its arrival (the binary message after the
    server sent it), the arrival to the view image's src change, and to its load."""
    net, show, src = [], [], []
    for d in (d for d in drags if d["event"] == "drag"):
        sent = 1000 * d["wall_rendered"] - times["origin"]
        got = [b for b in times["binary"] if b >= sent]
        if not got:
            continue
        net.append(got[0] - sent)
        fr = [f for f in times["frames"] if f >= got[0]]
        sr = [x for x in times["src"] if x >= got[0]]
        if fr:
            show.append(fr[0] - got[0])
        if sr:
            src.append(sr[0] - got[0])
    med = lambda a: round(statistics.median(a), 1) if a else None
    return {"browser_dispatch_ms": med([s - m for s, m in zip(times["seen"], times["moves"])]),
            "sent_to_arrived_ms": med(net), "arrived_to_src_ms": med(src), "arrived_to_shown_ms": med(show)}


def _summary(session, moves, ms, drags, origin, page_moves, page_frames) -> dict:
    """page_latency's result from the page's timings and the trace's drag lines."""
    import os
    drags = [d for d in drags if d["event"] == "drag"]
    # where the time goes: the browser's event to the server's handler starting, the
    # handler (solve, draw, encode, send), and the sent frame to the page showing it
    # (wall clocks of one machine)
    to_server, to_page = [], []
    for d in drags:
        start, sent = 1000 * d["wall_event"] - origin, 1000 * d["wall_rendered"] - origin
        ev = [m for m in page_moves if m <= start]
        fr = [f for f in page_frames if f >= sent]
        if ev and fr:
            to_server.append(start - ev[-1])
            to_page.append(fr[0] - sent)
    med = lambda key: round(statistics.median(d[key] for d in drags), 1) if drags else None
    ms.sort()
    return {"V": int(session.graph.V), "moves": moves, "frames": len(ms),
            "load_average": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(),
            "median_ms": round(statistics.median(ms), 1) if ms else None,
            "p90_ms": round(ms[int(0.9 * (len(ms) - 1))], 1) if ms else None,
            "ms": [round(m, 1) for m in ms],
            "server": {"handler_ms": med("ms"), "solve_ms": med("solve"), "render_ms": med("render"),
                       "cpu_ms": med("cpu") if all("cpu" in d for d in drags) else None,
                       "event_to_handler_ms": round(statistics.median(to_server), 1) if to_server else None,
                       "sent_to_shown_ms": round(statistics.median(to_page), 1) if to_page else None}}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    from stviz.app.session import Session
    if argv and argv[0].startswith("real:"):
        from solver.dev.realdata import real_structured
        session = Session.for_motion(real_structured(int(argv[0][5:])))
    else:
        session = Session.open(argv[0])
    moves = int(argv[1]) if len(argv) > 1 else 30
    shots = argv[2] if len(argv) > 2 else None
    out = page_latency(session, moves=moves, shots=shots)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
