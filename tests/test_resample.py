"""§6.2: splines through v' at t', resampled at the clip's frame rate, exported."""
import numpy as np
import pytest

from solver import MotionGraph, StvizError
from solver.dev.figures import fig9_narrow_opening
from solver.io import read_motion, write_csv
from solver.motion import Motion
from solver.post.postprocess import postprocess
from solver.post.resample import frame_grid, resample, trajectory_splines
from solver.dev.synth import marching_group
from solver.post.timewarp import time_warp


@pytest.fixture(scope="module")
def warped():
    """A jittery group with late arrivals and early leavers, deformed and time-warped."""
    m = marching_group(7, 400, fps=25, speed=1.3, jitter=0.15, seed=1)
    P = m.positions.copy()
    P[:40, 2] = np.nan                 # arrives at frame 40 (between planes 1 and 2)
    P[330:, 5] = np.nan                # leaves after frame 329
    m = Motion(P, ["a", "b", "c", "d", "e", "f", "g"], 25.0, frame0=7)
    g = MotionGraph(m)
    rng = np.random.default_rng(0)
    z = g.pos * (1 + 0.3 * np.sin(np.arange(g.V) / 9)) + rng.normal(0, 0.1, g.V)
    tw = time_warp(g, z)
    return g, z, tw.times


def test_splines_pass_through_the_vertices_at_their_times(warped):
    g, z, t = warped
    assert np.abs(np.diff(t) - g.dt).max() > 0.05            # the timing really changed
    for j, (spline, knots) in enumerate(trajectory_splines(g, z, t)):
        planes = np.nonzero(g.vid[:, j] >= 0)[0]
        np.testing.assert_allclose(knots, t[planes])
        xy = spline(t[planes])
        v = z[g.vid[planes, j]]
        np.testing.assert_allclose(xy[:, 0] + 1j * xy[:, 1], v, atol=1e-9)


def test_resampled_motion_keeps_fps_ids_and_frame0(warped):
    g, z, t = warped
    out = resample(g, z, t)
    m = g.motion
    assert out.fps == m.fps and out.ids == m.ids and out.frame0 == m.frame0
    # the plane times go onto the frame grid (at most half a frame each), then
    # frames every 1/fps up to the warped end of the last frame, rounded to a frame
    tq = frame_grid(t, m.fps)
    assert np.abs(tq - t).max() <= 0.5 / m.fps + 1e-12
    end = tq[-1] + (m.n_frames - 1 - g.sample_frames[-1]) / m.fps * (tq[-1] - tq[-2]) / g.dt
    assert out.n_frames == int(np.round(end * m.fps)) + 1
    # every plane is an output frame, where the positions are the vertices
    for i in range(g.T):
        f = int(round(tq[i] * m.fps))
        present = g.vid[i] >= 0
        got = out.positions[f, present]
        want = z[g.vid[i, present]]
        np.testing.assert_allclose(got[:, 0] + 1j * got[:, 1], want, atol=1e-9)
    # presence: one contiguous run each, late arrival starts late, early leaver ends early
    pres = out.present
    for j in range(out.n_agents):
        f = np.nonzero(pres[:, j])[0]
        assert len(f) and (np.diff(f) == 1).all()
    first = [np.nonzero(pres[:, j])[0][0] for j in range(out.n_agents)]
    last = [np.nonzero(pres[:, j])[0][-1] for j in range(out.n_agents)]
    assert first[2] > 30 and first[0] == 0 and last[5] < last[0] - 40


def test_unchanged_straight_motion_is_reproduced_frame_by_frame():
    m = marching_group(5, 320, fps=30, speed=1.3)     # straight lines at constant speed
    P = m.positions.copy()
    P[:45, 1] = np.nan                                # arrives between planes 1 and 2
    m = Motion(P, m.ids, m.fps)
    g = MotionGraph(m)                                # planes at 0, 30, ..., 300: a 19-frame tail
    out = resample(g, g.pos)                          # original times, original vertices
    assert out.n_frames == m.n_frames
    np.testing.assert_allclose(out.positions, m.positions, atol=1e-9)
    # a shifted motion keeps its end pieces shifted along with the end vertices
    out = resample(g, g.pos + (2 - 1j))
    np.testing.assert_allclose(out.positions, m.positions + [2, -1], atol=1e-9)


def test_export_round_trips_in_the_input_layout(tmp_path, warped):
    g, z, t = warped
    out = resample(g, z, t)
    path = write_csv(out, tmp_path / "post.csv")
    back = read_motion(path, fps=out.fps)
    # ids come back in order of first appearance (write_csv's documented rule)
    assert sorted(back.ids) == sorted(out.ids) and back.fps == out.fps and back.frame0 == out.frame0
    np.testing.assert_array_equal(back.select(out.ids).positions, out.positions)
    assert path.read_text().splitlines()[0] == "frame,agent,x,y"


def test_pipeline_output_frames_keep_the_threshold():
    case = fig9_narrow_opening()
    res = postprocess(case.graph, case.positions, case.obstacles, case.threshold)
    assert res.ok and res.frames_ok
    P = res.motion.positions
    D = np.linalg.norm(P[:, :, None] - P[:, None], axis=3)
    n = P.shape[1]
    D[:, np.arange(n), np.arange(n)] = np.inf
    assert np.nanmin(D) >= case.threshold * (1 - 1e-9)
    z = P[..., 0] + 1j * P[..., 1]
    for o in case.obstacles:
        assert not (np.abs(z - o.center) < o.radius).any()
    assert res.motion.fps == case.graph.motion.fps and res.motion.ids == case.graph.ids
    assert set(res.timings) >= {"collisions_s", "timewarp_s", "resample_s", "total_s"}


def test_bad_times_are_refused(warped):
    g, z, t = warped
    with pytest.raises(StvizError, match="increasing"):
        resample(g, z, t[::-1])
    with pytest.raises(StvizError, match="one entry per plane"):
        resample(g, z, t[:-1])


def test_pipeline_options_from_an_edit_list_entry():
    from solver.post.postprocess import options_from_spec
    opts = options_from_spec({"threshold": 1, "spline_rounds": 0,
                              "obstacles": [{"type": "circle", "name": "tree", "center": [5, 0],
                                             "radius": 0.5}]})
    assert opts["threshold"] == 1.0 and opts["obstacles"][0].name == "tree"
    g = MotionGraph(marching_group(4, 181, fps=30, speed=1.3))
    stages = []
    res = postprocess(g, g.pos, progress=lambda st, k, info: stages.append(st), **opts)
    assert stages[0] == "collisions" and stages[-2:] == ["timewarp", "resample"]
    assert res.ok and len(res.rounds) == 1
    with pytest.raises(StvizError, match="unknown option 'thresh'"):
        options_from_spec({"thresh": 1})
    with pytest.raises(StvizError, match="'threshold' must be float"):
        options_from_spec({"threshold": "far"})
