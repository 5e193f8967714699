"""solver.post.postprocess: the §6 pipeline's result is measured frame by frame
(check_frames), its rules for what stays unresolved, and the [[post]] options."""

import numpy as np
import pytest

from collision_common import head_on
from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.motion import Motion
from solver.post.obstacles import Circle
from solver.post.postprocess import (check_finite, check_frames, describe_unresolved,
                                     options_from_spec, postprocess, retry_threshold, unresolved,
                                     _ranges)


def test_pipeline_result_keeps_the_threshold_in_the_written_frames():
    g = head_on(offset=0.2, planes=10)
    res = postprocess(g, threshold=0.5)
    assert res.ok and res.frames_ok
    fc = check_frames(res.motion, 0.5)
    assert fc["pair_frames"] == 0 and fc["closest"] >= 0.5 * (1 - 1e-9)
    assert res.motion.ids == g.ids and res.motion.fps == g.motion.fps
    assert len(res.times) == g.T and res.times[0] == g.times[0]
    assert "resampled:" in res.report() and "time warping" in res.report()


def test_no_timewarp_no_resample_keeps_times_and_returns_no_motion():
    g = head_on(offset=3.0)
    res = postprocess(g, timewarp=False, resample=False)
    assert res.motion is None and res.timewarp is None and res.frame_check == {}
    assert np.array_equal(res.times, g.times) and np.array_equal(res.positions, g.pos)
    assert not res.frames_ok                         # nothing was written, nothing measured


def test_check_frames_counts_pairs_inside_points_and_depths():
    P = np.array([[[0, 0], [0.3, 0], [5, 5]], [[0, 0], [1, 0], [5, 5]]], float)
    m = Motion(P, [1, 2, 3], 10, frame0=7)
    fc = check_frames(m, 0.5, obstacles=[Circle((5, 5), 0.5)])
    assert fc["pair_frames"] == 1 and fc["pairs"] == 1 and np.isclose(fc["closest"], 0.3)
    assert fc["inside_frames"] == 2 and np.isclose(fc["deepest"], 0.5)
    assert fc["frames"] == [7, 8]
    assert check_frames(m, 0.2)["pair_frames"] == 0
    assert check_frames(m, 0.5, [Circle((9, 9), 0.1)], clearance=0.0)["inside_frames"] == 0
    assert check_frames(m, 0.5, [Circle((5, 5.7), 0.5)], clearance=0.3)["inside_frames"] == 2


def test_retry_threshold_raises_by_one_and_a_half_the_shortfall():
    thr, clr = retry_threshold(0.5, 0.0, 0.5, {"pair_frames": 2, "inside_frames": 0, "closest": 0.4})
    assert np.isclose(thr, 0.65) and clr == 0
    thr, clr = retry_threshold(0.5, 0.1, 0.5, {"pair_frames": 0, "inside_frames": 1, "deepest": 0.02},
                               clearance=0.1)
    assert thr == 0.5 and np.isclose(clr, 0.1 + 1.5 * 0.12 + 1e-3)


def test_unresolved_names_what_a_stuck_collisions_entry_left():
    g = head_on(offset=0.2, planes=2)                # every vertex held: stuck
    res = postprocess(g, threshold=0.5)
    assert not res.ok
    rec = [{"op": "collisions", "graph": g, "result": res}]
    (u,) = unresolved(rec)
    assert u["reason"] == "stuck" and u["pairs"] == 1 and np.isclose(u["closest"], 0.2)
    line = describe_unresolved(u)
    assert line.startswith("post[0] (collisions) left 1 pair of individuals closer than 0.5 m")
    assert "stuck" in line
    ok = postprocess(head_on(offset=3.0), threshold=0.5)
    assert unresolved([{"op": "collisions", "graph": g, "result": ok}]) == []
    assert unresolved([{"op": "timewarp", "graph": g, "result": res}]) == []   # re-times only


def test_ranges():
    assert _ranges([3, 4, 5, 7, 9, 10]) == "frames 3-5, 7, 9-10"
    assert _ranges(list(range(0, 20, 2))) == "frames 0, 2, 4, 6, ..."


def test_check_finite_names_the_individual_and_frame():
    m = two_rows(5)
    assert check_finite(m, "x") is m
    P = np.array(m.positions)
    P[3, 2] = [np.inf, 0]
    # a Motion refuses infinite positions itself: a computed result that skipped
    # those checks, with one (runs of P, frame0 10)
    from solver.motion import runs_of
    bad = object.__new__(type(m))
    bad._set(m.ids, m.fps, 10, m.source, m.meta, m.clip, *runs_of(P), len(P), check=False)
    with pytest.raises(StvizError, match=r"the edit gives individual 2 at frame 13 .*nothing written"):
        check_finite(bad, "the edit")


def test_options_from_spec_checks_keys_and_types():
    o = options_from_spec({"threshold": 0.6, "timewarp": False, "fps": None, "spline_rounds": 2,
                           "obstacles": [{"type": "circle", "center": [0, 0], "radius": 1}]})
    assert o["threshold"] == 0.6 and o["timewarp"] is False and o["fps"] is None
    assert isinstance(o["obstacles"][0], Circle)
    for spec, msg in (({"treshold": 1}, "unknown option 'treshold'"),
                      ({"timewarp": "yes"}, "'timewarp' must be bool"),
                      ({"threshold": True}, "'threshold' must be float"),
                      ({"spline_rounds": 1.5}, "'spline_rounds' must be int"),
                      ({"fps": 0}, "fps"), ({"threshold": 1e12}, "threshold"),
                      ([], "must be a mapping")):
        with pytest.raises(StvizError, match=msg):
            options_from_spec(spec, "post[0]")


def test_bad_arguments_are_named():
    g = MotionGraph(two_rows(31))
    with pytest.raises(StvizError, match="needs a MotionGraph"):
        postprocess(None)
    with pytest.raises(StvizError, match="spline_rounds"):
        postprocess(g, spline_rounds=-1)
    with pytest.raises(StvizError, match="fps"):
        postprocess(g, fps=-3)
