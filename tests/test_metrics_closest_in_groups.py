"""solver.metrics.closest_in_groups (the review plot's closest pair per frame,
one k-d tree for every frame): each group's value is, to the last bit, the
closest-pair distance a k-d tree of that group alone gives; NaN for groups
of fewer than two points; duplicates give 0; per_frame's clearance of a
motion is the frame-by-frame one."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from solver import metrics as M
from solver.dev.synth import marching_group


def one_by_one(bounds, xy):
    out = np.full(len(bounds) - 1, np.nan)
    for g in range(len(bounds) - 1):
        p = xy[bounds[g]:bounds[g + 1]]
        if len(p) >= 2:
            out[g] = cKDTree(p).query(p, k=2)[0][:, 1].min()
    return out


@pytest.mark.parametrize("seed", range(5))
def test_every_group_is_the_closest_pair_of_that_group_alone(seed):
    rng = np.random.default_rng(seed)
    sizes = rng.choice([0, 1, 2, 3, 17, 60], size=40)
    bounds = np.r_[0, np.cumsum(sizes)]
    xy = rng.normal(scale=rng.choice([1e-3, 1.0, 300.0]), size=(bounds[-1], 2)) + rng.normal(scale=1e4, size=2)
    got = M.closest_in_groups(bounds, xy)
    want = one_by_one(bounds, xy)
    assert got.tobytes() == want.tobytes()
    assert np.isnan(got[sizes < 2]).all() and np.isfinite(got[sizes >= 2]).all()


def test_a_duplicate_point_gives_zero_and_a_far_group_does_not_reach_another():
    xy = np.array([[0.0, 0.0], [0.0, 0.0], [5.0, 5.0],      # duplicates: 0
                   [1000.0, 0.0],                            # alone: NaN (its nearest is elsewhere)
                   [0.0, 0.5], [900.0, 0.0]])                # far apart within the group
    bounds = np.array([0, 3, 4, 6])
    got = M.closest_in_groups(bounds, xy)
    assert got[0] == 0.0 and np.isnan(got[1]) and got[2] == np.hypot(900.0, 0.5)


def test_no_points_give_nan_everywhere():
    assert np.isnan(M.closest_in_groups(np.array([0, 0, 0]), np.zeros((0, 2)))).all()


def test_per_frame_clearance_is_the_frame_by_frame_one():
    m = marching_group(30, 40, fps=10, speed=1.2, spacing=0.7, columns=5)
    rows, bounds, _, xy = M.frames_of_samples(m)
    want = np.full(m.n_frames, np.nan)
    want[rows] = one_by_one(bounds, xy)
    assert M.per_frame(m)["clearance"].tobytes() == want.tobytes()
