"""Issue 12's edit model: constraints stay live through the postprocess, and what a
session saves replays to the same result from the command line."""
import os
import subprocess
import sys

import numpy as np

from solver.io import read_motion, write_csv
from solver.scene.replay import run_scene
from solver.scene.document import load_scene
from solver.dev.synth import marching_group
from stviz.session import Session

from conftest import ROOT, SCENES


def test_a_scene_ending_with_collisions_keeps_its_pins_through_a_drag(tmp_path):
    ses = Session.open(SCENES / "bumping.toml", save_as=tmp_path / "bumping.toml")
    g = ses.graph
    pins = ses.editor.pinned()
    first = [v for v in pins if g.vsample[v] == 0]
    assert len(first) == 4                            # the file's plane-0 pins are live
    n = g.motion.index_of(3)
    v = int(g.vid[g.T - 1, n])                        # someone on the last plane
    ses.end_drag({v: ses.editor.positions[v] + 1.5})
    ses.run_postprocess()
    src = ses.timeline_before.motion()
    out = ses.motion()

    def at_plane0(m):
        return np.array([m.positions[g.sample_frames[0], m.index_of(g.ids[g.vagent[u]])]
                         for u in first])

    assert np.abs(at_plane0(out) - at_plane0(src)).max() < 1e-9
    saved = ses.save()
    for c in ("sample_every = 30", "# Each group is bent"):      # the file's own lines
        assert c in saved.read_text()
    replay = run_scene(load_scene(saved)).motion
    assert np.abs(at_plane0(replay) - at_plane0(src)).max() < 1e-9
    np.testing.assert_array_equal(replay.positions, out.positions)


def test_a_trajectory_files_edits_replay_with_stviz_apply(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    src = tmp_path / "walk.csv"
    write_csv(marching_group(6, 61, fps=10, path="s", spacing=2.0), src)
    ses = Session.open(src, fps=10)
    g = ses.graph
    ses.set_constraints([("pin", int(v), None) for v in g.vid[0][g.vid[0] >= 0]])
    v = int(g.vid[-1, 2])
    ses.end_drag({v: g.pos[v] + 2j})
    ses.save()
    mine = tmp_path / "mine.csv"
    write_csv(ses.motion(), mine)
    out = tmp_path / "applied.csv"
    r = subprocess.run([sys.executable, "-m", "stviz", "apply", str(src), "--fps", "10", "-o", str(out)],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})   # this checkout, not an install
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stdout and "continuing the scene saved in" in r.stderr
    assert out.read_text() == mine.read_text()
    a = read_motion(out, fps=10)
    assert np.abs(a.positions[-1, 2] - read_motion(src, fps=10).positions[-1, 2]).max() > 1.0
