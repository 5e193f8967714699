"""solver.post.timewarp (paper §6.2, Eq. 12): the common time warp brings the
speeds of an edited motion back to the original's, measured."""
import numpy as np
import pytest

from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.motion import Motion
from solver.post.timewarp import eq12_design, speed_deviation, time_warp


def g():
    return MotionGraph(two_rows(91), sample_every=10)


def test_an_unchanged_motion_keeps_its_timing():
    gr = g()
    tw = time_warp(gr, gr.pos)
    assert np.allclose(tw.times, gr.times, atol=1e-9) and np.allclose(tw.intervals, gr.dt)
    assert tw.energy_before < 1e-20 and tw.energy_after < 1e-20 and not tw.bounded
    assert np.allclose(tw.rates * tw.intervals, 1)


def test_uniformly_longer_paths_take_proportionally_longer_and_speeds_come_back():
    gr = g()
    z = gr.pos * 1.25
    tw = time_warp(gr, z)
    assert np.allclose(tw.intervals, 1.25 * gr.dt, rtol=1e-5)
    assert tw.times[0] == gr.times[0]
    before = speed_deviation(gr, z)
    after = speed_deviation(gr, z, tw.times)
    assert np.allclose(before, 1.3 * 0.25, rtol=1e-6)       # 25 % too fast at the old timing
    assert after.max() < 1e-4 and tw.energy_after < 1e-6 * tw.energy_before


def test_only_the_stretched_stretch_is_slowed_without_smoothness():
    gr = g()
    # double the step lengths after plane 5 (a longer detour in the second half)
    at5 = np.array([gr.pos[gr.vertex(a, 5)].real for a in gr.ids])[gr.vagent]   # each one's x at plane 5
    x = np.where(gr.vsample <= 5, gr.pos.real, at5 + 2 * (gr.pos.real - at5))
    z = x + 1j * gr.pos.imag
    tw = time_warp(gr, z, smoothness=0.0)
    assert np.allclose(tw.intervals[:5], gr.dt, rtol=1e-4)
    assert np.allclose(tw.intervals[5:], 2 * gr.dt, rtol=1e-4)
    smooth = time_warp(gr, z, smoothness=10.0)
    assert np.abs(np.diff(smooth.rates)).max() < np.abs(np.diff(tw.rates)).max()
    assert smooth.energy_after <= smooth.energy_before


def test_interval_bounds_hold_when_active():
    gr = g()
    tw = time_warp(gr, gr.pos * 10, max_factor=4)
    assert tw.bounded
    assert np.allclose(tw.intervals, 4 * gr.dt, rtol=1e-6)
    assert (tw.intervals <= 4 * gr.dt * (1 + 1e-9)).all()


def test_an_interval_where_nobody_moves_keeps_its_length():
    P = np.zeros((31, 2, 2))
    P[:, 1, 1] = 1
    P[:11, :, 0] = np.arange(11)[:, None] * 0.1
    P[11:, :, 0] = 1.0                                # standing still from frame 10
    gr = MotionGraph(Motion(P, [1, 2], 10), sample_every=10)
    tw = time_warp(gr, gr.pos)
    assert np.allclose(tw.intervals, gr.dt)


def test_eq12_design_has_one_row_per_individual_per_interval():
    gr = g()
    A, b, i, j = eq12_design(gr, gr.pos * 2)
    assert A.shape == (5 * (gr.T - 1), gr.T - 1)
    assert np.allclose(A @ np.full(gr.T - 1, 1 / gr.dt), 2 * b)


def test_one_plane_and_bad_parameters():
    one = MotionGraph(two_rows(5), sample_every=10)
    tw = time_warp(one, one.pos)
    assert one.T == 1 and len(tw.rates) == 0 and np.array_equal(tw.times, one.times)
    for kw, msg in ((dict(smoothness=-1), "smoothness"), (dict(smoothness=np.nan), "smoothness"),
                    (dict(max_factor=1.0), "max_factor"), (dict(max_factor=np.inf), "max_factor")):
        with pytest.raises(StvizError, match=msg):
            time_warp(g(), g().pos, **kw)
