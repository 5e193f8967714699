"""§6.2: time warping with one common rate (Eq. 12), measured."""
import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.motion import Motion
from solver.dev.synth import marching_group
from solver.post.timewarp import speed_deviation, time_warp


def speeds(g, z, times):
    """(T-1, N) speed of each individual on each interval, NaN where absent (independent)."""
    P = g.to_array(z)
    step = np.linalg.norm(np.diff(P, axis=0), axis=2)
    return step / np.diff(times)[:, None]


@pytest.fixture(scope="module")
def stretched():
    """Fig. 10: trajectories stretched by dragging the last plane further and sideways."""
    m = marching_group(6, 301, fps=30, speed=1.3, spacing=1.0, columns=3)
    g = MotionGraph(m)
    ed = Editor(g)
    for a in range(6):
        ed.pin(a, 0)
    for a in (0, 2, 3, 5):
        p = g.pos[g.vertex(a, g.T - 1)]
        ed.drag(a, g.T - 1, (p.real * 1.6, p.imag + 4))
    ed.solve()
    return g, ed.positions


def test_time_warping_brings_each_individual_back_to_its_speed(stretched):
    g, z = stretched
    v0 = speeds(g, g.pos, g.times)                  # original speeds
    before = np.sqrt(np.nanmean((speeds(g, z, g.times) - v0) ** 2, axis=0))
    tw = time_warp(g, z)
    after = np.sqrt(np.nanmean((speeds(g, z, tw.times) - v0) ** 2, axis=0))
    assert before.min() > 0.5                        # the drag made everyone ~60 % faster
    assert (after < 0.25 * before).all()
    np.testing.assert_allclose(after, speed_deviation(g, z, tw.times), rtol=1e-12)
    assert tw.energy_after < 0.05 * tw.energy_before
    assert tw.times[0] == g.times[0] and (np.diff(tw.times) > 0).all()
    assert tw.times[-1] > 1.3 * g.times[-1]          # the longer paths take longer


def test_uniform_stretch_is_undone_exactly():
    m = marching_group(5, 241, fps=30, speed=1.3)
    g = MotionGraph(m)
    z = 1.5 * g.pos                                  # every trajectory 1.5x longer
    tw = time_warp(g, z)
    np.testing.assert_allclose(tw.intervals, 1.5 * g.dt, rtol=1e-6)
    assert speed_deviation(g, z, tw.times).max() < 1e-5


def test_one_common_rate_is_the_least_squares_optimum():
    # without smoothness each interval's rate is the closed-form Eq. 12 optimum:
    # u_i = sum_j L'_ij L_ij / dt / sum_j L'_ij^2, over those present on the interval
    rng = np.random.default_rng(2)
    m = marching_group(8, 241, fps=30, speed=1.3, jitter=0.2, seed=4)
    P = m.positions.copy()
    P[120:, 3] = np.nan                              # one leaves half-way
    P[:50, 6] = np.nan                               # one arrives late
    m = Motion(P, m.ids, m.fps)
    g = MotionGraph(m)
    z = g.pos + rng.normal(0, 0.3, g.V) + 1j * rng.normal(0, 0.3, g.V)
    tw = time_warp(g, z, smoothness=0.0)
    P0, P1 = g.to_array(g.pos), g.to_array(z)
    L0 = np.linalg.norm(np.diff(P0, axis=0), axis=2)
    L1 = np.linalg.norm(np.diff(P1, axis=0), axis=2)
    ok = ~np.isnan(L0)
    u = np.array([(L1[i][ok[i]] * L0[i][ok[i]]).sum() / g.dt / (L1[i][ok[i]] ** 2).sum()
                  for i in range(g.T - 1)])
    np.testing.assert_allclose(tw.rates, u, rtol=1e-4)
    assert np.isfinite(tw.times).all()


def test_smoothness_evens_out_the_rates():
    m = marching_group(6, 451, fps=30, speed=1.3)
    g = MotionGraph(m)
    z = g.pos.copy()
    # every other interval stretched: the best rates alternate
    P = g.to_array(z)
    shift = np.cumsum(np.r_[0, np.where(np.arange(g.T - 1) % 2 == 0, 1.0, 0.0)])
    P[..., 0] += shift[:, None]
    z = P[g.vsample, g.vagent, 0] + 1j * P[g.vsample, g.vagent, 1]
    jumps = [np.abs(np.diff(time_warp(g, z, smoothness=lam).rates)).mean() for lam in (0.0, 0.1, 10.0)]
    assert jumps[0] > jumps[1] > jumps[2]
    e = [time_warp(g, z, smoothness=lam) for lam in (0.0, 10.0)]
    assert e[0].energy_after <= e[1].energy_after <= e[1].energy_before


def test_interval_bounds_hold():
    m = marching_group(4, 181, fps=30, speed=1.3)
    g = MotionGraph(m)
    P = g.to_array(g.pos)
    P[3:, :, 0] += 40.0                              # interval 2 becomes 40 m longer
    z = P[g.vsample, g.vagent, 0] + 1j * P[g.vsample, g.vagent, 1]
    tw = time_warp(g, z, max_factor=3.0)
    assert tw.bounded
    assert tw.intervals.max() <= 3.0 * g.dt * (1 + 1e-9)
    assert tw.intervals.min() >= g.dt / 3.0 * (1 - 1e-9)


@pytest.mark.parametrize("kw, match", [({"smoothness": -1}, "smoothness"),
                                       ({"max_factor": 1.0}, "max_factor")])
def test_bad_parameters_are_named(stretched, kw, match):
    g, z = stretched
    with pytest.raises(StvizError, match=match):
        time_warp(g, z, **kw)
