"""stviz/paths.py: where each trajectory file's edits were saved is recorded
per source (newest first, at most MAX_RECORDED, the same for every spelling
of the source), in the state folder the environment names, or not at all."""
import os
from pathlib import Path

import pytest

from solver.errors import StvizError
from stviz import paths


@pytest.fixture
def state(tmp_path, monkeypatch):
    d = tmp_path / "state"
    monkeypatch.setenv("STVIZ_STATE_DIR", str(d))
    return d


def test_the_state_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("STVIZ_STATE_DIR", "")
    assert paths.state_dir() is None
    assert paths.remember_scene(tmp_path / "a.csv", tmp_path / "a.scene.toml") is False
    assert paths.recorded_scenes(tmp_path / "a.csv") == []
    monkeypatch.delenv("STVIZ_STATE_DIR")
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "xdg"))
    assert paths.state_dir() == tmp_path / "xdg" / "stviz"
    monkeypatch.delenv("XDG_STATE_HOME")
    assert paths.state_dir() == Path(os.path.expanduser("~")) / ".local" / "state" / "stviz"


def test_saves_are_recorded_newest_first_without_repeats(state, tmp_path, monkeypatch):
    src = tmp_path / "walk.csv"
    src.write_text("x")
    a, b = tmp_path / "a.scene.toml", tmp_path / "b.scene.toml"
    assert paths.remember_scene(src, a) and paths.remember_scene(src, b) and paths.remember_scene(src, a)
    assert paths.recorded_scenes(src) == [a.resolve(), b.resolve()]
    # another spelling of the same source finds the same record, another source none
    monkeypatch.chdir(tmp_path)
    assert paths.recorded_scenes("walk.csv") == [a.resolve(), b.resolve()]
    assert paths.recorded_scenes(tmp_path / "other.csv") == []


def test_at_most_max_recorded_are_kept(state, tmp_path):
    src = tmp_path / "s.csv"
    for k in range(paths.MAX_RECORDED + 5):
        paths.remember_scene(src, tmp_path / f"{k}.scene.toml")
    got = paths.recorded_scenes(src)
    assert len(got) == paths.MAX_RECORDED
    assert got[0].name == f"{paths.MAX_RECORDED + 4}.scene.toml"


def test_a_damaged_record_reads_as_none_and_is_rewritten(state, tmp_path):
    src = tmp_path / "s.csv"
    paths.remember_scene(src, tmp_path / "x.scene.toml")
    (record,) = (state / "saved-scenes").iterdir()
    for junk in ("{not json", '{"scenes": 3}', '{"scenes": [1, null, "ok"]}', "[]"):
        record.write_text(junk)
        assert paths.recorded_scenes(src) in ([], [Path("ok")])
    assert paths.remember_scene(src, tmp_path / "y.scene.toml")
    assert paths.recorded_scenes(src)[0].name == "y.scene.toml"


def test_an_unwritable_state_folder_is_not_an_error(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("STVIZ_STATE_DIR", str(blocker / "under"))
    assert paths.remember_scene(tmp_path / "s.csv", tmp_path / "s.scene.toml") is False


def test_bundled_names_a_missing_scene():
    assert paths.bundled(next(p.name for p in paths.SCENES.iterdir())).exists()
    with pytest.raises(StvizError) as e:
        paths.bundled("no-such.scene.toml")
    assert "no-such.scene.toml" in str(e.value)
