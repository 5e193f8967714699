"""Opening SCENE in a session (view, shot, apply): a trajectory file is a one-clip
scene, --window, saving as ./NAME.scene.toml and continuing it, and the older
JSON edits file read once and converted (issue 12)."""
import json

import numpy as np
import pytest

from solver import StvizError
from solver.io import read_motion, write_csv
from solver.scene.replay import run_scene
from solver.scene.document import load_scene
from solver.dev.synth import marching_group
from stviz.session import Session, parse_window


@pytest.fixture
def csv(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "group.csv"
    write_csv(marching_group(6, 61, fps=10, path="arc", spacing=2.0), path)
    return path


def test_opening_names_a_missing_or_unreadable_path(tmp_path):
    for bad, what in ((tmp_path / "none.txt", "no such trajectory file"),
                      (tmp_path, "directory")):
        with pytest.raises(StvizError, match=what) as e:
            Session.open(bad)
        assert str(bad) in str(e.value)
    (tmp_path / "s.toml").write_text("x = 1\n")
    with pytest.raises(StvizError, match="unknown key 'x'"):
        Session.open(tmp_path / "s.toml")


def test_a_csv_without_fps_names_the_option(csv):
    with pytest.raises(StvizError, match="--fps"):
        Session.open(csv)


def test_a_trajectory_file_is_a_one_clip_scene(csv):
    ses = Session.open(csv, fps=10)
    assert ses.graph.N == 6 and ses.graph.T == 7 and ses.clip_names == ["group"]
    assert ses.editor.n_constraints == 0


@pytest.mark.parametrize("text, rows", [("10:40", (10, 40)), (":30", (0, 30)), ("20:", (20, 61)),
                                        ("1s:3.5s", (10, 35)), ("2s:", (20, 61))])
def test_window_takes_frame_indices_or_seconds(csv, text, rows):
    assert parse_window(text, read_motion(csv, fps=10)) == rows


@pytest.mark.parametrize("text", ["10", "40:10", "0:99", "a:b", "1.5:20"])
def test_window_rejects_what_it_cannot_cut(csv, text):
    with pytest.raises(StvizError):
        parse_window(text, read_motion(csv, fps=10))


def test_saving_a_trajectory_file_writes_a_scene_that_opening_it_continues(csv, tmp_path):
    before = csv.read_bytes()
    ses = Session.open(csv, fps=10, window="10:51", sample_every=5)
    g = ses.graph
    assert g.T == 9
    ses.set_constraints([("pin", int(v), None) for v in g.vid[0][g.vid[0] >= 0]])
    v = int(g.vid[-1, 3])
    ses.end_drag({v: complex(1.0, 2.0)})
    out = ses.save()
    assert out == tmp_path / "group.scene.toml" and csv.read_bytes() == before
    again = Session.open(csv, fps=10)               # continues the saved scene
    assert any("continuing" in m for m in again.messages)
    assert again.graph.sample_every == 5 and again.graph.motion.n_frames == 41
    assert again.editor.fixed == ses.editor.fixed
    np.testing.assert_allclose(again.editor.positions, ses.editor.positions, atol=0)
    # the saved scene replays to the session's result, bit for bit
    res = run_scene(load_scene(out))
    assert np.array_equal(res.motion.positions, ses.motion().positions, equal_nan=True)
    # 7 pins of one plane are one compact entry
    text = out.read_text()
    assert text.count("[[constraints]]") == 2 and "frame = 0" in text


def test_an_older_edits_file_is_read_once_and_converted(csv, tmp_path):
    old = tmp_path / "group.edits.json"
    old.write_text(json.dumps({
        "format": "stviz-edits", "version": 1, "scene": str(csv), "fps": 10,
        "window": [10, 51], "sample_every": 5, "alpha": 1.0, "beta": 1.0,
        "edits": [{"op": "pin", "agent": 0, "sample": 0, "at": [0.5, 0.0]},
                  {"op": "drag", "agent": 3, "sample": 8, "at": [1.0, 2.0]}],
        "adjustments": {"prune_factor": None, "removed_edges": [], "added_edges": []}}))
    ses = Session.open(csv, fps=10)
    assert any("converted 2 constraints" in m for m in ses.messages)
    assert ses.graph.T == 9 and ses.editor.n_constraints == 2
    v = ses.graph.vertex(3, 8)
    assert abs(ses.editor.positions[v] - complex(1.0, 2.0)) < 1e-12
    out = ses.save()
    assert load_scene(out).constraints and old.exists()


def test_bad_edits_files_are_named(csv, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(StvizError, match="bad.json"):
        Session.open(csv, fps=10, edits=bad)
    bad.write_text(json.dumps({"format": "stviz-edits", "version": 1,
                               "edits": [{"op": "teleport", "agent": 0, "sample": 0}]}))
    with pytest.raises(StvizError, match=r"bad.json: entry 1 of \"edits\""):
        Session.open(csv, fps=10, edits=bad)
