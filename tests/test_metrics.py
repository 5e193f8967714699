"""solver.metrics: each measure on a motion whose answer is known by construction."""
import numpy as np
import pytest

from solver.dev.synth import marching_group, two_rows
from solver.graph import MotionGraph
from solver.metrics import (close_pairs, heading_gap_deg, mean_speeds, per_frame, plane_step_ratio,
                            same_frames, speed_changes, speed_jump, speed_jump_at, speed_ratio,
                            triangle_scale_error)
from solver.motion import Motion, as_complex


def test_triangle_scale_error_measures_area_change():
    g = MotionGraph(two_rows(61), sample_every=30)
    assert triangle_scale_error(g, g.pos) == 0
    assert np.isclose(triangle_scale_error(g, g.pos * 2 + 5), 3.0)       # areas x4
    assert np.isclose(triangle_scale_error(g, g.pos * np.exp(1j)), 0, atol=1e-12)


def test_heading_gap_is_zero_when_the_formation_turns_with_its_heading():
    m = marching_group(9, 61, fps=30, columns=3)
    g = MotionGraph(m, sample_every=30)
    assert heading_gap_deg(g, g.pos) < 1e-9
    assert heading_gap_deg(g, g.pos * np.exp(0.5j)) < 1e-6            # all turned together
    last = g.vsample == g.T - 1
    z = g.pos.copy()
    c = z[last].mean()
    z[last] = c + (z[last] - c) * np.exp(1j * np.radians(30))         # formation turns alone
    assert np.isclose(heading_gap_deg(g, z), 30, atol=1e-6)


def test_mean_speeds_and_speed_ratio():
    m = two_rows(31, speed=1.3)
    s = mean_speeds(m)
    assert s.keys() == set(range(5)) and np.allclose(list(s.values()), 1.3)
    z = as_complex(m.positions)
    fast = m.with_(positions=np.stack([(z * 2).real, (z * 2).imag], 2))
    r = speed_ratio(m, fast)
    assert np.isclose(r["max"], 2) and np.isclose(r["min"], 2) and r["individuals"] == 5
    still = Motion(np.zeros((5, 2, 2)), [1, 2], 10)
    assert speed_ratio(still, still) == {"max": 1.0, "mean": 1.0, "min": 1.0, "individuals": 0}
    P = m.positions.copy()
    P[1:, 0] = np.nan                                 # present once: no speed
    assert 0 not in mean_speeds(m.with_(positions=P))


def test_speed_jump_finds_the_step_its_size_and_where():
    x = np.r_[np.arange(10) * 0.1, 0.9 + np.arange(1, 11) * 0.3]      # 1 m/s then 3 m/s at 10 fps
    P = np.stack([x, np.zeros_like(x)], 1)[:, None]
    P = np.concatenate([np.zeros_like(P), P], axis=1)
    m = Motion(P, ["still", "walker"], 10)
    assert np.isclose(speed_jump(m), 2.0)
    val, who, f = speed_jump_at(m)
    assert who == "walker" and f == 9 and np.isclose(val, 2.0)
    assert speed_changes(m).shape == (18, 2)
    assert speed_jump_at(m.window(0, 2)) == (0.0, None, None)


def test_plane_step_ratio_is_large_for_a_step_at_the_planes_only():
    t = np.arange(61)
    rows = np.arange(0, 61, 10)
    v = np.where((t // 10) % 2 == 0, 1.0, 1.5)        # speed steps at every plane
    x = np.cumsum(v) * 0.1
    m = Motion(np.stack([x, 0 * x], 1)[:, None], [1], 10)
    assert plane_step_ratio(m, rows) > 1e6
    smooth = two_rows(61)
    z = as_complex(smooth.positions)
    z = z + 0.05 * np.sin(np.arange(61) / 3)[:, None]
    assert plane_step_ratio(smooth.with_(positions=np.stack([z.real, z.imag], 2)), rows) < 3


def test_close_pairs_tells_new_pairs_from_old_ones():
    P = np.zeros((3, 3, 2))
    P[:, 1, 0] = 0.3                  # 0 and 1: a couple, 0.3 m apart throughout
    P[:, 2, 0] = 5.0
    orig = Motion(P, ["a", "b", "c"], 10)
    Q = P.copy()
    Q[1, 2, 0] = 0.5                  # the edit brings c next to a at frame 1
    Q[2, 1, 0] = 0.1                  # and b 0.2 m closer to a at frame 2
    r = close_pairs(orig, Motion(Q, ["a", "b", "c"], 10), threshold=0.6)
    assert r["frames"] == 3 and r["new_frames"] == 2
    assert np.isclose(r["closest"], 0.1) and np.isclose(r["closest_new"], 0.1)
    assert r["pairs"] == 3 and r["new_pairs"] == 3   # (a,b) counts as new at frame 2
    r = close_pairs(orig, orig, threshold=0.6)
    assert r["new_frames"] == 0 and r["closest_new"] is None and np.isclose(r["closest"], 0.3)
    assert close_pairs(orig, orig, threshold=0.2)["frames"] == 0


def test_per_frame_speed_clearance_and_obstacle_distance():
    m = two_rows(11, speed=1.3)
    pf = per_frame(m)
    assert np.isnan(pf["speed"][0]) and np.allclose(pf["speed"][1:], 1.3)
    assert np.allclose(pf["clearance"], 1.0)                 # front row 1 m apart, back 1.118 m
    assert np.isnan(pf["obstacle_clearance"]).all()
    obst = per_frame(m, obstacles=[{"type": "circle", "center": [0, 0], "radius": 0.5}])
    oc = obst["obstacle_clearance"]
    assert np.isclose(oc[0], -0.5)                    # individual 1 at the disc's centre
    assert np.isclose(oc[-1], -(0.5 - 1.3 * 10 / 30))  # walked 0.433 m of the way out


def test_same_frames():
    m = two_rows(11)
    assert same_frames(m, m.copy())
    assert not same_frames(m, m.with_(frame0=1))
    assert not same_frames(m, m.select([1, 0, 2, 3, 4]))
    assert not same_frames(m, m.window(0, 10))
