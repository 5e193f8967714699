"""stviz.review.farm (the issue-22 benchmark): the farm review lists every
bundled entry N times under distinct names with their overrides, loads as a
review, and same_metrics compares metrics.json with timings aside."""
import json

from stviz.paths import bundled
from stviz.review import farm
from stviz.review.run import folders, load_review


def test_the_farm_lists_every_entry_copies_times_with_distinct_names_and_overrides(tmp_path):
    path = farm.write_farm(tmp_path, copies=3)
    rv, base = load_review(path), load_review(bundled("review.toml"))
    assert len(rv["entries"]) == 3 * len(base["entries"])
    names = [e["name"] for e in rv["entries"]]
    assert len(set(names)) == len(names)
    assert len(set(f.lower() for f in folders(names))) == len(names)
    assert (rv["size"], rv["playback"], rv["frames"]) == (base["size"], base["playback"], base["frames"])
    overrides = [e.get("solver") for e in base["entries"]]
    assert [e.get("solver") for e in rv["entries"]] == overrides * 3
    assert any(overrides)


def test_same_metrics_ignores_timings_and_sees_a_changed_number(tmp_path):
    a = {"scenes": {"x": {"energy": 1.0, "total_s": 3.0}}, "timings": {"x": 1}, "total_s": 9}
    b = {"scenes": {"x": {"energy": 1.0, "total_s": 5.0}}, "timings": {"x": 2}, "total_s": 1}
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert farm.same_metrics(tmp_path / "a.json", tmp_path / "b.json")
    b["scenes"]["x"]["energy"] = 1.5
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert not farm.same_metrics(tmp_path / "a.json", tmp_path / "b.json")
