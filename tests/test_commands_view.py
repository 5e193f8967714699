"""stviz.commands.view (`stviz view SCENE`): what the view would write is
checked before anything opens -- a --trace that is not a trace (or is the
scene), a --save-as that is not .toml or is the source -- and without a
display the command says so in one line; each exits 2 and writes nothing."""
from __future__ import annotations

import pytest

from solver.dev.synth import two_rows
from solver.io import write_csv
from stviz import backend
from stviz.cli import main
from stviz.commands import view  # noqa: F401  (the module under test: run via main)


@pytest.fixture
def no_display(monkeypatch, tmp_path):
    monkeypatch.setattr(backend, "_checked", {})
    monkeypatch.setenv("DISPLAY", "")
    monkeypatch.delenv("DISPLAY")
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "")       # recorded, so restored after
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW")
    monkeypatch.chdir(tmp_path)                 # where a trajectory file's scene would be saved
    src = tmp_path / "rows.csv"
    write_csv(two_rows(), src)
    return src


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stviz: error:"), err
    return err[0]


def _files(d):
    return sorted(p.name for p in d.iterdir())


def test_without_a_display_one_line_and_nothing_written(no_display, tmp_path, capsys):
    assert main(["view", str(no_display), "--fps", "30"]) == 2
    assert "needs a display and DISPLAY is not set" in _err_line(capsys)
    assert _files(tmp_path) == ["rows.csv"]


def test_without_a_display_after_an_off_screen_image_in_the_process(no_display, rendering, monkeypatch,
                                                                     tmp_path, capsys):
    monkeypatch.setattr(backend, "_checked", {})
    backend.check_backend()                     # what a shot or a movie earlier in the process does
    assert main(["view", str(no_display), "--fps", "30"]) == 2
    assert "needs a display" in _err_line(capsys)


def test_a_trace_over_another_file_or_the_scene_is_refused_first(no_display, tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("keep me\n")
    assert main(["view", str(no_display), "--fps", "30", "--trace", str(notes)]) == 2
    assert "not a trace file of stviz" in _err_line(capsys) and notes.read_text() == "keep me\n"
    before = no_display.read_bytes()
    assert main(["view", str(no_display), "--fps", "30", "--trace", str(no_display)]) == 2
    _err_line(capsys)
    assert no_display.read_bytes() == before
    assert _files(tmp_path) == ["notes.txt", "rows.csv"]


@pytest.mark.parametrize("name", ["edited.csv", "rows.csv"])
def test_a_save_as_that_is_not_a_scene_or_is_the_source_is_refused(no_display, tmp_path, capsys, name):
    before = no_display.read_bytes()
    assert main(["view", str(no_display), "--fps", "30", "--save-as", str(tmp_path / name)]) == 2
    _err_line(capsys)
    assert no_display.read_bytes() == before and _files(tmp_path) == ["rows.csv"]
