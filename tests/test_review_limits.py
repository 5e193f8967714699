"""The review's playback is rendered frame by frame and streamed to its WebP,
and a playback too large to make is refused when the review is read, naming
the limit (issue 21: 600 frames of 8192 x 4096 were held in memory)."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import write_csv
from solver.scene.replay import run_scene
from solver.scene.document import load_scene
from solver.dev.synth import marching_group
from stviz.review import render
from stviz.review.run import load_review

SCENE = """
[scene]
name = "walkers"
sample_every = 5
threshold = 0.5

[[clips]]
name = "walkers"
source = "walkers.csv"
fps = 10
"""


def test_the_largest_review_is_refused_when_read_naming_the_limit(tmp_path):
    write_csv(marching_group(3, 21, fps=10, seed=1), tmp_path / "walkers.csv")
    (tmp_path / "s.toml").write_text(SCENE)
    for playback, frames, ok in (([4096, 4096], 600, False), ([1024, 768], 600, True),
                                 ([4096, 4096], 40, False), ([4096, 4096], 25, True)):
        (tmp_path / "r.toml").write_text(f'[review]\nname = "r"\nplayback = {playback}\n'
                                         f'frames = {frames}\n\n[[scenes]]\nfile = "s.toml"\n')
        if ok:
            load_review(tmp_path / "r.toml")
        else:
            with pytest.raises(StvizError, match=r"megapixels, over the limit of 1,000 megapixels"):
                load_review(tmp_path / "r.toml")


@pytest.mark.usefixtures("rendering")
def test_playback_frames_are_made_as_they_are_encoded(tmp_path, monkeypatch):
    write_csv(marching_group(3, 21, fps=10, seed=1), tmp_path / "walkers.csv")
    (tmp_path / "s.toml").write_text(SCENE)
    result = run_scene(load_scene(tmp_path / "s.toml"))
    frames, ms, _ = render.playback(result, (160, 120), n=6)
    assert len(frames) == 6
    alive, seen = [], []
    real_join = render._join

    def join(a, b):
        img = real_join(a, b)
        seen.append(img.shape)
        return img

    monkeypatch.setattr(render, "_join", join)

    def counted():
        for k, f in enumerate(frames):
            alive.append(len(seen) - k)           # frames made but not yet handed on
            yield f

    data = render.webp(counted(), ms)
    assert seen and all(a == 1 for a in alive) and len(seen) == 6
    from PIL import Image
    import io
    im = Image.open(io.BytesIO(data))
    assert im.n_frames == 6 and im.size == (2 * 160 + render.GAP, 120)
    im.seek(5)
    last = np.asarray(im.convert("RGB"), float)
    im.seek(0)
    assert np.abs(np.asarray(im.convert("RGB"), float) - last).mean() > 0.5   # it plays
    with pytest.raises(StvizError, match="limit"):
        render.playback(result, (4096, 4096), n=600)
