"""The editor as a person uses it: `stviz view` in a real X window (Xvfb), driven
by real input events from xdotool, its screen read back over X (python-xlib).

The window writes a trace (--trace): a 'ready' line with where some vertices
are drawn, then one line per event with when its frame was rendered.  Skipped
where Xvfb or xdotool is missing, except in CI (.ci/run installs them).
"""
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from solver.scene.replay import run_scene
from solver.scene.document import load_scene
from solver.io import write_csv
from solver.dev.synth import marching_group

SCENE = """
# a hand-written scene: its comments survive saving
[scene]
name = "window test"
sample_every = 10
threshold = 0.5

[[clips]]
name = "crowd"
source = "group.csv"
fps = 10

# the first plane held
[[constraints]]
op = "pin"
agent = "all"
sample = 0

[[post]]
op = "collisions"
"""


@pytest.fixture(scope="module")
def xserver():
    need = [shutil.which("Xvfb"), shutil.which("xdotool")]
    if not all(need):
        if os.environ.get("CI"):
            pytest.fail("Xvfb and xdotool are needed in CI (.ci/run installs them)")
        pytest.skip("Xvfb or xdotool not installed")
    pytest.importorskip("Xlib")
    # Xvfb picks a free display itself and writes its number to the pipe, so
    # two test runs at once never share (or fight over) a display
    rd, wr = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(wr), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, pass_fds=(wr,))
    os.close(wr)
    with os.fdopen(rd) as f:
        number = f.readline().strip()
    if not number.isdigit():
        proc.kill()
        pytest.fail("Xvfb did not start (no display number on -displayfd)")
    disp = f":{number}"
    yield disp
    proc.terminate()
    proc.wait(timeout=10)


class Window:
    """`stviz view SCENE` on the X server, and what xdotool does to it."""

    def __init__(self, display, scene, tmp_path, size=(900, 640)):
        self.env = dict(os.environ, DISPLAY=display)
        self.env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
        self.display = display
        self.trace = tmp_path / "trace.jsonl"
        self.proc = subprocess.Popen([sys.executable, "-m", "stviz", "view", str(scene), "--trace",
                                      str(self.trace)], env=self.env, cwd=tmp_path,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.ready = self.wait_for("ready", timeout=120)

    def lines(self):
        if not self.trace.exists():
            return []
        return [json.loads(x) for x in self.trace.read_text().splitlines() if x.strip()]

    def wait_for(self, event, count=1, timeout=20.0):
        t0 = time.time()
        while time.time() - t0 < timeout:
            got = [r for r in self.lines() if r["event"] == event]
            if len(got) >= count:
                return got[count - 1]
            if self.proc.poll() is not None:
                out, err = self.proc.communicate()
                pytest.fail(f"stviz view exited {self.proc.returncode} before '{event}': {err[-800:]}")
            time.sleep(0.05)
        pytest.fail(f"no '{event}' in the trace after {timeout} s")

    def xdo(self, *args):
        subprocess.run(["xdotool", *map(str, args)], env=self.env, check=True, timeout=20)

    def key(self, sym):
        n = len([r for r in self.lines() if r["event"] == f"key {sym}"])
        self.xdo("key", sym)
        if sym != "q":
            return self.wait_for(f"key {sym}", n + 1)

    def screen(self) -> np.ndarray:
        from Xlib import X, display
        d = display.Display(self.display)
        root = d.screen().root
        g = root.get_geometry()
        img = root.get_image(0, 0, g.width, g.height, X.ZPixmap, 0xFFFFFFFF)
        d.close()
        # a 24-bit ZPixmap is B, G, R, X per pixel: give RGB
        return np.frombuffer(img.data, np.uint8).reshape(g.height, g.width, 4)[..., 2::-1].copy()

    def drag(self, x, y, dx, dy, steps=8):
        n = len([r for r in self.lines() if r["event"] == "drag"])
        self.xdo("mousemove", x, y)
        time.sleep(0.2)
        self.xdo("mousedown", 1)
        for k in range(1, steps + 1):
            self.xdo("mousemove", x + dx * k // steps, y + dy * k // steps)
            time.sleep(0.05)
        self.wait_for("drag", n + 1)
        m = len([r for r in self.lines() if r["event"] == "release"])
        self.xdo("mouseup", 1)
        return self.wait_for("release", m + 1)

    def close(self, timeout=20.0):
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return None


@pytest.fixture
def scene(tmp_path):
    write_csv(marching_group(6, 61, fps=10, path="s", spacing=2.0, jitter=0.05, seed=1),
              tmp_path / "group.csv")
    p = tmp_path / "scene.toml"
    p.write_text(SCENE)
    return p


def test_q_quits_the_window(xserver, scene, tmp_path):
    w = Window(xserver, scene, tmp_path)
    assert w.ready["window"][0] > 100 and w.ready["probe"]
    w.key("q")
    assert w.close() == 0


def test_a_real_mouse_drag_edits_against_the_live_pins_and_saves(xserver, scene, tmp_path):
    w = Window(xserver, scene, tmp_path)
    try:
        held = set(w.ready["held"])
        assert len(held) == 6                        # the file's pins are live in the window
        free = {int(v): xy for v, xy in w.ready["probe"].items() if int(v) not in held}
        v, (x, y) = max(free.items())               # a vertex of a late plane
        before = w.screen()
        w.drag(x, y, 40, -25)
        drags = [r for r in w.lines() if r["event"] == "drag"]
        assert drags and all(r["ms"] > 0 for r in drags)
        after = w.screen()
        assert np.abs(after.astype(int) - before).max(axis=2).mean() > 0.002   # the screen changed
        w.key("s")
        w.key("q")
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
    text = scene.read_text()
    assert "# the first plane held" in text and "# a hand-written scene" in text
    s = load_scene(scene)
    kinds = [c["op"] for c in s.constraints]
    assert kinds == ["pin", "drag"]
    # the saved scene replays with the first plane where it was, to 1e-9 m (the
    # collision pass holds the pins), and the drag target met
    res = run_scene(s)
    g = res.stage.graph
    src = res.composed.motion().positions[0]
    out = res.motion.positions[0]
    assert np.nanmax(np.abs(out - src)) < 1e-9
    drag = s.constraints[1]
    f = drag["frame"] - res.motion.frame0
    n = res.motion.index_of(drag["agent"])
    assert np.linalg.norm(res.stage.motion().positions[f, n] - drag["at"]) < 1e-9
    assert g.V > 0


def test_q_with_unsaved_edits_asks_once(xserver, scene, tmp_path):
    w = Window(xserver, scene, tmp_path)
    held = set(w.ready["held"])
    v, (x, y) = next((int(k), xy) for k, xy in w.ready["probe"].items() if int(k) not in held)
    w.drag(x, y, 20, 10)
    w.key("q")
    time.sleep(1.0)
    assert w.proc.poll() is None                     # warned, still open
    w.key("q")
    assert w.close() == 0
    assert "[[constraints]]" in scene.read_text() and "drag" not in scene.read_text()


def test_keys_1_to_5_give_different_cameras(xserver, scene, tmp_path):
    w = Window(xserver, scene, tmp_path)
    try:
        shots = {}
        for k in "12345":
            w.key(k)
            time.sleep(0.2)
            shots[k] = w.screen()
        for a in shots:
            for b in shots:
                if a < b:
                    diff = np.abs(shots[a].astype(int) - shots[b]).max(axis=2)
                    assert (diff > 30).mean() > 0.01, f"keys {a} and {b} gave the same picture"
        w.key("q")
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
