"""The rules panel is live at any size (issue 19): in a real Chromium, on a
crowd of more than 20 000 graph vertices (where the panel used to wait for a
"measure" button), a drag updates the rules without pressing anything, and
while they are measured the page answers: a second drag and a key are handled
and the measurement makes no progress while the mouse button is down (it gives
way to the page, stviz.app.jobs.Yielding)."""
from __future__ import annotations

import time

import numpy as np
import pytest

from serve_common import drag, lines, open_page, playwright_or_skip, wait_for


def grid_crowd(nx=21, ny=20, frames=98, fps=2.0):
    gx, gy = np.meshgrid(np.arange(nx) * 1.2, np.arange(ny) * 1.2)
    start = np.column_stack([gx.ravel(), gy.ravel()])
    k = np.arange(frames)
    p = start[None] + (k / fps * 1.3)[:, None, None] * np.array([1.0, 0.0])
    return p + 0.05 * np.sin(k[:, None, None] + start[None, :, :1])


@pytest.fixture(scope="module")
def served(tmp_path_factory, rendering):
    sync_playwright = playwright_or_skip()
    from serve_common import ARGS, CHROMIUM
    from solver.motion import Motion
    from stviz.app.session import Session
    from stviz.serve import App, rules

    old = rules.SETTLE_S
    rules.SETTLE_S = 0.2
    tmp = tmp_path_factory.mktemp("rules-live")
    p = grid_crowd()
    ses = Session.for_motion(Motion(p, list(range(p.shape[1])), 2.0), name="grid")
    trace = tmp / "page.trace"
    fh = open(trace, "a", encoding="utf-8")
    app = App(ses, port=0, trace=fh)
    url = app.start()
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    page = open_page(browser, url)
    yield {"app": app, "ses": ses, "page": page, "trace": trace, "rules": rules}
    browser.close()
    pw.stop()
    app.stop()
    fh.close()
    rules.SETTLE_S = old


def rows(page) -> dict:
    return page.evaluate("Object.fromEntries((window.trame.state.get('rules') || [])"
                         ".map(r => [r.name, r.value]))")


def busy(page) -> bool:
    return bool(page.evaluate("window.trame.state.get('rules_busy')"))


def ready(s) -> dict:
    got = wait_for(lambda: [r for r in lines(s["trace"]) if r["event"] == "ready"], 60)
    assert got, "no 'ready' trace line"
    return got[0]


def free_vertex(r, k=0):
    free = [int(v) for v in r["probe"] if int(v) not in r["held"]]
    assert len(free) > k
    return free[(len(free) // 2 + k) % len(free)]


def test_the_rules_update_after_a_drag_on_a_large_scene_without_pressing_anything(served):
    page, ses, app = served["page"], served["ses"], served["app"]
    assert ses.graph.V > 20_000
    assert page.locator(".stviz-rules-measure").count() == 0       # nothing to press
    assert wait_for(lambda: rows(page) and not busy(page), 120), "the rules never came"
    before = rows(page)
    assert "constraints" not in before                      # no constraint yet
    r = ready(served)
    v = free_vertex(r)
    x, y = r["probe"][str(v)]
    z0 = complex(ses.positions[v])
    drag(page, x, y, 60, -30)
    assert wait_for(lambda: abs(app.call(lambda: complex(ses.positions[v])) - z0) > 0.5, 30)
    assert wait_for(lambda: "constraints" in rows(page) and not busy(page), 120), \
        "the rules did not follow the drag"
    from stviz.review.checks import judge
    from solver.scene.measures import scene_metrics
    want, _ = judge(scene_metrics(app.call(served["rules"].scene_result, ses)), ses.scene)
    got = rows(page)
    assert set(got) == {w["name"] for w in want}                    # the review's own rules


def test_while_the_rules_are_measured_the_page_answers_and_the_measurement_waits(served, monkeypatch):
    page, ses, app, R = served["page"], served["ses"], served["app"], served["rules"]
    real = R.rule_rows
    spins, gate = [], []

    def holding(result):
        # a measurement that holds the interpreter (pure Python) until the test is done
        while not gate:
            sum(range(2000))
            spins.append(time.time())
        return real(result)
    monkeypatch.setattr(R, "rule_rows", holding)
    r = ready(served)
    v = free_vertex(r, 1)                   # not the first test's (it moved)
    x, y = r["probe"][str(v)]
    drag(page, x, y, -40, 20)
    assert wait_for(lambda: spins, 60), "the measurement did not start after the drag"
    assert busy(page)
    n_lines = len(lines(served["trace"]))
    key0 = app.call(R.state_key, ses)
    drag(page, x - 40, y + 20, 50, 25)                               # meanwhile: a drag ...
    assert wait_for(lambda: any(ln["event"] == "drag" for ln in lines(served["trace"])[n_lines:]), 30)
    assert wait_for(lambda: app.call(R.state_key, ses)[0] != key0[0], 30)   # it moved the crowd
    page.keyboard.press("]")                                         # ... and a key
    assert wait_for(lambda: any(ln["event"].startswith("key") for ln in lines(served["trace"])[n_lines:]), 30)
    new = lines(served["trace"])[n_lines:]
    press = next(ln for ln in new if ln["event"] == "press")
    release = next(ln for ln in new if ln["event"] == "release")
    from stviz.app.jobs import Yielding
    down = release["wall_event"] - press["wall_rendered"]
    during = [t for t in spins if press["wall_rendered"] < t < release["wall_event"]]
    allowed = 1 + int(down / Yielding.PAUSE_MAX_S)                   # a pause is bounded
    assert len(during) <= allowed, f"the measurement ran {len(during)} steps while the mouse was down"
    assert down > 0.2                                                # (the drag took that long)
    gate.append(True)                                                # let it finish
    monkeypatch.setattr(R, "rule_rows", real)
    assert wait_for(lambda: not busy(page) and "constraints" in rows(page), 120)
    assert app.page.rules.measured == app.call(R.state_key, ses)    # of the state after both drags
