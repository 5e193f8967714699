"""The depths of every frame taken at once (solver.post.postprocess.frame_depths,
used by check_frames and metrics.per_frame) are the numbers the frame-by-frame
reference gives, exactly, with absent individuals, empty frames, several
obstacles of both kinds and chunks smaller than the points."""
import numpy as np
import pytest

from solver.motion import Motion
from solver.post import postprocess as P
from solver.post.obstacles import as_obstacles
from solver import metrics as M


def _reference(pos, obstacles):
    out = np.full(len(pos), -np.inf)
    for f in range(len(pos)):
        p = pos[f][~np.isnan(pos[f, :, 0])]
        if len(p):
            z = p[:, 0] + 1j * p[:, 1]
            out[f] = max(float(ob.depth(z).max()) for ob in obstacles)
    return out


@pytest.fixture
def crowd():
    rng = np.random.default_rng(7)
    pos = rng.uniform(-4, 4, (40, 9, 2))
    pos[rng.random((40, 9)) < 0.3] = np.nan
    pos[5] = np.nan                                    # a frame without anyone
    obstacles = as_obstacles([{"type": "circle", "center": [0.5, 0.2], "radius": 1.3},
                              {"type": "polygon", "points": [[-3, -3], [-1, -3], [-1, -1.5], [-3, -1]]}])
    return pos, obstacles


@pytest.mark.parametrize("chunk", [7, 1 << 17])
def test_frame_depths_equal_the_frame_by_frame_depths_exactly(crowd, monkeypatch, chunk):
    pos, obstacles = crowd
    monkeypatch.setattr(P, "DEPTH_CHUNK", chunk)
    got = P.frame_depths(pos, obstacles)
    want = _reference(pos, obstacles)
    assert got[5] == -np.inf
    assert np.array_equal(got, want)
    assert (got > 0).any() and (got[np.isfinite(got)] < 0).any()     # inside and outside both met


def test_check_frames_and_per_frame_report_the_reference_depths(crowd):
    pos, obstacles = crowd
    m = Motion(pos, [f"p{k}" for k in range(pos.shape[1])], 10.0, 0, "test")
    want = _reference(pos, obstacles)
    fc = P.check_frames(m, 0.3, obstacles)
    assert fc["deepest"] == want.max()
    assert fc["inside_frames"] == int((want > P.INSIDE_TOL).sum())
    pf = M.per_frame(m, obstacles)
    seen = np.isfinite(want)
    assert np.array_equal(pf["obstacle_clearance"][seen], -want[seen])
    assert np.isnan(pf["obstacle_clearance"][~seen]).all()
    assert P.frame_depths(pos, []).tolist() == [-np.inf] * len(pos)
