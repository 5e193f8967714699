"""The page's drag against the walkable area (stviz.app.walkable through the
window's own release, stviz.serve.page.PageView): in real Chromium on the
bundled building, a vertex dragged onto the column is refused on release,
the page's status names the individual and frame, nothing is added to the
layer and the crowd is back where it was; a drag that stays inside goes
through."""
from __future__ import annotations

import time

import numpy as np
import pytest

from serve_common import copy_scene, drag, lines, open_page, page_pixel, playwright_or_skip, wait_for

COLUMN = (2.5, 2.0)


@pytest.fixture(scope="module")
def served(tmp_path_factory, rendering):
    sync_playwright = playwright_or_skip()
    from serve_common import ARGS, CHROMIUM
    from stviz.app.session import Session
    from stviz.serve import App

    tmp = tmp_path_factory.mktemp("pagewalls")
    ses = Session.open(copy_scene(tmp, "building.toml", ("building.sqlite",)))
    trace = tmp / "page.trace"
    fh = open(trace, "a", encoding="utf-8")
    app = App(ses, port=0, trace=fh)
    url = app.start()
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    page = open_page(browser, url)
    yield {"app": app, "ses": ses, "page": page, "trace": trace}
    browser.close()
    pw.stop()
    app.stop()
    fh.close()


def test_a_drag_released_on_the_column_is_refused_in_the_page(served):
    s = served
    page, app, ses = s["page"], s["app"], s["ses"]
    got = wait_for(lambda: [r for r in lines(s["trace"]) if r["event"] == "ready"], 30)
    assert got, "no 'ready' trace line"
    r = got[0]
    g = ses.graph
    free = [int(v) for v in r["probe"] if int(v) not in r["held"] and 0 < g.vsample[int(v)] < 20]
    assert free
    v = free[0]
    x, y = r["probe"][str(v)]
    view = app.page.view
    before = app.call(lambda: ses.positions.copy())
    layer = app.call(lambda: dict(ses.layer.items()))
    # press on the probed vertex; the drag is of the one the press took (drawn over it)
    page.mouse.move(x, y)
    page.mouse.down()
    assert wait_for(lambda: app.call(lambda: view._press is not None), 10)
    v = app.call(lambda: view._press[2])
    assert v not in r["held"]
    cx, cy = app.call(page_pixel, view, r["view"], *COLUMN, float(view.builder.z[v]))
    for k in range(1, 13):
        page.mouse.move(x + (cx - x) * k / 12, y + (cy - y) * k / 12)
        time.sleep(0.03)
    time.sleep(0.3)
    assert app.call(lambda: abs(ses.positions[v] - complex(*COLUMN))) < 0.3   # the preview is there
    page.mouse.up()
    status = page.locator(".stviz-status")
    assert wait_for(lambda: "error: the drag of individual" in status.inner_text(), 20), status.inner_text()
    text = status.inner_text()
    tid, frame = app.call(ses.vertex_key, v)
    assert f"the drag of individual {tid} at frame {frame} lies outside the walkable area" in text
    assert app.call(lambda: dict(ses.layer.items())) == layer
    assert wait_for(lambda: np.abs(app.call(lambda: ses.positions.copy()) - before).max() < 1e-9, 20)
    # a short drag that stays inside goes through
    drag(page, x, y, 6, 0)
    assert wait_for(lambda: app.call(lambda: v in ses.dragged()), 20)
    assert "error" not in status.inner_text()
