"""stviz.review.run: a review of one small real scene (scenes/fig3.toml and its
motion, copied) writes metrics.json whose numbers are the scene's replay
measures and whose checks are stviz.review.checks' judgement of them; a second
run reuses the scene (stviz.review.cache) without rewriting a file; the
report is replaced atomically; the review file is read strictly, at its
bounds; scene folders are distinct; entry overrides apply."""
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from review_farm import stamps
from solver.errors import StvizError
from solver.scene.document import load_scene
from solver.scene.measures import scene_metrics
from solver.scene.replay import run_scene
from stviz.review import checks
from stviz.review import run as R
from stviz.review.run import folders, load_review, run_review, scene_files, scene_with, slug_of

ROOT = Path(__file__).resolve().parents[1]
NAME = "fig3 two rows"

REVIEW = """
[review]
name = "one scene"
size = [48, 36]
playback = [32, 24]
frames = 2

[[scenes]]
file = "fig3.toml"
views = ["top"]
"""


def _flat(x, at=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _flat(v, f"{at}/{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _flat(v, f"{at}/{i}")
    else:
        yield at, x


def _same(a, b):
    fa, fb = dict(_flat(a)), dict(_flat(b))
    assert sorted(fa) == sorted(fb)
    for k, v in fa.items():
        w = fb[k]
        if isinstance(v, float) or isinstance(w, float):
            assert w is not None and v is not None and math.isclose(v, w, rel_tol=1e-9, abs_tol=1e-12), (k, v, w)
        else:
            assert v == w, (k, v, w)


@pytest.fixture(scope="module")
def reviewed(tmp_path_factory, rendering):
    d = tmp_path_factory.mktemp("run")
    (d / "motions").mkdir()
    shutil.copy(ROOT / "scenes" / "fig3.toml", d / "fig3.toml")
    shutil.copy(ROOT / "scenes" / "motions" / "fig3.csv.gz", d / "motions" / "fig3.csv.gz")
    (d / "review.toml").write_text(REVIEW)
    doc = run_review(d / "review.toml", d / "out")
    return d, doc


def test_metrics_json_holds_the_scenes_replay_measures_and_their_judgement(reviewed):
    d, doc = reviewed
    on_disk = json.loads((d / "out" / "metrics.json").read_text())
    assert on_disk["review"] == "one scene" and list(on_disk["scenes"]) == [NAME]
    scene = load_scene(d / "fig3.toml")
    want = R._plain(scene_metrics(run_scene(scene)))
    got = dict(on_disk["scenes"][NAME])
    got.pop("crowd", None)                      # PedPy's, tested in test_review_crowd.py
    _same(got, want)
    rules, _ = checks.judge(scene_metrics(run_scene(scene)), scene)
    verdict = on_disk["checks"][NAME]
    assert verdict["passed"] is all(r["passed"] for r in rules)
    assert [(r["name"], r["passed"]) for r in verdict["rules"]] == [(r["name"], r["passed"]) for r in rules]
    assert all("meaning" not in r for r in verdict["rules"])
    assert on_disk["failed"] == ([] if verdict["passed"] else [NAME])
    assert doc["reused"] == [] and "errors" not in on_disk


def test_the_scenes_folder_holds_what_scene_files_names_and_the_report_lists_it(reviewed):
    from PIL import Image
    d, _ = reviewed
    folder = d / "out" / slug_of(NAME)
    entry = load_review(d / "review.toml")["entries"][0]
    assert sorted(p.name for p in folder.iterdir()) == sorted(scene_files(entry, frames=2) + ["review-scene.json"])
    with Image.open(folder / "top.png") as im:
        assert im.size == (2 * 48 + 4, 36)
    with Image.open(folder / "playback.webp") as im:
        assert im.n_frames == 2 and im.size == (2 * 32 + 4, 24)
    page = (d / "out" / "report.html").read_text()
    assert page.count("class='scene ") == 1 and f"<section id='{slug_of(NAME)}'" in page
    assert f"<a href='#{slug_of(NAME)}'>{NAME}</a>" in page
    assert [p.name for p in (d / "out").iterdir() if p.name.startswith(".")] == []


def test_a_second_run_reuses_the_scene_and_rewrites_no_picture(reviewed):
    d, first = reviewed
    out = d / "out"
    pictures = {k: v for k, v in stamps(out).items() if not k.endswith((".json", ".html"))}
    before = json.loads((out / "metrics.json").read_text())
    doc = run_review(d / "review.toml", out)
    assert doc["reused"] == [NAME]
    after = {k: v for k, v in stamps(out).items() if not k.endswith((".json", ".html"))}
    assert after == pictures
    assert doc["scenes"] == before["scenes"] and doc["checks"] == before["checks"]
    assert doc["timings"][NAME]["reused"] is True
    assert "1 reused from an earlier run" in (out / "report.html").read_text()


def test_a_report_that_cannot_be_replaced_leaves_the_old_one_whole(reviewed, monkeypatch):
    import solver.io.files as F
    d, _ = reviewed
    out = d / "out"
    old = (out / "report.html").read_bytes()
    real = os.replace

    def refuse(src, dst, *a, **k):
        if Path(dst).name == "report.html":
            raise OSError(28, "No space left on device")
        return real(src, dst, *a, **k)

    monkeypatch.setattr(F.os, "replace", refuse)
    with pytest.raises(StvizError, match="report.html"):
        run_review(d / "review.toml", out)
    assert (out / "report.html").read_bytes() == old
    assert [p.name for p in out.iterdir() if p.name.endswith(".tmp")] == []


def _review(tmp_path, head="", entry='file = "s.toml"'):
    (tmp_path / "s.toml").write_text('[scene]\nname = "s"\n')
    (tmp_path / "r.toml").write_text(f"[review]\n{head}\n\n[[scenes]]\n{entry}\n")
    return tmp_path / "r.toml"


@pytest.mark.parametrize("head,ok", [("size = [8, 8]", True), ("size = [7, 8]", False),
                                     ("size = [4096, 8]", True), ("size = [4097, 8]", False),
                                     ("size = [64.0, 48]", False), ("size = [64]", False),
                                     ("frames = 0", True), ("frames = 600\nplayback = [64, 48]", True),
                                     ("frames = 601", False), ("frames = true", False),
                                     ("frames = -1", False), ("name = ' '", False),
                                     ("colour = 'red'", False)])
def test_the_review_head_is_read_at_its_bounds(tmp_path, head, ok):
    rv = _review(tmp_path, head)
    if ok:
        load_review(rv)
    else:
        key = head.split(" =")[0]
        with pytest.raises(StvizError, match=rf"r\.toml: \[review\].*{key}"):
            load_review(rv)


@pytest.mark.parametrize("entry,word", [('file = "s.toml"\nviews = ["front"]', "unknown view 'front'"),
                                        ('file = "s.toml"\nviews = "top"', "views must be a list"),
                                        ('file = "s.toml"\nanimation = 1', "animation must be true or false"),
                                        ('file = "s.toml"\ncolour = 1', "unknown key 'colour'"),
                                        ('file = ""', "file must be a path"),
                                        ('views = ["top"]', "needs 'file'"),
                                        ('file = "s.toml"\nclaim = ""', "claim must be a non-empty")])
def test_a_bad_entry_names_its_scene_number_and_key(tmp_path, entry, word):
    with pytest.raises(StvizError, match=r"scenes\[0\]") as e:
        load_review(_review(tmp_path, entry=entry))
    assert word in str(e.value)


def test_an_entry_file_is_found_relative_to_the_review(tmp_path):
    rv = load_review(_review(tmp_path))
    assert rv["entries"][0]["file"] == tmp_path / "s.toml"
    assert rv["size"] == (640, 480) and rv["playback"] == (480, 360) and rv["frames"] == 30
    assert rv["name"] == "r"


def test_folders_are_distinct_whatever_the_names():
    assert slug_of("fig3 two rows") == "fig3-two-rows" and slug_of("../../up") == "up"
    assert slug_of("") == "scene" and slug_of("<>") == "scene"
    assert folders(["a b", "a-b", "A B", "a/b"]) == ["a-b", "a-b-2", "A-B-3", "a-b-4"]
    assert folders(["x", "x-2", "x"]) == ["x", "x-2", "x-3"]


def test_entry_overrides_replace_the_scenes_own(reviewed):
    d, _ = reviewed
    base = load_scene(d / "fig3.toml")
    sc = scene_with({"file": d / "fig3.toml", "solver": {"scale_compensation": False},
                     "claim": "overridden", "edits": [{"op": "pin", "agent": 1, "sample": 0}]})
    assert sc.solver["scale_compensation"] is False and base.solver["scale_compensation"] is True
    assert sc.claim == "overridden" and base.claim != "overridden"
    assert len(sc.constraints) == 1 and len(base.constraints) == 6
    with pytest.raises(StvizError):
        scene_with({"file": d / "fig3.toml", "solver": {"alpha": "much"}})


def test_plain_json_has_no_numpy_and_no_nan():
    got = R._plain({"a": np.float64(1.5), "b": [np.int64(2), float("nan"), float("inf")], 3: Path("/x")})
    assert got == {"a": 1.5, "b": [2, None, None], "3": "/x"}
    assert type(got["a"]) is float and type(got["b"][0]) is int
    json.dumps(got, allow_nan=False)
