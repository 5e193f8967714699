"""The path tool as a person uses it: `stviz view` in a real X window (Xvfb),
real clicks from xdotool through the event loop (iren.Start()): 'a' in the
plan view, four clicks, Enter; a handle dragged; saved; the saved scene's
crowd follows the drawn curve."""
import time

import numpy as np
import pytest

from solver.dev.synth import marching_group
from solver.io import write_csv
from solver.scene.document import load_scene
from solver.scene.path import Curve
from solver.scene.replay import run_scene

from test_window import Window, xserver  # noqa: F401

SCENE = """
# drawn by the path tool
[scene]
name = "window path"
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


def count(w, event):
    return len([r for r in w.lines() if r["event"] == event])


def to_px(basis, x, y):
    o, ex, ey = (np.array(basis[k]) for k in ("origin", "ex", "ey"))
    p = o + x * (ex - o) + y * (ey - o)
    return int(round(p[0])), int(round(p[1]))


def test_a_path_drawn_by_clicks_is_followed_and_its_handle_moves(xserver, tmp_path):
    write_csv(marching_group(6, 121, fps=10, spacing=1.0, columns=3), tmp_path / "group.csv")
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    w = Window(xserver, scene, tmp_path)
    try:
        w.key("5")
        for _ in range(13):
            w.key("bracketleft")
        w.key("bracketright")
        w.key("bracketright")                       # plane 3: frame 20
        w.key("a")
        basis = w.wait_for("path start")["plane_px"]
        for k, (x, y) in enumerate(CLICKS):
            px, py = to_px(basis, x, y)
            w.xdo("mousemove", px, py)
            time.sleep(0.1)
            w.xdo("click", 1)
            w.wait_for("path point", k + 1)
        w.key("Return")
        made = w.wait_for("path")["entry"]
        assert made["frames"] == [20, 120] and len(made["points"]) == 4
        assert np.abs(np.array(made["points"]) - CLICKS).max() < 0.1      # a pixel is ~2 cm
        before = w.screen()
        # drag the third handle 2 m up
        hx, hy = to_px(basis, *CLICKS[2])
        tx, ty = to_px(basis, CLICKS[2][0], CLICKS[2][1] + 2.0)
        w.xdo("mousemove", hx, hy)
        time.sleep(0.2)
        w.xdo("mousedown", 1)
        for k in range(1, 7):
            w.xdo("mousemove", hx + (tx - hx) * k // 6, hy + (ty - hy) * k // 6)
            time.sleep(0.05)
        w.wait_for("path drag")
        w.xdo("mouseup", 1)
        moved = w.wait_for("path handle")
        assert abs(moved["k"] - 2) == 0 and abs(moved["at"][1] - 4.0) < 0.1
        after = w.screen()
        assert np.abs(after.astype(int) - before).max(axis=2).mean() > 0.001   # redrawn
        import imageio.v3 as iio
        iio.imwrite(tmp_path / "path-window.png", after)
        w.key("s")
        w.key("q")
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
    text = scene.read_text()
    assert "# drawn by the path tool" in text
    s = load_scene(scene)
    (op,) = [c for c in s.constraints if c["op"] == "path"]
    assert op["agent"] == "all" and op["curve"] == "spline" and abs(op["points"][2][1] - 4.0) < 0.1
    res = run_scene(s)
    m = res.motion
    c = np.nanmean(m.positions[np.arange(20, 121, 10)], axis=1)
    assert Curve(op["points"], "spline").distance(c[:, 0] + 1j * c[:, 1]).max() < 0.1
    assert abs(complex(*c[-1]) - complex(*op["points"][-1])) < 0.1       # walked to its end
