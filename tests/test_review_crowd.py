"""stviz.review.crowd: PedPy's measures of one scene run as the review shows
them -- the rows carry solver.scene.crowd_measures' numbers, crowd.png is
written into the scene's folder and draws both motions, and without PedPy
nothing is measured or written."""
import io

import numpy as np
import pytest

from solver.dev.synth import marching_group
from solver.io import write_csv
from solver.scene import crowd_measures as C
from solver.scene.document import load_scene
from solver.scene.replay import run_scene
from stviz.review import crowd

SCENE = """
[scene]
name = "walkers"
sample_every = 10
threshold = 0.5

[[clips]]
name = "walkers"
source = "w.csv"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
sample = 0

[[constraints]]
op = "drag"
agent = 0
sample = 4
by = [0.0, 0.8]
"""

pytestmark = pytest.mark.skipif(not C.available(), reason="PedPy is not installed")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    d = tmp_path_factory.mktemp("crowd")
    write_csv(marching_group(6, 41, fps=10, spacing=1.0, columns=3, jitter=0.05, seed=3), d / "w.csv")
    (d / "s.toml").write_text(SCENE)
    return run_scene(load_scene(d / "s.toml"))


def test_rows_carry_the_measures_of_the_source_and_the_edit(result, tmp_path):
    got = crowd.measures(result, tmp_path)
    want = C.summary(C.scene_measures(result))
    rec = got["record"]
    assert "seconds" not in rec and got["seconds"] >= 0
    assert rec["original"] == want["original"] and rec["edited"] == want["edited"]
    assert rec["area_m2"] == pytest.approx(want["area_m2"])
    row = {r["label"]: r for r in got["summary"]}
    assert row["mean speed, source"]["value"] == want["original"]["mean_speed"]
    assert row["mean speed, edited"]["value"] == want["edited"]["mean_speed"]
    assert row["mean density, source"]["value"] == want["original"]["mean_local_density"]
    assert row["mean density, edited"]["value"] == want["edited"]["mean_local_density"]
    assert row["measurement area"]["value"] == pytest.approx(want["area_m2"])
    assert row["measurement area"]["unit"] == "m²" and row["mean speed, source"]["unit"] == "m/s"
    sd = want["speed_density"]
    assert row["speed-density relation kept"]["value"].startswith("yes" if sd["kept"] else "no")
    assert f"{100 * sd['tolerance']:.3g} %" in row["speed-density relation kept"]["meaning"]
    # the edit dragged walker 0: the two motions' measures differ, so the rows do too
    assert rec["original"]["mean_speed"] != rec["edited"]["mean_speed"]


def test_the_plot_is_written_in_the_folder_and_draws_both_motions(result, tmp_path):
    from PIL import Image
    got = crowd.measures(result, tmp_path)
    assert [im["file"] for im in got["images"]] == ["crowd.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crowd.png"]      # no temporary left
    img = Image.open(io.BytesIO((tmp_path / "crowd.png").read_bytes()))
    assert img.format == "PNG" and img.size == (1200, 340)
    a = np.asarray(img.convert("RGB")).astype(int)
    blue = (np.abs(a - (31, 119, 180)).sum(axis=2) < 40).mean()           # tab:blue: the source
    black = (a.sum(axis=2) < 60).mean()                                     # the edit (and text)
    white = (a.min(axis=2) > 245).mean()
    assert blue > 1e-3 and black > 1e-3 and white > 0.5


def test_too_few_samples_and_a_broken_relation_say_so(result, tmp_path, monkeypatch):
    real = C.summary

    def broken(m):
        s = real(m)
        s["speed_density"].update(kept=False, max_rel_shift=0.375, bins=4)
        return s

    monkeypatch.setattr(C, "summary", broken)
    kept = {r["label"]: r["value"] for r in crowd.measures(result, tmp_path)["summary"]}
    assert kept["speed-density relation kept"] == "no (largest shift 37.5 % over 4 density bins)"

    def empty(m):
        s = real(m)
        s["speed_density"].update(kept=True, max_rel_shift=float("nan"))
        return s

    monkeypatch.setattr(C, "summary", empty)
    kept = {r["label"]: r["value"] for r in crowd.measures(result, tmp_path)["summary"]}
    assert kept["speed-density relation kept"] == "yes (too few samples to compare)"


def test_without_pedpy_nothing_is_measured_or_written(result, tmp_path, monkeypatch):
    monkeypatch.setattr(C, "available", lambda: False)
    monkeypatch.setattr(C, "scene_measures", lambda *a, **k: pytest.fail("measured without PedPy"))
    assert crowd.measures(result, tmp_path) is None
    assert list(tmp_path.iterdir()) == []
