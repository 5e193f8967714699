"""`stviz serve` in a real browser: Debian's Chromium, headless, driven by
Playwright, on a server in this process (so the tests read the session
itself).  One server and scene (fig3, copied) for the module; the tests run in
order on it: the page loads and shows the view, a mouse drag at the vertex
position the trace's 'ready' line gives moves the vertex and the crowd, undo
and redo from the toolbar and the keyboard, a second tab sees and makes edits,
release from the constraint list, save keeps the comments and replays."""
from __future__ import annotations

import numpy as np
import pytest

from serve_common import copy_scene, drag, lines, open_page, playwright_or_skip, vertex_pixel, wait_for


@pytest.fixture(scope="module")
def served(tmp_path_factory, rendering):
    sync_playwright = playwright_or_skip()
    from stviz.app.session import Session
    from stviz.serve import App

    tmp = tmp_path_factory.mktemp("serve")
    scene = copy_scene(tmp)
    ses = Session.open(scene)
    trace = tmp / "page.trace"
    fh = open(trace, "a", encoding="utf-8")
    app = App(ses, port=0, trace=fh)
    url = app.start()
    pw = sync_playwright().start()
    from serve_common import ARGS, CHROMIUM
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    page = open_page(browser, url)
    state = {"app": app, "ses": ses, "url": url, "browser": browser, "page": page,
             "trace": trace, "scene": scene, "original": ses.positions.copy()}
    yield state
    browser.close()
    pw.stop()
    app.stop()
    fh.close()


def positions(s):
    return s["app"].call(lambda: s["ses"].positions.copy())


def n_rows(page) -> int:
    return page.locator(".stviz-constraint").count()


def ready_line(s) -> dict:
    got = wait_for(lambda: [r for r in lines(s["trace"]) if r["event"] == "ready"], 30)
    assert got, "no 'ready' trace line"
    return got[0]


def test_page_loads_and_the_view_is_not_blank(served):
    page = served["page"]
    png = page.locator(".stviz-view").screenshot()
    import io

    from PIL import Image
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)
    h, w, _ = img.shape
    assert w > 400 and h > 300
    # a blank view is one colour: count the pixels away from the commonest one
    flat = img.reshape(-1, 3)
    colours, counts = np.unique(flat.astype(int) // 8, axis=0, return_counts=True)
    background = colours[np.argmax(counts)] * 8
    drawn = np.abs(flat - background).max(axis=1) > 40
    assert drawn.mean() > 0.03, f"only {drawn.mean():.3%} of the view differs from its background"
    assert flat.std(axis=0).mean() > 10
    # the side panel lists the scene's six constraints; the status line says the solve state
    assert n_rows(page) == 6
    assert "solve: exact" in page.locator(".stviz-status").inner_text()
    assert "plane" in page.locator(".stviz-status").inner_text()


def test_ready_line_gives_the_view_rect_and_probes_inside_it(served):
    r = ready_line(served)
    left, top, width, height = r["view"]
    box = served["page"].locator(".stviz-view").bounding_box()
    assert abs(box["x"] - left) < 1 and abs(box["y"] - top) < 1 and abs(box["width"] - width) < 1
    assert set(map(int, r["probe"])) >= set(r["held"]) - {4}    # constrained vertices drawn
    for x, y in r["probe"].values():
        assert left <= x < left + width and top <= y < top + height


def test_drag_in_the_page_moves_the_vertex_and_the_crowd_follows(served):
    s = served
    app, ses, page = s["app"], s["ses"], s["page"]
    r = ready_line(s)
    free = [int(v) for v in r["probe"] if int(v) not in r["held"]]
    assert free
    v = free[len(free) // 2]
    x, y = r["probe"][str(v)]
    before = positions(s)
    n0 = len(lines(s["trace"]))
    drag(page, x, y, 60, -25)
    wait_for(lambda: app.call(lambda: ses.state) == "exact" and n_rows(page) == 7, 30)
    after = positions(s)
    moved = np.abs(after - before)
    assert moved[v] > 0.3, f"the dragged vertex moved {moved[v]:.3f} m"
    free_others = [u for u in range(ses.graph.V) if u != v and u not in ses.constrained()]
    assert (moved[free_others] > 1e-3).sum() >= len(free_others) // 2, "the crowd did not follow"
    # the vertex ends under the last mouse position: where it is drawn now, in page
    # pixels (the page's y, down from the view's top, is VTK's h - y), within the
    # drag frames' pixel (half size each way: 2 page pixels)
    px, py = app.call(vertex_pixel, app.page.view, r["view"], after, v)
    assert abs(px - (x + 60)) < 3 and abs(py - (y - 25)) < 3, ((px, py), (x + 60, y - 25))
    # every move reached the server's observers and was traced with its times
    events = [e["event"] for e in lines(s["trace"])[n0:]]
    assert events[0] == "press" and events[-1] == "release" and events.count("drag") >= 1
    drags = [e for e in lines(s["trace"])[n0:] if e["event"] == "drag"]
    # moves that came in while a frame was drawn are answered by the next one
    assert sum(e["moves"] for e in drags) >= 6
    assert all("ms" in e and "solve" in e and "render" in e for e in drags)
    assert app.call(lambda: v in ses.dragged())
    s["dragged"], s["after"], s["before"] = v, after, before


def test_a_drag_on_empty_space_turns_the_camera_and_edits_nothing(served):
    s = served
    app, page = s["app"], s["page"]
    left, top, width, height = ready_line(s)["view"]
    cam = lambda: app.call(lambda: [round(c, 6) for c in app.page.view.renderer.GetActiveCamera().GetPosition()])
    before, pos = cam(), positions(s)
    drag(page, left + 30, top + height - 30, 80, -10)      # a corner: no vertex there
    assert wait_for(lambda: cam() != before, 10), "the camera did not turn"
    assert np.abs(positions(s) - pos).max() == 0
    page.locator(".stviz-camera-iso").click()               # back to the preset for the rest
    assert wait_for(lambda: cam() == before, 10)


def test_shift_click_selects_and_pin_pins_the_selection(served):
    s = served
    app, page, ses = s["app"], s["page"], s["ses"]
    r = ready_line(s)
    free = [int(v) for v in r["probe"] if int(v) not in r["held"] and int(v) != s["dragged"]]
    u = free[0]
    x, y = r["probe"][str(u)]
    page.keyboard.down("Shift")
    page.mouse.click(x, y)
    page.keyboard.up("Shift")
    assert wait_for(lambda: app.call(lambda: set(app.page.view.selection)) == {u}, 10)
    assert wait_for(lambda: "1 selected" in page.locator(".stviz-status").inner_text(), 10)
    page.locator(".stviz-pin").click()
    assert wait_for(lambda: n_rows(page) == 8, 30)
    assert app.call(lambda: u in ses.pinned())
    page.locator(".stviz-undo").click()
    assert wait_for(lambda: n_rows(page) == 7, 30)
    app.call(lambda: app.page.view.cmd.sel.clear())
    assert np.abs(positions(s) - s["after"]).max() < 1e-9


def test_undo_in_the_toolbar_restores_and_redo_redoes(served):
    s = served
    page = s["page"]
    page.locator(".stviz-undo").click()
    assert wait_for(lambda: n_rows(page) == 6, 30)
    assert np.abs(positions(s) - s["before"]).max() < 1e-9
    page.locator(".stviz-redo").click()
    assert wait_for(lambda: n_rows(page) == 7, 30)
    assert np.abs(positions(s) - s["after"]).max() < 1e-9


def test_keys_in_the_page_are_the_windows(served):
    s = served
    page = s["page"]
    page.locator(".stviz-view").hover()
    page.keyboard.press("z")                     # undo
    assert wait_for(lambda: n_rows(page) == 6, 30)
    page.keyboard.press("y")                     # redo
    assert wait_for(lambda: n_rows(page) == 7, 30)
    assert np.abs(positions(s) - s["after"]).max() < 1e-9
    page.keyboard.press("2")                     # the top camera
    assert wait_for(lambda: "camera: top" in page.locator(".stviz-status").inner_text(), 30)
    page.locator(".stviz-camera-iso").click()
    assert wait_for(lambda: "camera: iso" in page.locator(".stviz-status").inner_text(), 30)


def test_a_second_tab_sees_the_edit_and_edits_the_same_session(served):
    s = served
    other = open_page(s["browser"], s["url"])
    try:
        assert n_rows(other) == 7
        text = other.locator(".stviz-constraints").inner_text()
        g = s["ses"].graph
        assert f"drag individual {g.ids[g.vagent[s['dragged']]]}" in text
        other.locator(".stviz-undo").click()              # an edit in the second tab ...
        assert wait_for(lambda: n_rows(s["page"]) == 6, 30)   # ... the first one shows
        assert np.abs(positions(s) - s["before"]).max() < 1e-9
        s["page"].locator(".stviz-redo").click()
        assert wait_for(lambda: n_rows(other) == 7, 30)
    finally:
        other.close()
    assert np.abs(positions(s) - s["after"]).max() < 1e-9


def test_release_from_the_constraint_list(served):
    s = served
    page = s["page"]
    row = page.locator(".stviz-constraint", has_text="drag individual 1,")
    assert row.count() == 1
    row.locator(".stviz-release-row").click()
    assert wait_for(lambda: n_rows(page) == 6, 30)
    ses = s["ses"]
    assert s["app"].call(lambda: len(ses.dragged())) == 1
    page.locator(".stviz-undo").click()
    assert wait_for(lambda: n_rows(page) == 7, 30)
    assert np.abs(positions(s) - s["after"]).max() < 1e-9


def test_the_collision_pass_from_the_toolbar_keeps_the_constraints(served):
    s = served
    page, ses, app = s["page"], s["ses"], s["app"]
    post = app.call(lambda: list(ses.post))
    page.locator(".stviz-postprocess").click()
    assert wait_for(lambda: "collision pass:" in page.locator(".stviz-status").inner_text(), 120)
    assert app.call(lambda: ses.post_positions() is not None and len(ses.post) == len(post) + 1)
    assert n_rows(page) == 7 and np.abs(positions(s) - s["after"]).max() < 1e-9
    page.locator(".stviz-undo").click()                 # the pass is one undo step
    assert wait_for(lambda: app.call(lambda: list(ses.post)) == post, 30)
    assert n_rows(page) == 7 and np.abs(positions(s) - s["after"]).max() < 1e-9


def test_save_keeps_the_comments_and_replays_the_session(served):
    s = served
    from stviz.app.session import Session
    page, scene = s["page"], s["scene"]
    before_text = scene.read_text("utf-8")
    page.locator(".stviz-save").click()
    assert wait_for(lambda: s["app"].call(lambda: s["ses"].saved), 30)
    text = scene.read_text("utf-8")
    assert text != before_text
    for comment in [ln for ln in before_text.splitlines() if ln.startswith("#")]:
        assert comment in text
    assert "saved" in wait_for(lambda: page.locator(".stviz-status").inner_text(), 5)
    replay = Session.open(scene)
    assert np.abs(replay.positions - positions(s)).max() < 1e-9
    assert len(replay.dragged()) == 2


def test_during_a_drag_the_footer_follows_at_a_few_hertz_and_exactly_at_the_release(served):
    # each footer state message makes the page re-render it before it shows the
    # next frame (stviz.serve.page.DRAG_STATE_S): during a drag it goes out at most
    # 4 times a second, the frames at every move; after the release it is exact
    import time
    from stviz.serve import page as P
    s = served
    app, page, v = s["app"], s["page"], s["dragged"]
    r = ready_line(s)
    x, y = app.call(vertex_pixel, app.page.view, r["view"], positions(s), v)
    page.evaluate("""() => { window.__footer = 0;
        new MutationObserver(() => window.__footer++).observe(
            document.querySelector('.stviz-status'), {subtree: true, childList: true, characterData: true}); }""")
    frames0 = page.evaluate("window.stviz.frames.length")
    t0 = time.monotonic()
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 21):
        page.mouse.move(x + 2 * k, y - k)
        time.sleep(0.08)
    took = time.monotonic() - t0
    footer = page.evaluate("window.__footer")
    frames = page.evaluate("window.stviz.frames.length") - frames0
    page.mouse.up()
    assert frames >= 10, f"{frames} frames for 20 moves"
    assert footer <= took / P.DRAG_STATE_S + 3, f"the footer changed {footer} times in {took:.1f} s"
    want = lambda: app.call(lambda: app.page.status_line())
    assert wait_for(lambda: want() in page.locator(".stviz-status").inner_text(), 30), \
        (want(), page.locator(".stviz-status").inner_text())
