"""A review scene's GIL-free work runs beside its drawing (issue 22's fast
review: stviz.review.run.BESIDE, the PedPy measures in a thread while VTK
draws and the playback's WebP encoded while the plots draw;
solver.scene.crowd_measures.THREADS, the edit's measures in a second
thread).  Measured: the files a scene writes are byte for byte those of the
work done one piece after another, metrics (timings aside) are equal, an
error raised in the background is the scene's error, and the long-playback
path (frames through a TIFF, encoded in this thread) gives the same bytes."""
import json
import math

import numpy as np
import pytest

from solver.errors import StvizError
from solver.scene import crowd_measures as C
from stviz.review import crowd, render, run

pytestmark = pytest.mark.usefixtures("rendering")

ENTRY = {"file": "scenes/fig5.toml", "views": ["top"]}
HEAD = dict(size=(200, 150), playback=(160, 120), frames=6)


def _drop_timings(x):
    if isinstance(x, dict):
        return {k: _drop_timings(v) for k, v in x.items() if k not in ("seconds", "timings")}
    if isinstance(x, list):
        return [_drop_timings(v) for v in x]
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return x


def _review(tmp_path, name, beside, threads, monkeypatch):
    monkeypatch.setattr(run, "BESIDE", beside)
    monkeypatch.setattr(C, "THREADS", threads)
    C.clear_cache()                     # each run measures afresh
    row, files = run.scene_job(dict(ENTRY), HEAD["size"], HEAD["playback"], HEAD["frames"], name)
    return row, files


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    try:
        return _review(tmp_path_factory.mktemp("serial"), "fig5", False, False, mp)
    finally:
        mp.undo()


def test_work_beside_gives_the_same_bytes_and_metrics(serial, tmp_path, monkeypatch):
    row, files = _review(tmp_path, "fig5", True, True, monkeypatch)
    row0, files0 = serial
    assert sorted(files) == sorted(files0) == ["crowd.png", "playback.webp", "plot.png", "top.png"]
    for name in files0:
        assert files[name] == files0[name], name
    assert json.dumps(_drop_timings(row["metrics"]), sort_keys=True) == \
        json.dumps(_drop_timings(row0["metrics"]), sort_keys=True)
    assert row["metrics"]["crowd"]["original"]["samples"] > 0
    assert row["playback"] == row0["playback"] and row["playback"]["path"].endswith("playback.webp")


def test_a_long_playback_encoded_in_this_thread_gives_the_same_bytes(serial, tmp_path, monkeypatch):
    monkeypatch.setattr(render, "IN_MEMORY_BYTES", 1000)       # the frames go through a TIFF
    assert not render.in_memory(range(HEAD["frames"]), HEAD["playback"])
    _, files = _review(tmp_path, "fig5", True, True, monkeypatch)
    assert files["playback.webp"] == serial[1]["playback.webp"]


def test_an_error_in_the_background_measures_is_the_scenes_error(tmp_path, monkeypatch):
    def broken(result):
        raise StvizError("measures broke on purpose")
    monkeypatch.setattr(crowd, "compute", broken)
    with pytest.raises(StvizError, match="measures broke on purpose"):
        _review(tmp_path, "fig5", True, True, monkeypatch)


def test_in_memory_matches_the_frames_webp_holds():
    w, h = 160, 120
    frame_bytes = h * (2 * w + render.GAP) * 3
    n = render.IN_MEMORY_BYTES // frame_bytes
    assert render.in_memory(range(n), (w, h)) and not render.in_memory(range(n + 1), (w, h))


def test_the_two_motions_measured_in_two_threads_are_the_ones_measured_in_turn(monkeypatch):
    from solver.dev.synth import marching_group
    import shapely
    a = marching_group(12, 21, fps=10, speed=1.0, spacing=1.0, columns=4)
    b = marching_group(12, 21, fps=10, speed=1.3, spacing=0.8, columns=3)
    kw = dict(area=shapely.box(-1.5, -1.5, 6.0, 6.0), walkable=shapely.box(-20, -20, 30, 20),
              cache=False)
    got = {}
    for threads in (False, True):
        monkeypatch.setattr(C, "THREADS", threads)
        got[threads] = C.review_measures(a, b, **kw)
    for key in ("original", "edited"):
        x, y = got[False][key], got[True][key]
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], np.ndarray):
                assert np.array_equal(x[k], y[k], equal_nan=True), (key, k)
            else:
                assert x[k] == y[k], (key, k)
    assert got[True]["original"]["speed"].tobytes() != got[True]["edited"]["speed"].tobytes()


def test_a_jobs_worker_does_not_spread_a_scene_over_threads(monkeypatch):
    from stviz.review import parallel
    import signal
    monkeypatch.setattr(run, "BESIDE", True)
    monkeypatch.setattr(C, "THREADS", True)
    old = signal.getsignal(signal.SIGINT)
    try:
        parallel._worker_start()
        assert run.BESIDE is False and C.THREADS is False
    finally:
        signal.signal(signal.SIGINT, old)
