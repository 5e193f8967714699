"""stviz.app.opening (and the old address stviz.session): opening a scene for a
session.  Measured: the old import path gives the same objects; --window
bounds parse to the rows they name and bad ones are refused naming the cause."""
from __future__ import annotations

import pytest

import stviz.session as old
from solver.errors import StvizError
from solver.dev.synth import two_rows
from stviz.app import opening, session


def test_the_old_address_hands_on_the_same_objects():
    assert old.Session is session.Session and old.open_session is session.open_session
    for name in ("parse_window", "check_save_as", "is_scene_file", "saved_scenes", "scene_name",
                 "default_scene_path"):
        assert getattr(old, name) is getattr(opening, name)


@pytest.mark.parametrize("text, rows", [("10:20", (10, 20)), (":1s", (0, 30)), ("1s:", (30, 91)),
                                        ("0.5s:2s", (15, 60)), (" 3 : 4 ", (3, 4))])
def test_a_window_names_rows(text, rows):
    assert opening.parse_window(text, two_rows(91, fps=30)) == rows


@pytest.mark.parametrize("text, cause", [("10", "START:STOP"), ("1:2:3", "START:STOP"),
                                         ("a:5", "neither"), ("2.5:9", "integer"),
                                         ("20:10", "outside"), ("0:92", "outside"),
                                         ("1" * 40 + ":", "digit")])
def test_a_bad_window_is_refused_naming_why(text, cause):
    with pytest.raises(StvizError, match=cause):
        opening.parse_window(text, two_rows(91, fps=30))


def test_a_trajectory_scene_is_named_after_its_file(tmp_path):
    assert opening.scene_name("/x/zara01.csv.gz") == "zara01.scene.toml"
    assert opening.scene_name(".hidden") == "scene.scene.toml"
    assert opening.is_scene_file(tmp_path / "a.TOML") and not opening.is_scene_file("a.csv")
