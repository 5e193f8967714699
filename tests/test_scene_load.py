"""SCENE loading, --window, and the edits file of `stviz view` / `stviz shot`."""
import json

import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.io import write_csv
from solver.synth import marching_group
from stviz.edits import apply_edits, read_edits
from stviz.load import load_scene, parse_window
from stviz.session import open_session


@pytest.fixture
def csv(tmp_path):
    path = tmp_path / "group.csv"
    write_csv(marching_group(6, 61, fps=10, path="arc", spacing=2.0), path)
    return path


def test_load_scene_names_a_missing_or_unreadable_path(tmp_path):
    for bad, what in ((tmp_path / "none.txt", "no such scene file"), (tmp_path, "directory")):
        with pytest.raises(StvizError, match=what) as e:
            load_scene(bad)
        assert str(bad) in str(e.value)
    (tmp_path / "s.toml").write_text("x = 1\n")
    with pytest.raises(StvizError, match="TOML"):
        load_scene(tmp_path / "s.toml")


def test_load_scene_reads_trajectories_without_obstacles_or_edits(csv):
    motion, obstacles, edits = load_scene(csv, fps=10)
    assert motion.positions.shape == (61, 6, 2) and obstacles == [] and edits is None


@pytest.mark.parametrize("text, rows", [("10:40", (10, 40)), (":30", (0, 30)), ("20:", (20, 61)),
                                        ("1s:3.5s", (10, 35)), ("2s:", (20, 61))])
def test_window_takes_frame_indices_or_seconds(csv, text, rows):
    motion = load_scene(csv, fps=10).motion
    assert parse_window(text, motion) == rows


@pytest.mark.parametrize("text", ["10", "40:10", "0:99", "a:b", "1.5:20"])
def test_window_rejects_what_it_cannot_cut(csv, text):
    with pytest.raises(StvizError):
        parse_window(text, load_scene(csv, fps=10).motion)


def test_edits_file_keeps_its_window_and_sampling(csv, tmp_path):
    edits = tmp_path / "e.json"
    s = open_session(csv, fps=10, window="10:51", sample_every=5, edits=edits)
    assert s.graph.T == 9
    s.editor.pin(0, 0)
    s.editor.drag(3, s.graph.T - 1, (1.0, 2.0))
    s.editor.solve()
    s.save()
    again = open_session(csv, fps=10, edits=edits)      # window and sampling come back
    assert again.window == (10, 51) and again.graph.sample_every == 5
    assert again.editor.fixed == s.editor.fixed and again.loaded_edits == 2
    np.testing.assert_allclose(again.editor.positions, s.editor.positions, atol=1e-9)
    with pytest.raises(StvizError, match="window"):
        open_session(csv, fps=10, window="0:40", edits=edits)
    with pytest.raises(StvizError, match="sample-every"):
        open_session(csv, fps=10, sample_every=3, edits=edits)


def test_bad_edits_files_are_named(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(StvizError, match="bad.json"):
        read_edits(bad)
    bad.write_text(json.dumps({"format": "stviz-edits", "version": 1,
                               "edits": [{"op": "teleport", "agent": 0, "sample": 0}]}))
    doc = read_edits(bad)
    g = MotionGraph(marching_group(3, 31, fps=10))
    with pytest.raises(StvizError, match=r"bad.json: edit 1 \(teleport\)"):
        apply_edits(Editor(g), doc)
