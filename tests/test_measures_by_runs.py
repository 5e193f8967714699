"""Issue 17 item 4: the measures of a Motion (solver.metrics, the postprocess's
check_frames / frame_depths) work run by run and give the numbers of the dense
(F, N, 2) formulas, on motions where people come and go, stand still, leave
gaps and are absent throughout; their memory follows the samples, not
frames x individuals."""
import tracemalloc
import warnings

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

from solver import metrics as M
from solver.motion import Motion
from solver.post.obstacles import Circle
from solver.post.postprocess import check_frames, frame_depths
from solver.post.walls import WalkableArea


def comings_and_goings(seed=0, F=40, N=9):
    """Walkers entering late and leaving early, one standing still, one with a
    gap of two frames, one present for a single frame, one never present, two
    walking side by side closer than 0.5 m."""
    rng = np.random.default_rng(seed)
    P = np.full((F, N, 2), np.nan)
    for n in range(N - 1):
        a = int(rng.integers(0, F // 2))
        b = int(rng.integers(a + 1, F + 1))
        t = np.arange(a, b)
        v = rng.normal(0, 1.2, 2)
        P[a:b, n] = rng.uniform(-3, 3, 2) + v * t[:, None] / 10 + rng.normal(0, 0.03, (b - a, 2))
    P[:, 1] = (1.0, 1.0)                          # standing still throughout
    P[10:12, 2] = np.nan                          # a gap inside a run
    P[:, 3] = np.nan
    P[7, 3] = (0.5, 0.5)                          # one frame
    P[:, 4] = P[:, 5] + (0.3, 0.0)                # a couple, 0.3 m apart
    return Motion(P, [f"p{n}" for n in range(N)], 10.0)          # the last: never present


def edited(m, seed=1):
    rng = np.random.default_rng(seed)
    return m.with_(xy=m.xy + rng.normal(0, 0.15, m.xy.shape))


# -- the dense formulas the run-by-run measures must reproduce -----------------------
def dense_speed_changes(m):
    v = np.linalg.norm(np.diff(m.positions, axis=0), axis=2) * m.fps
    return np.abs(np.diff(v, axis=0))


def dense_depths(P, obstacles, near=None, segments=False):
    out = np.full(P.shape[0], -np.inf)
    for f in range(P.shape[0]):
        p = P[f][~np.isnan(P[f, :, 0])]
        z = p[:, 0] + 1j * p[:, 1]
        for ob in obstacles:
            if len(z):
                d = ob.depth(z, near=near) if near is not None and getattr(ob, "unbounded", False) \
                    else ob.depth(z)
                out[f] = max(out[f], float(np.max(d)))
            if segments and getattr(ob, "unbounded", False) and f + 1 < P.shape[0]:
                both = ~np.isnan(P[f, :, 0]) & ~np.isnan(P[f + 1, :, 0])
                if both.any():
                    z0 = P[f, both, 0] + 1j * P[f, both, 1]
                    z1 = P[f + 1, both, 0] + 1j * P[f + 1, both, 1]
                    out[f] = max(out[f], float(np.max(ob.deepest_on_segments(z0, z1, near=0.0)[1])))
    return out


CASES = [comings_and_goings(s) for s in range(4)]


@pytest.mark.parametrize("m", CASES)
def test_speeds_and_jumps_equal_the_dense_formulas(m):
    P = m.positions
    dense = {}
    for n, a in enumerate(m.ids):
        q = P[:, n][~np.isnan(P[:, n, 0])]
        if len(q) >= 2:
            dense[a] = float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum() / ((len(q) - 1) / m.fps))
    assert M.mean_speeds(m) == dense
    a = dense_speed_changes(m)
    np.testing.assert_array_equal(M.speed_changes(m), a)
    f, n = np.unravel_index(np.nanargmax(a), a.shape)
    assert M.speed_jump_at(m) == (float(a[f, n]), m.ids[n], int(f + 1))
    for rows in ([0, 9, 18, 27], [5], [3, 4, 30]):
        at = np.zeros(len(a), bool)
        r = (np.asarray(rows)[:, None] + [-2, -1, 0]).ravel()
        at[r[(r >= 0) & (r < len(a))]] = True
        want = np.nanmax(a[at]) / np.nanmax(a[~at])
        assert M.plane_step_ratio(m, rows) == want


def test_a_tie_picks_the_first_frame_then_the_first_individual():
    x = np.r_[0.0, 0.1, 0.4, 0.7]                  # a 2 m/s jump at frame 1 ...
    P = np.zeros((4, 3, 2))
    P[:, 0, 0] = np.r_[0.0, 0.0, 0.0, 0.2]         # ... and the same later, for an earlier individual
    P[:, 1, 0] = x
    P[:, 2, 0] = x
    m = Motion(P, ["a", "b", "c"], 10.0)
    val, who, row = M.speed_jump_at(m)
    assert (who, row) == ("b", 1) and np.isclose(val, 2.0)


@pytest.mark.parametrize("m", CASES)
def test_pairs_clearance_and_per_frame_equal_the_dense_formulas(m):
    e = edited(m)
    P, Q = e.positions, m.positions
    frames, closest, pairs = 0, np.inf, set()
    for f in range(e.n_frames):
        idx = np.nonzero(~np.isnan(P[f, :, 0]))[0]
        if len(idx) < 2:
            continue
        ab = cKDTree(P[f, idx]).query_pairs(0.5 * (1 - 1e-9), output_type="ndarray")
        if len(ab):
            frames += 1
            i, j = idx[ab[:, 0]], idx[ab[:, 1]]
            closest = min(closest, float(np.linalg.norm(P[f, i] - P[f, j], axis=1).min()))
            pairs |= {(e.ids[a], e.ids[b]) for a, b in zip(i, j)}
    got = M.close_pairs(m, e, 0.5)
    assert got["frames"] == frames > 0 and got["closest"] == closest and got["pairs"] == len(pairs)
    assert got["new_frames"] <= frames
    ob = [Circle((0.0, 0.0), 1.5)]
    pf = M.per_frame(e, ob)
    v = np.linalg.norm(np.diff(P, axis=0), axis=2) * e.fps
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)            # frames without anyone
        speed = np.r_[np.nan, np.nanmean(v, axis=1)]
    np.testing.assert_allclose(pf["speed"], speed, rtol=1e-13, equal_nan=True)
    near = np.full(e.n_frames, np.nan)
    for f in range(e.n_frames):
        p = P[f][~np.isnan(P[f, :, 0])]
        if len(p) >= 2:
            near[f] = cKDTree(p).query(p, k=2)[0][:, 1].min()
    np.testing.assert_array_equal(pf["clearance"], near)
    dep = dense_depths(P, ob)
    np.testing.assert_array_equal(pf["obstacle_clearance"], np.where(np.isfinite(dep), -dep, np.nan))
    assert M.same_frames(m, e) and not M.same_frames(m, e.window(0, e.n_frames - 1))


@pytest.mark.parametrize("m", CASES)
def test_frame_depths_and_check_frames_equal_the_dense_formulas(m):
    e = edited(m)
    room = WalkableArea(shapely.box(-2.5, -2.5, 2.5, 2.5), radius=0.25)
    obs = [Circle((0.5, 0.0), 0.7), room]
    for kw in ({}, {"near": 0.5, "segments": True}):
        want = dense_depths(e.positions, obs, **kw)
        np.testing.assert_array_equal(frame_depths(e, obs, **kw), want)
        np.testing.assert_array_equal(frame_depths(e.positions, obs, **kw), want)
    fc = check_frames(e, 0.5, [Circle((0.5, 0.0), 0.7)])
    P = e.positions
    bad = []
    for f in range(e.n_frames):
        p = P[f][~np.isnan(P[f, :, 0])]
        close = len(p) >= 2 and cKDTree(p).query(p, k=2)[0][:, 1].min() < 0.5 * (1 - 1e-9)
        inside = len(p) and np.max(Circle((0.5, 0.0), 0.7).depth(p[:, 0] + 1j * p[:, 1])) > 1e-9
        if close or inside:
            bad.append(e.frame0 + f)
    assert fc["frames"] == bad and len(bad) > 0


def long_and_sparse(frames=40_000, people=400):
    """Each individual present for 20 frames, one after another: 8 000 samples
    on a 40 000 x 400 frame axis (a dense copy: 256 MB)."""
    rng = np.random.default_rng(3)
    starts = np.arange(people) * (frames // people)
    samples = [rng.normal(0, 1, 2) + np.cumsum(rng.normal(0, 0.1, (20, 2)), axis=0) for _ in starts]
    return Motion.from_runs(list(range(people)), starts, samples, 10.0, n_frames=frames)


def test_memory_follows_the_samples_not_frames_times_individuals():
    m = long_and_sparse()
    dense_bytes = m.n_frames * m.n_agents * 16
    ob = [Circle((0.0, 0.0), 0.5), WalkableArea(shapely.box(-9, -9, 9, 9), radius=0.25)]
    for name, run in (("mean_speeds", lambda: M.mean_speeds(m)),
                      ("speed_jump_at", lambda: M.speed_jump_at(m)),
                      ("plane_step_ratio", lambda: M.plane_step_ratio(m, np.arange(0, m.n_frames, 50))),
                      ("close_pairs", lambda: M.close_pairs(m, m, 0.5)),
                      ("per_frame", lambda: M.per_frame(m, ob)),
                      ("check_frames", lambda: check_frames(m, 0.5, ob)),
                      ("frame_depths", lambda: frame_depths(m, ob, near=0.5, segments=True))):
        tracemalloc.start()
        run()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        # per frame arrays (F,) and per-sample work, far below one dense copy
        assert peak < dense_bytes / 20, (name, peak)
    assert "positions" not in m._cache
