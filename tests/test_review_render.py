"""stviz.review.render: the review's pictures measured by their pixels -- a
side-by-side panel has the asked size, is not blank, draws the source's
trajectories blue and the edit's white with its pins red; a plan-view
playback frame draws one disc per individual present; the playback's timing,
the WebP's two encoders, the plot and the size limit."""
import io

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

from solver import Motion
from solver.dev.synth import marching_group
from solver.errors import StvizError
from solver.io import write_csv
from solver.scene.document import load_scene
from solver.scene.replay import run_scene
from stviz.review import render

SCENE = """
[scene]
name = "four"
sample_every = 10
threshold = 0.5

[[clips]]
name = "walkers"
source = "w.csv"
fps = 10

[[constraints]]
op = "pin"
agent = 0
sample = 0

[[constraints]]
op = "pin"
agent = 1
sample = 0

[[constraints]]
op = "drag"
agent = 0
sample = 4
by = [0.0, 1.0]
"""

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """Four walkers 2 m apart; walker 3 appears only at frame 15."""
    d = tmp_path_factory.mktemp("render")
    m = marching_group(4, 41, fps=10, spacing=2.0, columns=2, jitter=0.0, seed=1)
    P = m.positions.copy()
    P[:15, 3] = np.nan
    write_csv(Motion(P, m.ids, m.fps), d / "w.csv")
    (d / "s.toml").write_text(SCENE)
    return run_scene(load_scene(d / "s.toml"))


def _panels(img, w):
    return img[:, :w].astype(int), img[:, w:w + render.GAP].astype(int), img[:, w + render.GAP:].astype(int)


def test_side_by_side_has_the_asked_size_and_draws_source_and_edit(result):
    w, h = 96, 72
    img = render.side_by_side(result, "top", (w, h))
    assert img.shape == (h, 2 * w + render.GAP, 3) and img.dtype == np.uint8
    left, gap, right = _panels(img, w)
    assert (gap == 255).all()
    for p in (left, right):
        assert p.std() > 15                                    # not blank
    blue = lambda p: ((p[..., 2] > p[..., 0] + 60) & (p[..., 2] > 120)).mean()
    # light grey, above the axis band at the bottom (drawn alike in both panels)
    light = lambda p: (((p.max(axis=2) - p.min(axis=2)) < 40) & (p.min(axis=2) > 120))[:int(0.85 * h)].mean()
    red = lambda p: ((p[..., 0] > 180) & (p[..., 1] < 90) & (p[..., 2] < 90)).mean()
    assert blue(left) > 2 * blue(right) and light(right) > 2 * light(left)
    assert red(right) > 0.005 and red(left) == 0             # pins are drawn on the edit only
    assert render.png(img)[:8] == b"\x89PNG\r\n\x1a\n"
    back = np.asarray(Image.open(io.BytesIO(render.png(img))))
    assert np.array_equal(back, img)                           # lossless


def test_markers_are_the_pinned_and_dragged_vertices(result):
    pins, drags = render.markers(result)
    g = result.stage.graph
    assert len(pins) == 2 and len(drags) == 1
    assert all(0 <= v < g.V for v in pins + drags) and not set(pins) & set(drags)


def _discs(panel):
    """Connected blobs of saturated colour below the label (the individuals' discs)."""
    body = panel[20:]
    sat = body.max(axis=2) - body.min(axis=2)
    labels, n = ndimage.label(sat > 60)
    sizes = ndimage.sum(np.ones_like(labels), labels, range(1, n + 1))
    return int((sizes >= 8).sum())


def test_a_playback_frame_draws_one_disc_per_individual_present(result):
    w, h = 160, 120
    frames, ms, speedup = render.playback(result, (w, h), n=3)
    assert len(frames) == 3
    got = list(frames)
    assert all(f.shape == (h, 2 * w + render.GAP, 3) for f in got)
    first, _, first_e = _panels(got[0], w)
    mid, _, mid_e = _panels(got[1], w)
    assert _discs(first) == 3 and _discs(first_e) == 3        # walker 3 is not there yet
    assert _discs(mid) == 4 and _discs(mid_e) == 4
    assert not np.array_equal(got[0], got[2])                  # it moves
    # 4 s in 3 frames: 2 s a frame, real time
    assert ms == 2000 and speedup == pytest.approx(1.0)


def test_a_long_playback_is_sped_up_to_fit_and_a_frame_lasts_40_ms_at_least(result):
    _, ms, speedup = render.playback(result, (32, 24), n=200, max_seconds=2.0)
    assert ms == 40                                            # 10 ms asked, 40 given
    assert speedup == pytest.approx((4.0 / 199) * 1000 / 40)
    _, ms, speedup = render.playback(result, (32, 24), n=11, max_seconds=1.0)
    assert ms == 91 and speedup == pytest.approx(400 / 91)    # 0.4 s a frame played in 91 ms


def test_webp_from_memory_and_through_disk_are_the_same_bytes(monkeypatch):
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (24, 40, 3), dtype=np.uint8) for _ in range(4)]
    small = render.webp(frames, 100)
    monkeypatch.setattr(render, "IN_MEMORY_BYTES", 0)
    assert render.webp(iter(frames), 100) == small
    im = Image.open(io.BytesIO(small))
    assert im.format == "WEBP" and im.n_frames == 4 and im.size == (40, 24)
    assert im.info.get("loop") == 0
    with pytest.raises(StvizError, match="at least one frame"):
        render.webp([], 100)
    with pytest.raises(StvizError, match="at least one frame"):
        render.webp(iter([]), 100)


def test_the_limit_holds_at_its_bound_and_refuses_one_pixel_past():
    w, h = 1000, 1000
    n = int(render.MAX_PLAYBACK_PIXELS // ((2 * w + render.GAP) * h))
    render.check_playback((w, h), n)
    with pytest.raises(StvizError, match=rf"{n + 1} frames of {2 * w + render.GAP}x{h}"):
        render.check_playback((w, h), n + 1)


def test_plot_is_a_png_of_its_width_with_both_series_and_the_threshold():
    t = np.linspace(0, 4, 41)
    s = {"speed": 1 + 0.1 * np.sin(t), "clearance": 1 + 0.5 * np.cos(t)}
    e = {"speed": 1.3 + 0.1 * np.sin(t), "clearance": 0.8 + 0.5 * np.cos(t)}
    data = render.plot(s, e, 10, 10, 0.5, plane_times=[0, 1, 2, 3, 4], width_px=800)
    im = Image.open(io.BytesIO(data))
    assert im.format == "PNG" and im.size == (800, 340)
    a = np.asarray(im.convert("RGB")).astype(int)
    assert (np.abs(a - (31, 119, 180)).sum(axis=2) < 40).mean() > 1e-3     # source: tab:blue
    assert (np.abs(a - (214, 39, 40)).sum(axis=2) < 40).mean() > 1e-4      # threshold: tab:red
    assert (a.sum(axis=2) < 60).mean() > 1e-3                              # edit: black
