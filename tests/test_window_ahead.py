"""The window prepares ahead in its worker (issue 17): `stviz view` under Xvfb,
driven by xdotool through VTK's real event loop (`iren.Start()`), read back
through its --trace lines and a log of the per-graph parts built.

The crowd is small (40 individuals x 61 planes, one piece of 2 440 vertices);
the window process lowers the solver's limits before it opens (as the
STVIZ_DIRECT_LIMIT tests do, here for the piece-by-piece limits too), so it
goes the large-graph paths in seconds.  To see that the window answers
events while a job runs, and what happens to a gesture that starts before
its job ends, the job is held by a gate (a file the test creates): held
busy on the CPU for the graph's parts, held waiting for the drag.
Timeouts are failure conditions, not timed assertions."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from solver.dev.synth import marching_group
from solver.io import write_csv

from test_window import Window, xserver  # noqa: F401

N, PLANES = 40, 61

SCENE = """
[scene]
name = "ahead"
sample_every = 10
threshold = 0.5

[[clips]]
name = "crowd"
source = "crowd.csv"
fps = 10
"""

PINNED = """
[[constraints]]
op = "pin"
agent = "all"
sample = 0
"""

# the window process: limits lowered, the per-graph parts' builds logged, a gate
LAUNCH = r"""
import json, os, sys, threading, time
import numpy as np
cfg = json.loads(os.environ["STVIZ_TEST_AHEAD"])
import solver.editor as E
from solver import subspace, subspace_base
from solver.edit import direct, pieces
mods = {"E": E, "direct": direct, "pieces": pieces}
for mod, name, value in cfg["limits"]:
    setattr(mods[mod], name, value)
log = open(cfg["builds"], "a")
for cls, name in ((subspace.Subspace, "subspace"), (subspace_base.ReducedBase, "reduced_base")):
    def init(self, *a, _real=cls.__init__, _name=name, **k):
        _real(self, *a, **k)
        log.write(json.dumps({"built": _name, "thread": threading.current_thread().name,
                              "wall": time.time()}) + "\n")
        log.flush()
    cls.__init__ = init
import stviz.app.background as B
gate = cfg.get("gate")
if cfg.get("gated") == "graph":                 # busy on the CPU until the gate opens
    real_run = B._PrepareGraph.run
    def run(self, callback=None):
        out = real_run(self, callback)
        x = np.random.default_rng(0).standard_normal((60, 60))
        while not os.path.exists(gate):
            x = np.linalg.qr(x + 1e-3)[0]
            sum(i * i for i in range(20000))
        return out
    B._PrepareGraph.run = run
elif cfg.get("gated") == "drag":                # the drag's job waits until the gate opens
    real_ahead = B.BackgroundSolve.drag_ahead
    def drag_ahead(self, vertices):
        job = real_ahead(self, vertices)
        if job is not None:
            real_job_run = job.run
            def run(callback=None):
                while not os.path.exists(gate):
                    time.sleep(0.02)
                return real_job_run(callback)
            job.run = run
        return job
    B.BackgroundSolve.drag_ahead = drag_ahead
from stviz.cli import main
sys.exit(main(["view", cfg["scene"], "--trace", cfg["trace"]]))
"""

ITERATIVE = [("E", "DIRECT_LIMIT", 500)]                      # the two-level PCG path
PIECES = [("E", "DIRECT_LIMIT", 500), ("E", "BANDED_ABOVE", 1000),
          ("direct", "KEEP_COLUMNS_ABOVE", 1000), ("pieces", "PREVIEW_ABOVE", 1000)]


class AheadWindow(Window):
    """Window, opened through LAUNCH with `limits` and an optional gate."""

    def __init__(self, display, scene, tmp_path, limits, gated=None):
        self.env = dict(os.environ, DISPLAY=display)
        self.env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
        self.env.pop("STVIZ_DIRECT_LIMIT", None)
        self.display = display
        self.trace = tmp_path / "trace.jsonl"
        self.builds = tmp_path / "builds.jsonl"
        self.gate = tmp_path / "gate"
        self.env["STVIZ_TEST_AHEAD"] = json.dumps({
            "limits": limits, "builds": str(self.builds), "gate": str(self.gate), "gated": gated,
            "scene": str(scene), "trace": str(self.trace)})
        self.proc = subprocess.Popen([sys.executable, "-c", LAUNCH], env=self.env, cwd=tmp_path,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.ready = self.wait_for("ready", timeout=120)

    def built(self):
        if not self.builds.exists():
            return []
        return [json.loads(x) for x in self.builds.read_text().splitlines() if x.strip()]

    def events(self, name):
        return [r for r in self.lines() if r["event"] == name]

    def open_gate(self):
        self.gate.write_text("open")

    def scene_pixels(self):
        """The screen above the status lines (the status text changes by itself)."""
        img = self.screen()
        w, h = self.ready["window"]
        return img[:int(h * 0.8), :w]


def _scene(tmp_path, pinned=False):
    write_csv(marching_group(N, (PLANES - 1) * 10 + 1, fps=10, path="s", spacing=1.5, jitter=0.05,
                             seed=2), tmp_path / "crowd.csv")
    p = tmp_path / "scene.toml"
    p.write_text(SCENE + (PINNED if pinned else ""))
    return p


def _quit(w):
    n = len(w.events("key q"))
    w.xdo("key", "q")
    seen = w.wait_for("key q", n + 1)["seen"]
    if not seen["closed"]:
        assert "again quits" in seen["message"]
        w.xdo("key", "q")
    return w.close()


def _late_free_vertex(w):
    held = set(w.ready["held"])
    return max((int(v), xy) for v, xy in w.ready["probe"].items() if int(v) not in held)


def test_the_graph_is_prepared_in_the_worker_at_opening_while_the_window_answers(xserver, tmp_path):
    w = AheadWindow(xserver, _scene(tmp_path), tmp_path, ITERATIVE, gated="graph")
    try:
        start = w.wait_for("ahead start")
        assert start["job"] == "graph"
        # the job runs (held busy until the gate opens): the window answers meanwhile
        keys = [w.key("h"), w.key("h")]
        assert w.events("ahead done") == []
        for k in keys:
            assert k["wall_event"] > start["wall_event"]
            assert "preparing the solver's per-graph parts" in k["seen"]["solve"]
            assert k["seen"]["solve"].startswith("exact")      # nothing solved: the original, exact
        w.open_gate()
        done = w.wait_for("ahead done", timeout=90)
        assert "error" not in done
        assert done["parts"] == {"subspace": True, "reduced_bases": 2, "trajectory_factors": 2}
        built = w.built()
        assert {b["built"] for b in built} == {"subspace", "reduced_base"}
        assert {b["thread"] for b in built} == {"stviz-ahead-graph"}          # in the worker
        # the first constraint set: a whole plane pinned, solved exactly, nothing per-graph built
        v, (x, y) = min((int(k), xy) for k, xy in w.ready["probe"].items())
        n = len(w.events("release"))
        w.xdo("mousemove", x, y)
        time.sleep(0.2)
        w.xdo("click", 1)
        w.wait_for("release", n + 1)
        # (the click's press may have started the drag's preparation: only the
        # per-graph one must be over)
        assert "per-graph parts" not in w.key("l")["seen"]["solve"]
        pin = w.key("p")
        assert pin["seen"]["constraints"] == N and pin["state"] == "pending"
        exact = w.wait_for("exact", timeout=90)
        assert exact["state"] == "exact" and exact["residual"] <= 1e-8
        assert len(w.built()) == len(built)                   # the first set built no part
        assert _quit(w) == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()


def _press_and_wait_ahead(w, x, y):
    """Press on (x, y) and hold: the press's 'ahead start' line."""
    n, s = len(w.events("press")), len(w.events("ahead start"))
    w.xdo("mousemove", x, y)
    time.sleep(0.2)
    w.xdo("mousedown", 1)
    w.wait_for("press", n + 1)
    return w.wait_for("ahead start", s + 1)


def _move(w, x, y, dx, dy, steps=6):
    n = len(w.events("drag"))
    for k in range(1, steps + 1):
        w.xdo("mousemove", x + dx * k // steps, y + dy * k // steps)
        time.sleep(0.05)
    return w.wait_for("drag", n + 1)


def _release(w):
    m = len(w.events("release"))
    w.xdo("mouseup", 1)
    return w.wait_for("release", m + 1)


def _exact_after_release(w):
    """The release's background exact solve, when it started one, has been adopted."""
    k = w.key("h")
    if "exact solve" in k["seen"]["message"]:          # running, or done already
        assert w.wait_for("exact", timeout=90)["state"] == "exact"
    else:
        assert k["state"] == "exact"


def _opened(w):
    """The opening's graph job (the energies, on the direct path) has ended."""
    assert w.wait_for("ahead start")["job"] == "graph"
    assert "error" not in w.wait_for("ahead done", timeout=90)


def test_a_press_prepares_the_drag_and_its_first_move_is_served_from_it(xserver, tmp_path):
    w = AheadWindow(xserver, _scene(tmp_path, pinned=True), tmp_path, PIECES)
    try:
        assert len(w.ready["held"]) == N
        _opened(w)
        v, (x, y) = _late_free_vertex(w)
        _press_and_wait_ahead(w, x, y)
        start = w.events("ahead start")[-1]
        assert start["job"] == "drag" and start["label"].startswith("the drag of individual")
        done = w.wait_for("ahead done", 2, timeout=90)
        assert done["job"] == "drag" and "error" not in done
        first = _move(w, x, y, 30, -20)
        assert first["first"] is True and first["state"] == "preview"
        assert first["new_solved"] == 0 and first["new_gestures"] == 0     # the prepared gesture
        _release(w)
        _exact_after_release(w)
        assert _quit(w) == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()


def test_a_gesture_before_its_job_ends_is_solved_without_it_and_the_job_adopts_nothing(
        xserver, tmp_path):
    w = AheadWindow(xserver, _scene(tmp_path, pinned=True), tmp_path, PIECES, gated="drag")
    try:
        _opened(w)
        v, (x, y) = _late_free_vertex(w)
        _press_and_wait_ahead(w, x, y)
        assert w.events("ahead start")[-1]["job"] == "drag"
        first = _move(w, x, y, 30, -20)                  # the job is held: nothing prepared
        assert first["first"] is True and first["new_solved"] >= 1
        drags = w.events("drag")
        assert all(r["state"] in ("preview", "exact") for r in drags)
        _release(w)
        _exact_after_release(w)
        n_exact = len(w.events("exact"))
        k = w.key("h")
        assert k["seen"]["solve"].startswith("exact") and "preparing the drag" in k["seen"]["solve"]
        shown = w.scene_pixels()
        w.open_gate()
        done = w.wait_for("ahead done", 2, timeout=90)
        assert done["job"] == "drag" and "error" not in done and done["state"] == "exact"
        assert np.array_equal(w.scene_pixels(), shown)           # what is shown did not move
        after = w.key("h")
        assert after["seen"]["solve"] == "exact"                 # the job gone, its answer not taken
        assert len(w.events("exact")) == n_exact
        assert _quit(w) == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
