"""`stviz serve`'s panels in a real browser (Debian's Chromium through
Playwright), on a server in this process: the download of the edited motion,
the rules panel (live after a drag), the plan-view playback, the status shown
once, the window's keys (Escape, '/' find), and the trace's lines."""
from __future__ import annotations

import time

import numpy as np
import pytest

from serve_common import copy_scene, drag, lines, open_page, playwright_or_skip, vertex_pixel, wait_for


@pytest.fixture(scope="module")
def served(tmp_path_factory, rendering):
    sync_playwright = playwright_or_skip()
    from serve_common import ARGS, CHROMIUM
    from stviz.app.session import Session
    from stviz.serve import App, rules

    rules.SETTLE_S = 0.2
    tmp = tmp_path_factory.mktemp("panels")
    ses = Session.open(copy_scene(tmp))
    trace = tmp / "page.trace"
    fh = open(trace, "a", encoding="utf-8")
    app = App(ses, port=0, trace=fh)
    url = app.start()
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    page = open_page(browser, url)
    yield {"app": app, "ses": ses, "page": page, "trace": trace, "tmp": tmp}
    browser.close()
    pw.stop()
    app.stop()
    fh.close()


def ready(s) -> dict:
    got = wait_for(lambda: [r for r in lines(s["trace"]) if r["event"] == "ready"], 30)
    assert got, "no 'ready' trace line"
    return got[0]


def rule_values(page) -> dict:
    out = {}
    for row in page.locator(".stviz-rule").all():
        text = row.inner_text()
        label, _, value = text.partition(": ")
        out[label.strip(" \u2713\u2717")] = value.strip()
    return out


def rules_settled(page):
    return page.locator(".stviz-rules-busy").count() == 0 and page.locator(".stviz-rule").count() > 0


def test_the_trace_ready_line_and_every_event_with_its_times(served):
    r = ready(served)
    assert len(r["view"]) == 4 and r["view"][2] > 400 and r["view"][3] > 300
    held = set(r["held"])
    assert held == served["app"].call(lambda: set(served["ses"].constrained()))
    probed = set(map(int, r["probe"]))
    assert probed & held and probed - held            # constrained ones and free ones
    left, top, w, h = r["view"]
    assert all(left <= x < left + w and top <= y < top + h for x, y in r["probe"].values())


def test_the_status_is_shown_once(served):
    s = served
    page, app = s["page"], s["app"]
    assert wait_for(lambda: "solve: exact" in page.locator(".stviz-status").inner_text(), 10)
    assert page.locator("body").inner_text().count("solve:") == 1
    # the view draws no status of its own: no visible text in it says "solve:"

    def drawn_texts():
        view = app.page.view
        props = view.renderer.GetViewProps()
        out = []
        for k in range(props.GetNumberOfItems()):
            a = props.GetItemAsObject(k)
            if not a.GetVisibility():
                continue
            if a.IsA("vtkTextActor") and a.GetInput():
                out.append(a.GetInput())
            elif a.IsA("vtkCornerAnnotation"):
                out += [a.GetText(i) for i in range(8) if a.GetText(i)]
        return out
    texts = app.call(drawn_texts)
    assert texts and not [t for t in texts if "solve:" in t or "constrained" in t]
    # the picked vertex's line is in the footer (once), not in the view
    r = ready(s)
    v = min(int(k) for k in r["probe"] if int(k) not in r["held"])
    x, y = r["probe"][str(v)]
    page.mouse.click(x, y)
    g = s["ses"].graph
    line = f"individual {g.ids[g.vagent[v]]}   clip"
    assert wait_for(lambda: line in page.locator(".stviz-status").inner_text(), 10)
    assert page.locator("body").inner_text().count(line) == 1
    assert not [t for t in app.call(drawn_texts) if line in t]


def test_keys_escape_and_find_are_the_windows(served):
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    page.locator(".stviz-view").hover()
    page.keyboard.press("Escape")                        # clears the pick of the last test
    assert wait_for(lambda: app.call(lambda: app.page.view.picked) is None, 10)
    g = ses.graph
    ident = str(g.ids[2])
    page.keyboard.press("/")
    for ch in ident:
        page.keyboard.press(ch)
    page.keyboard.press("Enter")
    assert wait_for(lambda: app.call(lambda: app.page.view.picked) is not None, 10)
    v = app.call(lambda: app.page.view.picked)
    assert str(g.ids[g.vagent[v]]) == ident
    assert app.call(lambda: len(app.page.view.selection)) == len(g.vertices_of(2))
    page.keyboard.press("Escape")
    assert wait_for(lambda: app.call(lambda: app.page.view.picked) is None, 10)


def test_the_rules_panel_is_live_after_a_drag(served):
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    assert wait_for(lambda: rules_settled(page), 60), "the rules were never shown"
    before = rule_values(page)
    assert {"constraint residual", "new close pairs", "popping at the planes"} <= set(before)
    r = ready(s)
    free = [int(v) for v in r["probe"] if int(v) not in r["held"]]
    x, y = r["probe"][str(free[len(free) // 2])]
    n0 = len(lines(s["trace"]))
    drag(page, x, y, 70, -30)
    assert wait_for(lambda: app.call(lambda: ses.state) == "exact", 30)
    assert wait_for(lambda: rules_settled(page) and rule_values(page) != before, 60), \
        "the rules panel did not change after the drag"
    after = rule_values(page)
    assert after.keys() == before.keys()
    # the panel shows the review's judgement of the session now
    from stviz.serve.rules import rule_rows, scene_result
    want = app.call(lambda: rule_rows(scene_result(ses)))
    assert after == {w["label"]: w["value"] for w in want}
    # every traced event has its handling and render times
    for e in lines(s["trace"])[n0:]:
        if e["event"] in ("press", "drag", "release"):
            assert e["ms"] >= 0 and e["render"] >= 0, e
    s["dragged"] = True


def test_the_plan_playback_advances_and_shows_the_edit(served):
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    frame = lambda: page.evaluate("Number(document.querySelector('.stviz-plan').dataset.frame)")
    pixels = lambda: page.evaluate("document.querySelector('.stviz-plan').toDataURL()")
    f0, p0 = frame(), pixels()
    assert wait_for(lambda: frame() != f0, 10), "the plan playback does not advance"
    assert pixels() != p0
    seen = {frame()}
    end = time.monotonic() + 12
    while len(seen) < 4 and time.monotonic() < end:
        seen.add(frame())
        time.sleep(0.1)
    assert len(seen) >= 4
    # it draws the session's positions (after the drag of the last test)
    plan = page.evaluate("window.trame.state.get('plan')")
    g = ses.graph
    z = app.call(lambda: app.page.view.shown_positions().copy())
    for k in (0, g.T // 2, g.T - 1):
        xy = np.array([p[0] + 1j * p[1] for p in plan["planes"][k]])
        d = xy - z[g.plane(k)]
        assert max(np.abs(d.real).max(), np.abs(d.imag).max()) <= 0.005 + 1e-9
    # pause holds the frame
    page.locator(".stviz-plan-play").click()
    time.sleep(0.3)
    held = frame()
    time.sleep(1.5)
    assert frame() == held
    page.locator(".stviz-plan-play").click()


@pytest.mark.parametrize("suffix", ["csv", "sqlite"])
def test_the_download_is_the_sessions_motion(served, suffix):
    from solver.io import read_motion
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    assert s.get("dragged"), "runs after the drag test"
    page.locator(".stviz-download").click()
    with page.expect_download(timeout=30_000) as got:
        page.locator(f".stviz-download-{suffix}").click()
    d = got.value
    assert d.suggested_filename == f"fig3-edited.{suffix}"
    path = s["tmp"] / f"got.{suffix}"
    d.save_as(path)
    back = read_motion(path, fps=app.call(lambda: ses.motion().fps))
    want = app.call(lambda: ses.motion())
    assert [str(i) for i in back.ids] == [str(i) for i in want.ids]
    assert back.frame0 == want.frame0 and back.n_frames == want.n_frames
    a, b = np.asarray(back.positions), np.asarray(want.positions)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.abs(a[~np.isnan(a)] - b[~np.isnan(b)]).max() <= 1e-9
    src = app.call(lambda: ses.timeline_before.motion())
    assert np.nanmax(np.abs(b - np.asarray(src.positions))) > 0.3      # the edit is in it
    assert wait_for(lambda: f"download: fig3-edited.{suffix}" in page.locator(".stviz-status").inner_text(), 10)


def test_moves_that_come_in_during_a_slow_frame_are_skipped_not_queued(served):
    """A move arrives while the last one's frame is drawn (a large crowd): the next
    frame answers the latest move, and the vertex ends under the mouse."""
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    r = ready(s)
    free = [int(v) for v in r["probe"] if int(v) not in r["held"]]
    v = free[0]
    x, y = r["probe"][str(v)]
    real = ses.drag_to

    def slow(*a, **k):
        time.sleep(0.4)                    # a solve slower than a large crowd's: several
                                           # moves arrive during each frame, even when the
                                           # browser sends them slowly (a loaded CI machine)
        return real(*a, **k)
    app.call(setattr, ses, "drag_to", slow)
    n0 = len(lines(s["trace"]))
    try:
        drag(page, x, y, 80, 20, steps=24, pause=0.02)
        assert wait_for(lambda: app.call(lambda: ses.state) == "exact", 30)
    finally:
        app.call(delattr, ses, "drag_to")
    drags = [e for e in lines(s["trace"])[n0:] if e["event"] == "drag"]
    assert drags and sum(e["moves"] for e in drags) >= 12
    assert len(drags) < sum(e["moves"] for e in drags) / 2      # skipped, not one frame each
    # the vertex ends where the last move put it: under the mouse
    z = app.call(lambda: ses.positions.copy())
    px, py = app.call(vertex_pixel, app.page.view, r["view"], z, v)
    assert abs(px - (x + 80)) < 3 and abs(py - (y + 20)) < 3, ((px, py), (x + 80, y + 20))
    page.locator(".stviz-undo").click()
    assert wait_for(lambda: app.call(lambda: v not in ses.dragged()), 30)
