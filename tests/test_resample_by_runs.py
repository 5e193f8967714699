"""Issue 17 item 4: resampling (§6's splines, `stviz export --output-fps`) writes
each individual's run: its memory and its size limit follow the positions
written, not frames x individuals."""
import tracemalloc

import numpy as np
import pytest

from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.post import resample as R
from test_measures_by_runs import comings_and_goings, long_and_sparse


@pytest.mark.parametrize("seed", range(3))
def test_inside_its_planes_each_run_is_its_spline_and_the_planes_are_written(seed):
    m = comings_and_goings(seed)
    g = MotionGraph(m, sample_every=3)
    z = g.pos + 0.2j * np.cos(np.arange(g.V))
    times = g.times * 1.25
    out = R.resample(g, z, times)
    grid = R.frame_grid(times, m.fps)
    splines = R.trajectory_splines(g, z, grid)
    for j, sp in enumerate(splines):
        s, q = out.run(j)
        if sp is None:
            assert len(q) == 0
            continue
        spline, knots = sp
        t = (s + np.arange(len(q))) / out.fps
        inside = (t >= knots[0] - 1e-12) & (t <= knots[-1] + 1e-12)
        np.testing.assert_array_equal(q[inside], spline(np.clip(t[inside], knots[0], knots[-1])))
        assert np.isfinite(q).all()                       # a run without gaps
        vs = g.vertices_of(j)
        rows = np.round(grid[g.vsample[vs]] * out.fps).astype(int)
        np.testing.assert_allclose(out.at(rows, j), np.c_[z[vs].real, z[vs].imag], atol=1e-9)
    np.testing.assert_array_equal(out.lengths > 0, [sp is not None for sp in splines])


def test_a_long_sparse_motion_is_bounded_by_its_positions_not_frames_times_individuals(monkeypatch):
    m = long_and_sparse(frames=20_000, people=200)           # 4 000 samples, 4M cells
    g = MotionGraph(m, sample_every=2)
    monkeypatch.setattr(R, "MAX_POSITIONS", 100_000)           # far below F x N, above the samples
    tracemalloc.start()
    out = R.resample(g, g.pos, fps=20.0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert out.n_frames > 39_000 and out.n_samples < 9_000
    assert peak < out.n_frames * out.n_agents * 16 / 10        # never a dense table
    assert "positions" not in out._cache
    monkeypatch.setattr(R, "MAX_POSITIONS", 5_000)             # but the positions it writes still count
    with pytest.raises(StvizError, match="MAX_POSITIONS"):
        R.resample(g, g.pos, fps=20.0)


def test_output_fps_counts_each_individuals_frames(monkeypatch):
    from stviz.commands import export
    m = long_and_sparse(frames=20_000, people=200)
    monkeypatch.setattr(export, "MAX_RESAMPLED_CELLS", 100_000)   # below F x N x 2, above 2 x samples
    out = export.resampled(m, 20.0)
    assert out.fps == 20.0 and out.meta["resampled_from_fps"] == 10.0 and out.n_samples < 9_000
    monkeypatch.setattr(export, "MAX_RESAMPLED_CELLS", 5_000)
    with pytest.raises(StvizError, match="--output-fps 20"):
        export.resampled(m, 20.0)
