"""The large-graph path in a real window (issue 17, 'in the real window'):
`stviz view` under Xvfb, driven by xdotool through VTK's real event loop
(`iren.Start()`), read back through its --trace lines.

The crowd is small (40 individuals x 61 planes) and goes the large-graph
path because the test lowers the solver's direct limit through the
STVIZ_DIRECT_LIMIT environment variable (stviz.view.run_view), so each test
takes seconds.  Timeouts are failure conditions (the exact solve never
arriving: issue 17 measured 22 minutes of 'exact solve running'), not
timed assertions of speed."""
from __future__ import annotations

import time

import pytest

from solver.dev.synth import marching_group
from solver.io import write_csv

from test_window import Window, xserver  # noqa: F401

N, PLANES = 40, 61

SCENE = """
[scene]
name = "large path"
sample_every = 10
threshold = 0.5

[[clips]]
name = "crowd"
source = "crowd.csv"
fps = 10
"""


@pytest.fixture
def crowd(tmp_path, monkeypatch):
    write_csv(marching_group(N, (PLANES - 1) * 10 + 1, fps=10, path="s", spacing=1.5, jitter=0.05,
                             seed=2), tmp_path / "crowd.csv")
    p = tmp_path / "scene.toml"
    p.write_text(SCENE)
    monkeypatch.setenv("STVIZ_DIRECT_LIMIT", "500")        # 2 440 vertices: the large-graph path
    return p


def _count(w, event):
    return len([r for r in w.lines() if r["event"] == event])


def _quit(w):
    """q; with unsaved edits the window warns once, then q again quits."""
    n = _count(w, "key q")
    w.xdo("key", "q")
    seen = w.wait_for("key q", n + 1)["seen"]
    if not seen["closed"]:
        assert "again quits" in seen["message"]
        w.xdo("key", "q")
    return w.close()


def test_a_drag_on_the_large_graph_path_gets_its_exact_solve_in_the_real_loop(xserver, crowd, tmp_path):
    w = Window(xserver, crowd, tmp_path)
    try:
        probe = {int(v): xy for v, xy in w.ready["probe"].items()}
        v, (x, y) = max(probe.items())                 # a vertex of a late plane
        rel = w.drag(x, y, 30, -20)
        drags = [r for r in w.lines() if r["event"] == "drag"]
        assert drags and {r["state"] for r in drags} == {"preview"}   # the subspace preview
        assert rel["state"] == "preview"               # released: the exact solve is not done yet
        exact = w.wait_for("exact", timeout=90)        # the worker is not starved by the loop
        assert exact["state"] == "exact"
        assert exact["residual"] is not None and exact["residual"] <= 1e-8
        assert exact["wall_rendered"] >= rel["wall_rendered"]
        # the window goes on taking events after adopting it
        w.key("h")
        assert _count(w, "key h") == 1
        assert _quit(w) == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()


def test_pinning_and_releasing_a_whole_plane_leaves_the_window_responsive(xserver, crowd, tmp_path):
    w = Window(xserver, crowd, tmp_path)
    try:
        v, (x, y) = min((int(k), xy) for k, xy in w.ready["probe"].items())
        n = _count(w, "release")
        w.xdo("mousemove", x, y)
        time.sleep(0.2)
        w.xdo("click", 1)
        w.wait_for("release", n + 1)
        sel = w.key("l")                              # select the picked vertex's plane
        assert f"{N} selected" in sel["seen"]["message"]
        pin = w.key("p")
        assert pin["seen"]["constraints"] == N        # the plane is pinned ...
        assert pin["state"] == "pending"              # ... and the handler did not solve it
        follow = w.key("h")                           # the next event is handled
        assert follow["wall_event"] >= pin["wall_rendered"]
        first = w.wait_for("exact", timeout=90)
        assert first["state"] == "exact" and first["residual"] <= 1e-8
        free = w.key("x")                             # release the whole plane
        assert free["seen"]["constraints"] == 0 and free["state"] == "pending"
        w.key("h")
        second = w.wait_for("exact", count=2, timeout=90)
        assert second["state"] == "exact"
        assert _quit(w) == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
