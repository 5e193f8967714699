"""What the `stviz serve` tests share: a real Chromium (Debian's /usr/bin/chromium)
driven by Playwright, and the trace's lines.  Missing pieces skip the tests on a
developer's machine and fail them in CI, where .ci/run installs them."""
from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]
SCENES = Path(__file__).resolve().parent.parent / "scenes"


def need(what: str, ok: bool):
    if ok:
        return
    if os.environ.get("CI"):
        pytest.fail(f"stviz serve tests need {what} in CI")
    pytest.skip(f"{what} not available")


def playwright_or_skip():
    try:
        from playwright.sync_api import sync_playwright
        import trame, trame_pyvista, trame_vuetify  # noqa: F401
    except ImportError as e:
        need(f"{e.name} (pip install -e '.[test]')", False)
    need(CHROMIUM, Path(CHROMIUM).exists())
    return sync_playwright


def copy_scene(tmp_path, name="fig3.toml", motions=("fig3.csv.gz",)) -> Path:
    """A bundled scene and its motions copied to `tmp_path` (saving writes it)."""
    (tmp_path / "motions").mkdir(exist_ok=True)
    for m in motions:
        shutil.copy(SCENES / "motions" / m, tmp_path / "motions" / m)
    out = tmp_path / name
    shutil.copy(SCENES / name, out)
    return out


def lines(path) -> list[dict]:
    return [json.loads(ln) for ln in Path(path).read_text("utf-8").splitlines() if ln.strip()]


def wait_for(fn, timeout=60.0, every=0.1):
    """fn()'s first true value within `timeout` seconds (else the last one)."""
    end = time.monotonic() + timeout
    while True:
        value = fn()
        if value or time.monotonic() > end:
            return value
        time.sleep(every)


def page_pixel(view, rect, wx, wy, wz):
    """Where world point (wx, wy, wz) is drawn in the page: pixels in the page's
    coordinates (rect: the view element's [left, top, width, height], the trace's
    'ready' line; the page's y runs down from the view's top, VTK's h - y).  Run
    on the server's thread (App.call)."""
    left, top, width, height = rect
    w, h = view.plotter.window_size
    view.renderer.SetWorldPoint(wx, wy, wz, 1.0)
    view.renderer.WorldToDisplay()
    xd, yd, _ = view.renderer.GetDisplayPoint()
    return left + xd * width / w, top + (h - yd) * height / h


def vertex_pixel(view, rect, positions, u):
    """page_pixel of vertex u at `positions` ((V,) complex) in its plane."""
    p = complex(positions[u])
    return page_pixel(view, rect, p.real, p.imag, float(view.builder.z[u]))


def open_page(browser, url, width=1280, height=800):
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(url)
    page.wait_for_function("window.stviz && window.stviz.ready", timeout=90_000)
    return page


def drag(page, x, y, dx, dy, steps=12, pause=0.03):
    """A left-button drag from page pixel (x, y) by (dx, dy) in `steps` moves."""
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(x + dx * k / steps, y + dy * k / steps)
        time.sleep(pause)                # vtk.js sends a move only within 200 ms of the last
    time.sleep(0.3)                      # (and at most one per 16 ms)
    page.mouse.up()
