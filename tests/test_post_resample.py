"""solver.post.resample (paper §6.2, end): splines through the warped planes,
sampled at the clip's rate; frame counts, speeds, the planes and the ends measured."""
import numpy as np
import pytest

from solver.dev.synth import marching_group, two_rows
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.post.resample import (MAX_FRAMES, check_size, frame_grid, resample, time_map,
                                  trajectory_splines)


def test_resampling_the_original_at_its_own_times_reproduces_it():
    m = marching_group(6, 91, fps=30, jitter=0.05)
    gr = MotionGraph(m, sample_every=10)
    out = resample(gr, gr.pos)
    assert out.n_frames == 91 and out.ids == m.ids and out.fps == 30 and out.frame0 == m.frame0
    rows = gr.sample_frames
    assert np.abs(out.positions[rows] - m.positions[rows]).max() < 1e-9    # planes exactly
    assert np.abs(out.positions - m.positions).max() < 0.01                  # between: spline


def test_slower_timing_writes_more_frames_at_the_lower_speed():
    m = two_rows(91, speed=1.3)
    gr = MotionGraph(m)
    out = resample(gr, gr.pos, gr.times * 1.5)
    assert out.n_frames == 136
    step = np.linalg.norm(np.diff(out.positions, axis=0), axis=2) * out.fps
    assert np.allclose(step, 1.3 / 1.5, rtol=1e-6)
    assert np.allclose(out.positions[-1], m.positions[-1], atol=1e-9)       # the end survives


def test_output_fps_changes_the_frame_count_not_the_duration():
    m = two_rows(91)
    gr = MotionGraph(m)
    out = resample(gr, gr.pos, fps=15)
    assert out.fps == 15 and out.n_frames == 46
    assert np.allclose(out.positions[-1], m.positions[-1], atol=1e-9)
    assert np.allclose(out.positions[1], m.positions[2], atol=1e-9)


def test_frames_beyond_the_last_plane_keep_the_original_moved_with_the_end_vertex():
    m = two_rows(96)                                  # planes at 0, 30, 60, 90; frames to 95
    gr = MotionGraph(m, sample_every=30)
    shift = 0.5 + 0.25j
    out = resample(gr, gr.pos + shift)
    assert out.n_frames == 96
    want = m.positions[90:] + [0.5, 0.25]
    assert np.allclose(out.positions[90:], want, atol=1e-9)
    short = resample(gr, gr.pos + shift, keep_ends=False)
    assert short.n_frames == 91


def test_frame_grid_puts_each_plane_on_a_frame_within_half_a_frame():
    t = np.array([0.0, 0.98, 2.013, 3.3])
    k = frame_grid(t, 30)
    assert np.allclose(k * 30, np.round(k * 30)) and np.abs(k - t).max() <= 0.5 / 30
    dense = np.linspace(0, 1.02, 40)                  # closer than a frame at 10 fps
    k = frame_grid(dense, 10)
    assert np.isclose(k[-1] - k[0], 1.0) and k[0] == 0


def test_time_map_is_piecewise_linear_invertible_and_extrapolates_with_the_end_rates():
    gr = MotionGraph(two_rows(91), sample_every=30)   # planes at 0, 1, 2, 3 s
    new = np.array([0.0, 2.0, 3.0, 3.5])
    fwd, inv = time_map(gr, new)
    t = np.linspace(-0.5, 4, 19)
    assert np.allclose(inv(fwd(t)), t)
    assert np.isclose(fwd(0.5), 1.0) and np.isclose(fwd(4.0), 4.0) and np.isclose(fwd(-0.5), -1.0)


def test_splines_interpolate_the_planes():
    gr = MotionGraph(marching_group(4, 61, path="arc"), sample_every=10)
    sp = trajectory_splines(gr, gr.pos, gr.times)
    for j, (s, knots) in enumerate(sp):
        v = gr.pos[[gr.vertex(gr.ids[j], t) for t in range(gr.T)]]
        assert np.allclose(s(knots), np.stack([v.real, v.imag], 1))


@pytest.mark.parametrize("kw, msg", [
    (dict(times=np.zeros(3)), "one entry per plane"),
    (dict(times=np.array([0, 1, 1, 2.0])), "strictly increasing"),
    (dict(fps=0), "fps must be > 0"),
    (dict(fps=0.1), "single frame"),
])
def test_bad_input_is_named(kw, msg):
    gr = MotionGraph(two_rows(91))
    with pytest.raises(StvizError, match=msg):
        resample(gr, gr.pos, **kw)


def test_size_limits_are_checked_before_allocating():
    with pytest.raises(StvizError, match="MAX_FRAMES"):
        check_size(MAX_FRAMES + 1, 1, 30)
    with pytest.raises(StvizError, match="MAX_POSITIONS"):
        check_size(1000, 10 ** 6, 30)
    gr = MotionGraph(two_rows(91))
    with pytest.raises(StvizError, match="MAX_FRAMES"):
        resample(gr, gr.pos, fps=1e6)
