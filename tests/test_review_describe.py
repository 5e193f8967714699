"""stviz.review.describe: the scene in words, from its own layers -- every
compose, constraint and post entry is named with its individuals, counts,
times and amounts; the description comes from [scene] or the file's leading
comment; the sources name their files and sizes."""
from pathlib import Path
from types import SimpleNamespace

import pytest

from solver.dev.synth import marching_group
from solver.io import write_csv
from solver.scene.document import load_scene
from solver.scene.replay import composed, edit_stage
from stviz.review import describe
from stviz.review.describe import (changes_in_words, compose_phrases, constraint_phrases,
                                   leading_comment, post_phrases, solver_phrase, sources, what_it_is)

SCENE = """# Five walkers in a row.
# Two lines of comment, one paragraph.
#
# A second paragraph.

[scene]
name = "walkers"
sample_every = 10
threshold = 0.5

[[clips]]
name = "walkers"
source = "data/w.csv"
fps = 10

[solver]
beta = 0.0

[[constraints]]
op = "pin"
agent = 1
sample = 0

[[constraints]]
op = "pin"
agent = 2
sample = 0

[[constraints]]
op = "pin"
agent = 3
sample = 0

[[constraints]]
op = "drag"
agent = 0
sample = 4
at = [1.5, -2.25]

[[constraints]]
op = "velocity"
agent = 4
sample = 2
velocity = [1.0, 0.0]

[[constraints]]
op = "pin"
agent = "all"
frame = 30

[[post]]
op = "collisions"
threshold = 0.4
"""


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("describe")
    (d / "data").mkdir()
    write_csv(marching_group(5, 41, fps=10, spacing=1.2, columns=5, jitter=0.05, seed=2),
              d / "data" / "w.csv")
    (d / "s.toml").write_text(SCENE)
    return load_scene(d / "s.toml")


def test_each_constraint_entry_is_named_with_its_individuals_and_time(scene):
    stage = edit_stage(scene, composed(scene), solve=False)
    assert constraint_phrases(scene, stage) == [
        "pins 3 individuals (1, 2, 3) at 0 s",          # three consecutive pins told as one
        "drags individual 0 to (1.5, −2.25) m at 4 s",
        "sets the velocity of individual 4 to (1, 0) m/s at 2 s",
        "pins everyone present (5) at 3 s"]


def test_without_a_graph_times_are_planes_numbered_from_1_or_frames(scene):
    words = constraint_phrases(scene)
    assert words[0] == "pins 3 individuals (1, 2, 3) at plane 1"
    assert words[1].endswith("at plane 5") and words[3].endswith("at frame 30")


def test_the_sentence_joins_the_layers_and_names_the_solver_weights(scene):
    stage = edit_stage(scene, composed(scene), solve=False)
    words = changes_in_words(scene, stage)
    assert words == ("Pins 3 individuals (1, 2, 3) at 0 s, drags individual 0 to (1.5, −2.25) m at 4 s, "
                     "sets the velocity of individual 4 to (1, 0) m/s at 2 s, pins everyone present (5) "
                     "at 3 s, then removes collisions at 0.4 m between centres, holding the pins and "
                     "drags; solved with β = 0 (no spatiotemporal term).")
    assert solver_phrase(scene) == "β = 0 (no spatiotemporal term)"


def test_description_is_the_leading_comment_in_paragraphs_unless_scene_gives_one(scene, tmp_path):
    assert what_it_is(scene) == ("Five walkers in a row. Two lines of comment, one paragraph.\n\n"
                                 "A second paragraph.")
    assert leading_comment(tmp_path / "missing.toml") == ""
    (tmp_path / "bad.toml").write_bytes(b"# \xff\xfe\n")
    assert leading_comment(tmp_path / "bad.toml") == ""
    (tmp_path / "none.toml").write_text('[scene]\n# not leading\n')
    assert leading_comment(tmp_path / "none.toml") == ""
    told = SimpleNamespace(description="Told in [scene].", path=scene.path)
    assert what_it_is(told) == "Told in [scene]."


def test_sources_name_the_file_relative_to_the_scene_and_its_size(scene):
    (s,) = sources(scene)
    assert s == {"name": "walkers", "source": (scene.path.parent / "data" / "w.csv").resolve(),
                 "individuals": 5, "frames": 41, "fps": 10.0}
    assert s["source"].is_absolute() and s["source"].is_file()


def _bare(**kw):
    base = dict(compose=[], constraints=[], post=[], obstacles=[], threshold=0.5, solver={})
    return SimpleNamespace(**{**base, **kw})


def test_compose_entries_in_words_merges_grouped():
    sc = _bare(compose=[
        {"op": "merge", "clips": ["a", "b"]}, {"op": "merge", "clips": ["c", "d", "e"]},
        {"op": "split_time", "clip": "a", "frame": 40},
        {"op": "split_group", "clip": "c", "agents": [1, 2, 3], "names": ["front", "back"]},
        {"op": "stitch", "clips": ["front", "back"]},
        {"op": "duplicate", "clip": "a", "name": "a2"},
        {"op": "place", "clip": "a2", "translation": [3, 0], "angle": 0.5},
        {"op": "move", "clip": "a2", "shift": 12},
        {"op": "rename", "clip": "a2", "name": "copy"},
        {"op": "remove", "clip": "b"},
        {"op": "merge", "clips": ["copy", "a"]}])
    assert compose_phrases(sc) == [
        "merges 2 sets of clips into one group each (a + b; c + d + e)",
        "splits clip 'a' in time at frame 40",
        "splits clip 'c' by group into 'front' and 'back' (3 individuals in the first)",
        "stitches clip 'back' onto the end of 'front' (§5)",
        "duplicates clip 'a' as 'a2'",
        "places clip 'a2' at (3, 0) m turned 0.5 rad",
        "moves clip 'a2' shifted 12 frames",
        "renames clip 'a2' to 'copy'",
        "removes clip 'b'",
        "merges clips 'copy' and 'a' into one group"]


def test_more_than_six_individuals_are_counted_not_listed_and_clips_are_named():
    many = [{"op": "pin", "agent": list(range(7)), "frame": 0, "clip": "lane"},
            {"op": "release", "agent": 3, "frame": 5},
            {"op": "relative", "agent": 2, "other": 5, "offset": [1, 0], "frame": 5},
            {"op": "line", "agent": 2, "point": [0, 0], "direction": [0, 1], "frame": 9}]
    assert constraint_phrases(_bare(constraints=many)) == [
        "pins 7 individuals of clip 'lane' at frame 0",
        "releases individual 3 at frame 5",
        "keeps individual 2 at (1, 0) m from individual 5 at frame 5",
        "keeps individual 2 on the line through (0, 0) m along (0, 1) at frame 9"]


def test_post_entries_name_threshold_obstacles_and_planes():
    sc = _bare(obstacles=["wall", "pillar"], threshold=0.45,
               post=[{"op": "collisions", "clearance": 0.1, "sample_every": 5, "hold": "clip"},
                     {"op": "timewarp"}, {"op": "postprocess", "threshold": 0.6}])
    assert post_phrases(sc) == [
        "removes collisions at 0.45 m between centres, keeps everyone out of the 2 obstacles by "
        "0.1 m, with the first and last planes held, on planes every 5 frames",
        "re-times the motion so everyone walks close to their original speed (time warp, Eq. 12)",
        "removes collisions at 0.6 m, keeps everyone out of the 2 obstacles, re-times (Eq. 12) "
        "and resamples with splines"]
    assert changes_in_words(_bare()) == "No compose, constraint or post entries: the source as it is."
    assert changes_in_words(_bare(post=[{"op": "timewarp"}])).startswith("Re-times the motion")


def test_solver_phrase_only_for_weights_off_the_default():
    assert solver_phrase(_bare()) == ""
    assert solver_phrase(_bare(solver=dict(describe.DEFAULT_SOLVER))) == ""
    assert solver_phrase(_bare(solver={"scale_compensation": False, "alpha": 2.5})) == \
        "step 1 only (no scale compensation), α = 2.5"
    # weights without constraints are not told (nothing was solved)
    words = changes_in_words(_bare(solver={"alpha": 2.0}, post=[{"op": "timewarp"}]))
    assert "α" not in words
