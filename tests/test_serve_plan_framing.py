"""The page's plan playback frames the crowd, not its whole walk: in a real
Chromium, a crowd of 30 walking 120 m (and one individual standing far off)
fills the canvas, each disc lands where the plane's focus box puts it, and the
"all" button shows everything (the outlier too) as the small cluster it is
at that scale.  Measured on the canvas's pixels."""
from __future__ import annotations

import base64
import io

import numpy as np
import pytest

from serve_common import open_page, playwright_or_skip, wait_for

BACKGROUND = (0x15, 0x15, 0x1B)
OBSTACLE = (0x55, 0x55, 0x5F)


def walking_crowd(n=30, frames=40, walk=120.0, spread=4.0, outlier=(60.0, 80.0), seed=3):
    rng = np.random.default_rng(seed)
    start = rng.uniform(0, spread, (n, 2))
    t = np.linspace(0, 1, frames)[:, None, None]
    p = start[None] + t * np.array([walk, 0.0])[None, None]
    far = np.broadcast_to(np.array(outlier, float), (frames, 1, 2))
    return np.concatenate([p, far], axis=1)


@pytest.fixture(scope="module")
def served(rendering):
    sync_playwright = playwright_or_skip()
    from serve_common import ARGS, CHROMIUM
    from solver.motion import Motion
    from stviz.app.session import Session
    from stviz.serve import App

    p = walking_crowd()
    ses = Session.for_motion(Motion(p, list(range(p.shape[1])), 2.0), name="walk", threshold=0.5)
    app = App(ses, port=0)
    url = app.start()
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    page = open_page(browser, url)
    yield {"app": app, "ses": ses, "page": page}
    browser.close()
    pw.stop()
    app.stop()


def show_plane(page, k):
    """The plan canvas paused on sent plane k; its pixels (h, w, 3) and its size."""
    page.evaluate("""(k) => { const P = window.stviz.plan, d = window.trame.state.get('plan');
                              P.playing = false; P.t = d.times[k]; }""", k)
    assert wait_for(lambda: page.evaluate(
        "Number(document.querySelector('.stviz-plan').dataset.frame)") == k, 10)
    url = page.evaluate("document.querySelector('.stviz-plan').toDataURL('image/png')")
    from PIL import Image
    img = Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB")
    return np.asarray(img).astype(int)


def disc_mask(px):
    far = lambda c: np.abs(px - np.array(c)).sum(axis=2) > 40
    return far(BACKGROUND) & far(OBSTACLE)


def canvas_xy(box, xy, w, h):
    """Where the page draws metres `xy` with `box` fitted into a w x h canvas
    (kept aspect, centred; y up)."""
    x0, y0, x1, y1 = box
    sc = min(w / (x1 - x0), h / (y1 - y0))
    ox, oy = (w - sc * (x1 - x0)) / 2, (h - sc * (y1 - y0)) / 2
    return ox + sc * (xy[:, 0] - x0), h - oy - sc * (xy[:, 1] - y0), sc


def landed(mask, X, Y):
    """Which of the points (X, Y) have a disc pixel within 1 px."""
    h, w = mask.shape
    out = []
    for x, y in zip(X, Y):
        i, j = int(round(y)), int(round(x))
        win = mask[max(i - 1, 0):i + 2, max(j - 1, 0):j + 2]
        out.append(bool(win.size and win.any()))
    return np.array(out)


def test_the_crowd_fills_the_canvas_and_each_disc_lands_where_its_plane_frames_it(served):
    page = served["page"]
    d = page.evaluate("window.trame.state.get('plan')")
    k = len(d["planes"]) // 2
    px = show_plane(page, k)
    h, w = px.shape[:2]
    mask = disc_mask(px)
    rows = np.array(d["planes"][k])
    crowd = rows[rows[:, 2] < 30][:, :2]
    X, Y, sc = canvas_xy(d["focus"][k], crowd, w, h)
    inside = (X >= 0) & (X < w) & (Y >= 0) & (Y < h)
    assert inside.mean() >= 0.9                             # the crowd is framed
    assert landed(mask, X[inside], Y[inside]).all()          # and drawn where it is
    ys, xs = np.nonzero(mask)
    assert xs.max() - xs.min() >= 0.3 * w or ys.max() - ys.min() >= 0.3 * h   # not a small cluster
    assert sc * 2 * d["radius"] >= 4                         # a disc is a few pixels wide
    # the outlier, 80 m away, is off this canvas
    far = rows[rows[:, 2] == 30][:, :2]
    fx, fy, _ = canvas_xy(d["focus"][k], far, w, h)
    assert not (0 <= fx[0] < w and 0 <= fy[0] < h)


def test_all_frames_everything_and_following_again_restores_the_crowd(served):
    page = served["page"]
    d = page.evaluate("window.trame.state.get('plan')")
    k = len(d["planes"]) // 2
    page.locator(".stviz-plan-all").click()
    assert wait_for(lambda: page.evaluate("window.stviz.plan.all === true"), 10)
    px = show_plane(page, k)
    h, w = px.shape[:2]
    mask = disc_mask(px)
    rows = np.array(d["planes"][k])
    X, Y, _ = canvas_xy(d["box"], rows[:, :2], w, h)
    assert ((X >= 0) & (X < w) & (Y >= 0) & (Y < h)).all()   # everyone, the outlier too
    assert landed(mask, X, Y).all()
    crowd = rows[:, 2] < 30
    assert X[crowd].max() - X[crowd].min() < 0.15 * w        # the crowd: a small cluster here
    page.locator(".stviz-plan-all").click()
    assert wait_for(lambda: page.evaluate("window.stviz.plan.all === false"), 10)
    px = show_plane(page, k)
    X, Y, _ = canvas_xy(d["focus"][k], rows[crowd][:, :2], w, h)
    inside = (X >= 0) & (X < w) & (Y >= 0) & (Y < h)
    assert inside.mean() >= 0.9 and landed(disc_mask(px), X[inside], Y[inside]).all()


def test_the_focus_follows_the_walk_from_plane_to_plane(served):
    page = served["page"]
    d = page.evaluate("window.trame.state.get('plan')")
    first, last = 1, len(d["planes"]) - 2
    centre = lambda b: (b[0] + b[2]) / 2
    assert centre(d["focus"][last]) - centre(d["focus"][first]) > 80
    for k in (first, last):
        px = show_plane(page, k)
        h, w = px.shape[:2]
        rows = np.array(d["planes"][k])
        crowd = rows[rows[:, 2] < 30][:, :2]
        X, Y, _ = canvas_xy(d["focus"][k], crowd, w, h)
        inside = (X >= 0) & (X < w) & (Y >= 0) & (Y < h)
        assert inside.mean() >= 0.9 and landed(disc_mask(px), X[inside], Y[inside]).all()
