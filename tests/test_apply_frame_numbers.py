"""`stviz apply` numbers the frames it writes as the source does (issue 21:
`--window A:B` renumbered frames from 0), the same as `stviz export`."""
import numpy as np

from solver import read_motion
from stviz.cli import main

from conftest import SCENES

ZARA = SCENES / "data" / "crowds_zara01.txt"


def _frames(path):
    return [int(ln.split(",")[0]) for ln in path.read_text().splitlines()[1:]]


def test_apply_with_a_window_keeps_the_sources_frame_numbers(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a, e = tmp_path / "a.csv", tmp_path / "e.csv"
    assert main(["apply", str(ZARA), "--window", "100:130", "-o", str(a)]) == 0
    assert main(["export", str(ZARA), "--window", "100:130", "-q", "-o", str(e)]) == 0
    assert (min(_frames(a)), max(_frames(a))) == (100, 129)
    assert a.read_bytes() == e.read_bytes()
    src = read_motion(ZARA)
    got = read_motion(a, fps=src.fps)
    assert got.frame0 == 100
    for j, i in enumerate(got.ids):        # the unedited window: the same samples at the same frames
        k = src.ids.index(i)
        np.testing.assert_allclose(got.positions[:, j], src.positions[100:130, k], atol=1e-3)


def test_apply_of_a_scene_clip_with_a_window_keeps_its_frame_numbers(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(f'[[clips]]\nname = "z"\nsource = "{ZARA}"\nwindow = [40, 60]\n')
    out = tmp_path / "o.csv"
    assert main(["apply", str(scene), "-o", str(out)]) == 0
    assert (min(_frames(out)), max(_frames(out))) == (40, 59)
