"""Issue 6: scene files, replay, `stviz apply` and `stviz review`."""
import json
import subprocess
import sys

import numpy as np
import pytest

from solver import StvizError
from solver.io import read_motion
from solver.scene.document import load_scene, save_scene
from solver.scene.replay import run_scene

from conftest import data_file

ZARA_SCENE = """
[scene]
name = "zara test"
sample_every = 2
threshold = 0.4

[[clips]]
name = "zara"
source = "{src}"
window = [0, 60]

[[obstacles]]
type = "circle"
center = [7.0, 3.0]
radius = 0.5

[solver]
alpha = 1.0
beta = 1.0

[[edits]]
op = "pin"
agent = 1
sample = 0

[[edits]]
op = "drag"
agent = 8
sample = 29
at = [5.0, 9.0]
"""


@pytest.fixture
def scene_file(tmp_path):
    src = data_file("crowds_zara01.txt")
    p = tmp_path / "zara.toml"
    p.write_text(ZARA_SCENE.format(src=src))
    return p


def test_replay_is_bit_for_bit_and_constraints_hold(scene_file):
    r1 = run_scene(load_scene(scene_file))
    r2 = run_scene(load_scene(scene_file))
    assert np.array_equal(r1.motion.positions, r2.motion.positions, equal_nan=True)
    st = r1.stages[0]
    assert st.editor.constraint_residual() < 1e-9
    g = st.graph
    P = r1.motion.positions[g.sample_frames]
    n8 = r1.motion.index_of(8)
    np.testing.assert_allclose(P[29, n8], [5.0, 9.0], atol=1e-9)


def test_save_and_reload_round_trip_keeps_sources(scene_file, tmp_path):
    src = data_file("crowds_zara01.txt")
    before = src.read_bytes()
    s = load_scene(scene_file)
    s.constraints.append({"op": "pin", "agent": 2, "sample": 3})
    out = save_scene(s, tmp_path / "saved.toml")
    s2 = load_scene(out)
    assert s2.operations == s.operations and s2.constraints[-1]["agent"] == 2
    a, b = run_scene(s), run_scene(s2)
    assert np.array_equal(a.motion.positions, b.motion.positions, equal_nan=True)
    assert src.read_bytes() == before


@pytest.mark.parametrize("patch, match", [
    (lambda t: t.replace("[solver]\n", "[solver]\ngamma = 2\n"), "unknown key 'gamma'"),
    (lambda t: t.replace("alpha = 1.0", "alpha = -1.0"), r"alpha must be >= 0"),
    (lambda t: t.replace("crowds_zara01.txt", "nope.txt"), "nope.txt not found"),
    (lambda t: t.replace('type = "circle"\ncenter = [7.0, 3.0]\nradius = 0.5',
                         'type = "polygon"\npoints = [[0,0],[2,0],[1,0.2],[2,2],[0,2]]'), "convex"),
    (lambda t: t.replace('op = "pin"', 'op = "teleport"'), "unknown op 'teleport'"),
    (lambda t: t.replace("window = [0, 60]", "windows = [0, 60]"), "unknown key 'windows'"),
])
def test_bad_scenes_name_the_cause(scene_file, patch, match):
    scene_file.write_text(patch(scene_file.read_text()))
    with pytest.raises(StvizError, match=match):
        load_scene(scene_file)


def test_unknown_agent_in_edit_names_it(scene_file):
    scene_file.write_text(scene_file.read_text().replace("agent = 8", "agent = 999"))
    with pytest.raises(StvizError, match=r"constraints\[1\].*999"):
        run_scene(load_scene(scene_file))


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "stviz", *args], capture_output=True, text=True, cwd=cwd)


def test_apply_writes_edited_csv_and_bad_input_exits_2(scene_file, tmp_path):
    out = tmp_path / "out.csv"
    r = _cli("apply", str(scene_file), "-o", str(out))
    assert r.returncode == 0, r.stderr
    m = read_motion(out, fps=2.5)
    ref = run_scene(load_scene(scene_file)).motion
    np.testing.assert_allclose(m.positions, ref.positions, atol=0, equal_nan=True)
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene]\nnmae = 'x'\n")
    r = _cli("apply", str(bad), "-o", str(tmp_path / "x.csv"))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "nmae" in r.stderr
    assert not (tmp_path / "x.csv").exists()
    r = _cli("apply", str(tmp_path / "missing.toml"), "-o", str(tmp_path / "x.csv"))
    assert r.returncode == 2 and "missing.toml" in r.stderr


def test_review_writes_images_and_metrics_and_repeats(scene_file, tmp_path):
    from stviz.review import run_review
    rv = tmp_path / "review.toml"
    rv.write_text(f'[review]\nname = "t"\nsize = [160, 120]\nplayback = [64, 48]\nframes = 2\n\n'
                  f'[[scenes]]\nfile = "{scene_file}"\nviews = ["iso", "top"]\n')
    d1 = run_review(rv, tmp_path / "out1")
    d2 = run_review(rv, tmp_path / "out2")
    assert d1["scenes"] == d2["scenes"]                      # metrics identical on re-run
    m = d1["scenes"]["zara test"]
    assert m["stages"][0]["constraint_residual"] < 1e-9
    assert m["individuals"] == 18 and m["speed_ratio"]["individuals"] > 10
    from PIL import Image
    for v in ("iso", "top"):                                 # source | edit, side by side
        img = np.asarray(Image.open(tmp_path / "out1" / "zara-test" / f"{v}.png").convert("RGB"), float)
        assert img.shape == (120, 2 * 160 + 4, 3)
        assert img[:, :160].std() > 10 and img[:, -160:].std() > 10
    anim = Image.open(tmp_path / "out1" / "zara-test" / "playback.webp")
    assert anim.n_frames == 2 and anim.size == (2 * 64 + 4, 48)
    html = (tmp_path / "out1" / "report.html").read_text()
    assert "zara-test/iso.png" in html and "zara-test/plot.png" in html and "playback.webp" in html
    assert json.loads((tmp_path / "out1" / "metrics.json").read_text())["scenes"] == d1["scenes"]


def test_review_with_a_bad_scene_writes_nothing(scene_file, tmp_path):
    from stviz.review import run_review
    bad = tmp_path / "bad.toml"
    bad.write_text(scene_file.read_text().replace("[solver]\n", "[solver]\nbeta3 = 1\n"))
    rv = tmp_path / "review.toml"
    rv.write_text(f'[[scenes]]\nfile = "{scene_file}"\n\n[[scenes]]\nfile = "{bad}"\n')
    with pytest.raises(StvizError, match="beta3"):
        run_review(rv, tmp_path / "out")
    assert not (tmp_path / "out").exists()
