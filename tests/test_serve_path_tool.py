"""The path tool in the browser page (issue 20, guide curves): real Chromium
(Playwright) on a server in this process.  The plan view from the page's
camera button, 'a', four clicks in the view, Enter: one path constraint in the
session and in the page's constraint list; the saved scene's replay puts the
crowd's centroid on the drawn curve at every sampled plane; a handle dragged
in the page moves that point of the path."""
from __future__ import annotations

import time

import numpy as np
import pytest

from serve_common import drag, lines, open_page, playwright_or_skip, wait_for

from solver.dev.synth import marching_group
from solver.io import write_csv
from solver.scene.document import load_scene
from solver.scene.path import Curve
from solver.scene.replay import run_scene

SCENE = """
# drawn by the path tool in the page
[scene]
name = "page path"
sample_every = 10

[[clips]]
name = "crowd"
source = "group.csv"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
frame = 0
"""
CLICKS = [(2.6, 0.0), (6.0, 2.0), (10.0, 2.0), (14.0, 0.0)]


@pytest.fixture(scope="module")
def served(tmp_path_factory, rendering):
    sync_playwright = playwright_or_skip()
    from serve_common import ARGS, CHROMIUM
    from stviz.app.session import Session
    from stviz.serve import App

    tmp = tmp_path_factory.mktemp("pagepath")
    write_csv(marching_group(6, 121, fps=10, spacing=1.0, columns=3), tmp / "group.csv")
    scene = tmp / "scene.toml"
    scene.write_text(SCENE)
    ses = Session.open(scene)
    trace = tmp / "page.trace"
    fh = open(trace, "a", encoding="utf-8")
    app = App(ses, port=0, trace=fh)
    url = app.start()
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    page = open_page(browser, url)
    yield {"app": app, "ses": ses, "page": page, "trace": trace, "scene": scene}
    browser.close()
    pw.stop()
    app.stop()
    fh.close()


def event(s, name, n=1, timeout=20):
    got = wait_for(lambda: [r for r in lines(s["trace"]) if r["event"] == name][n - 1:], timeout)
    assert got, f"no trace line {name!r} (#{n})"
    return got[0]


def to_page(s, basis, x, y):
    """Page pixels of world (x, y) on the plane whose window pixels `basis` gives."""
    left, top, width, height = event(s, "ready")["view"]
    w, h = s["app"].call(lambda: tuple(s["app"].page.plotter.window_size))
    o, ex, ey = (np.array(basis[k], float) for k in ("origin", "ex", "ey"))
    p = o + x * (ex - o) + y * (ey - o)
    return left + p[0] * width / w, top + (p[1] + 1) * height / h


def test_a_path_drawn_in_the_page_is_followed_and_its_handle_moves(served):
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    event(s, "ready", timeout=30)
    page.locator(".stviz-camera-plan").click()
    assert wait_for(lambda: "camera: plan" in page.locator("body").inner_text(), 10)
    page.locator(".stviz-view").hover()
    for key in ["["] * 13 + ["]", "]"]:                 # plane 3: frame 20
        page.keyboard.press(key)
    assert wait_for(lambda: app.call(lambda: int(app.page.view.builder.sample)) == 2, 10)
    page.keyboard.press("a")
    basis = event(s, "path start")["plane_px"]
    for k, (x, y) in enumerate(CLICKS):
        page.mouse.click(*to_page(s, basis, x, y))
        event(s, "path point", k + 1)
    page.keyboard.press("Enter")
    made = event(s, "path")["entry"]
    assert made["frames"] == [20, 120] and len(made["points"]) == 4
    assert np.abs(np.array(made["points"]) - CLICKS).max() < 0.1
    paths = app.call(lambda: [c for c in ses.layer.values() if c.kind == "path"])
    assert len(paths) == 1
    assert wait_for(lambda: "path individual all, frame 20 at 4 points to frame 120" in page.locator(".stviz-constraints").inner_text(), 10)
    assert wait_for(lambda: app.call(lambda: ses.state) == "exact", 30)
    # the session's crowd follows the drawn curve at the sampled planes
    m = app.call(lambda: ses.motion())
    c = np.nanmean(np.asarray(m.positions)[np.arange(20, 121, 10)], axis=1)
    assert Curve(made["points"], "spline").distance(c[:, 0] + 1j * c[:, 1]).max() < 0.1
    # drag the third handle 2 m up (in the page's pixels)
    hx, hy = to_page(s, basis, *CLICKS[2])
    tx, ty = to_page(s, basis, CLICKS[2][0], CLICKS[2][1] + 2.0)
    drag(page, hx, hy, tx - hx, ty - hy)
    moved = event(s, "path handle")
    assert moved["k"] == 2 and abs(moved["at"][1] - 4.0) < 0.1 and abs(moved["at"][0] - 10.0) < 0.1
    assert wait_for(lambda: app.call(lambda: ses.state) == "exact", 30)
    paths = app.call(lambda: [c for c in ses.layer.values() if c.kind == "path"])
    assert len(paths) == 1 and abs(paths[0].value[1][2][1] - 4.0) < 0.1
    page.keyboard.press("s")
    assert wait_for(lambda: app.call(lambda: ses.saved), 20)
    text = s["scene"].read_text()
    assert "# drawn by the path tool in the page" in text
    sc = load_scene(s["scene"])
    (op,) = [c for c in sc.constraints if c["op"] == "path"]
    assert abs(op["points"][2][1] - 4.0) < 0.1
    m = run_scene(sc).motion
    c = np.nanmean(np.asarray(m.positions)[np.arange(20, 121, 10)], axis=1)
    assert Curve(op["points"], "spline").distance(c[:, 0] + 1j * c[:, 1]).max() < 0.1
    assert abs(complex(*c[-1]) - complex(*op["points"][-1])) < 0.1


def test_backspace_escape_and_removing_a_path_from_the_page(served):
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    draft = lambda: app.call(lambda: None if app.page.view._draft is None
                             else len(app.page.view._draft["points"]))
    n_paths = lambda: app.call(lambda: len([c for c in ses.layer.values() if c.kind == "path"]))
    assert n_paths() == 1, "runs after the drawing test"
    page.locator(".stviz-view").hover()
    page.keyboard.press("a")
    basis = event(s, "path start", 2)["plane_px"]
    n0 = len([r for r in lines(s["trace"]) if r["event"] == "path point"])
    for k, (x, y) in enumerate([(3.0, -2.0), (8.0, -2.0)]):
        page.mouse.click(*to_page(s, basis, x, y))
        event(s, "path point", n0 + k + 1)
    assert draft() == 2
    page.keyboard.press("Backspace")                    # the page's name: the window's BackSpace
    assert wait_for(lambda: draft() == 1, 10)
    page.keyboard.press("Escape")
    assert wait_for(lambda: draft() is None, 10)
    assert n_paths() == 1
    # a click on a handle picks the path; x removes it (one step), z brings it back
    (op,) = [c for c in app.call(lambda: list(ses.layer.values())) if c.kind == "path"]
    page.mouse.click(*to_page(s, basis, *op.value[1][0]))
    assert wait_for(lambda: app.call(lambda: app.page.view._path_picked) is not None, 10)
    page.keyboard.press("x")
    assert wait_for(lambda: n_paths() == 0, 20)
    assert wait_for(lambda: "path individual" not in page.locator(".stviz-constraints").inner_text(), 10)
    page.keyboard.press("z")
    assert wait_for(lambda: n_paths() == 1, 20)
    assert wait_for(lambda: "path individual all" in page.locator(".stviz-constraints").inner_text(), 10)
