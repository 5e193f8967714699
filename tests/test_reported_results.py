"""Issue 21, success reported over a wrong result: what `apply`, `export`,
`shot` and `movie` report after the postprocess is what the written result
measures; the clip's ends survive a time warp and a resampling; no command
writes non-finite points; a resampling is bounded before it allocates."""
import contextlib
import io
import tracemalloc

import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.io import read_motion, write_csv
from solver.motion import Motion
from solver.post.postprocess import check_finite, check_frames, postprocess, unresolved
from solver.post.resample import MAX_FRAMES, frame_grid, resample
from solver.dev.synth import two_rows
from stviz.cli import main

HEAD = """[scene]
sample_every = 10
threshold = {threshold}
[[clips]]
source = "rows.csv"
fps = 10
"""


def _cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(map(str, argv)))
        except SystemExit as e:
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture
def folder(tmp_path):
    write_csv(two_rows(51, fps=10, spacing=0.6), tmp_path / "rows.csv")   # neighbours 0.6 m apart
    return tmp_path


def _scene(folder, name, body, threshold=0.65):
    p = folder / name
    p.write_text(HEAD.format(threshold=threshold) + body)
    return p


# the four ways a collision pass ended with pairs left and exit status 0
UNRESOLVED = {
    "max_iterations-0": ('[[post]]\nop = "collisions"\nmax_iterations = 0\n', 0.65),
    "max_seconds-1e-9": ('[[post]]\nop = "collisions"\nmax_seconds = 1e-9\n', 0.65),
    "threshold-1000m": ('[[post]]\nop = "collisions"\n', 1000.0),
    "pinned-overlap": ('[[constraints]]\nop = "pin"\nagent = 0\nsample = 2\nat = [2.6, 0.0]\n'
                       '[[constraints]]\nop = "pin"\nagent = 1\nsample = 2\nat = [2.6, 0.05]\n'
                       '[[post]]\nop = "collisions"\n', 0.5),
    "postprocess-max_iterations-0": ('[[post]]\nop = "postprocess"\nmax_iterations = 0\n', 0.65),
}


@pytest.mark.parametrize("command", ["apply", "export"])
@pytest.mark.parametrize("case", list(UNRESOLVED))
def test_an_unresolved_pass_is_refused_and_nothing_written(folder, command, case):
    body, thr = UNRESOLVED[case]
    scene = _scene(folder, "s.toml", body, thr)
    out = folder / "out.csv"
    rc, stdout, err = _cli(command, scene, "-o", out)
    assert rc == 2, (case, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stviz: error: "), err
    assert "post[0]" in lines[0] and "closer than" in lines[0] and "--allow-unresolved" in lines[0]
    assert not out.exists() and "wrote" not in stdout


@pytest.mark.parametrize("case", list(UNRESOLVED))
def test_allow_unresolved_writes_and_says_what_remains_as_measured(folder, case):
    body, thr = UNRESOLVED[case]
    scene = _scene(folder, "s.toml", body, thr)
    out = folder / "out.csv"
    rc, stdout, err = _cli("apply", scene, "-o", out, "--allow-unresolved")
    assert rc == 0, err
    warning = [ln for ln in err.splitlines() if ln.startswith("stviz: warning:")]
    assert len(warning) == 1, err
    # the numbers it gives are those of the written file
    m = read_motion(out, fps=10)
    fc = check_frames(m, thr)
    assert fc["pair_frames"] > 0
    w = warning[0]
    assert f"{fc['pairs']} pair" in w, (w, fc["pairs"])
    assert f"closest {fc['closest']:.3g} m" in w, (w, fc["closest"])
    assert f"on {fc['pair_frames']} frame" in w, (w, fc["pair_frames"])
    assert f"frames {fc['frames'][0]}" in w


def test_a_resolved_pass_reports_success_and_keeps_the_threshold(folder):
    scene = _scene(folder, "s.toml", '[[post]]\nop = "collisions"\n', 0.5)
    out = folder / "out.csv"
    rc, stdout, err = _cli("apply", scene, "-o", out)
    assert rc == 0 and "warning" not in err, err
    assert check_frames(read_motion(out, fps=10), 0.5)["pair_frames"] == 0


def test_the_rule_judges_the_written_frames_too(folder):
    """A pass resolved between the planes whose written frames still come too close
    is unresolved: `unresolved` reads the frame check of every clearance entry."""
    from solver.scene.replay import run_scene
    from solver.scene.document import load_scene
    r = run_scene(load_scene(_scene(folder, "s.toml", '[[post]]\nop = "collisions"\n', 0.5)))
    rec = dict(r.post[0])
    assert unresolved([rec]) == []
    pr = rec["result"]
    pr.frame_check = dict(pr.frame_check, pair_frames=2, pairs=1, closest=0.3, frames=[7, 8])
    (p,) = unresolved([rec])
    assert (p["pairs"], p["closest"], p["frames"], p["reason"]) == (1, 0.3, [7, 8], "resolved")


@pytest.mark.parametrize("command", ["shot", "movie"])
def test_shot_and_movie_draw_an_unresolved_result_with_a_warning(folder, command, rendering):
    scene = _scene(folder, "s.toml", UNRESOLVED["max_iterations-0"][0])
    out = folder / ("o.png" if command == "shot" else "o.gif")
    extra = ["--size", "64x48"] + (["--rate", "2"] if command == "movie" else [])
    rc, _, err = _cli(command, scene, "-o", out, *extra)
    assert rc == 0 and out.stat().st_size > 0, err
    (w,) = [ln for ln in err.splitlines() if ln.startswith("stviz: warning:")]
    assert "3 pairs" in w and "closest 0.6 m" in w and "drawn as it is" in w


# -- the clip's ends survive the postprocess ----------------------------------------------
def _dragged(motion, plane, by, sample_every=10, agent=0, pin=(0, 0)):
    g = MotionGraph(motion, sample_every=sample_every)
    ed = Editor(g)
    ed.pin(*pin)
    v = g.vid[plane, agent]
    target = g.pos[v] + complex(*by)
    ed.drag(agent, plane, (target.real, target.imag))
    ed.solve()
    return g, ed, target


def _at(m, frame, agent):
    p = m.positions[frame, agent]
    return complex(p[0], p[1])


@pytest.mark.parametrize("timewarp", [True, False])
@pytest.mark.parametrize("by", [(0.0, 0.05), (0.0, -0.3), (0.4, 1.0), (-0.2, -1.0)])
def test_a_drag_at_the_last_plane_is_the_last_frame(by, timewarp):
    m = two_rows(51, fps=10)
    g, ed, target = _dragged(m, plane=5, by=by)
    r = postprocess(g, ed.positions, held=list(ed.fixed), threshold=0.3, timewarp=timewarp)
    out = r.motion
    # a warp that changes the duration by less than half a frame keeps the frame count
    if abs(r.times[-1] - g.times[-1]) < 0.5 / m.fps:
        assert out.n_frames == m.n_frames
    assert out.n_frames - 1 == round(r.times[-1] * m.fps)
    assert abs(_at(out, out.n_frames - 1, 0) - target) < 1e-9
    for j in range(m.n_agents):                       # every first frame where it was
        assert abs(_at(out, 0, j) - ed.positions[g.vid[0, j]]) < 1e-9


def test_the_rounding_to_frames_moves_no_plane_more_than_half_a_frame():
    """The warped times go onto the frame grid: each plane is a written frame,
    none moved by more than half a frame."""
    m = two_rows(51, fps=10)
    g, ed, _ = _dragged(m, plane=5, by=(0.0, 1.0))
    r = postprocess(g, ed.positions, held=list(ed.fixed), threshold=0.3)
    from solver.post.timewarp import time_warp
    raw = time_warp(g, r.positions).times
    assert np.abs(r.times - raw).max() <= 0.5 / m.fps + 1e-12
    k = r.times * m.fps
    assert np.abs(k - np.round(k)).max() < 1e-9
    for i in range(g.T):
        f = int(round(k[i]))
        for j in range(g.N):
            assert abs(_at(r.motion, f, j) - r.positions[g.vid[i, j]]) < 1e-9


def test_a_drag_at_the_first_plane_is_the_first_frame():
    m = two_rows(51, fps=10)
    g, ed, target = _dragged(m, plane=0, by=(0.0, 0.8), pin=(1, 5))
    r = postprocess(g, ed.positions, held=list(ed.fixed), threshold=0.3)
    assert abs(_at(r.motion, 0, 0) - target) < 1e-9
    assert abs(_at(r.motion, r.motion.n_frames - 1, 1) - ed.positions[g.vid[-1, 1]]) < 1e-9


def test_ends_of_individuals_who_enter_and_leave_mid_clip_survive():
    """One enters at frame 12 (between planes) and leaves at frame 40 (a plane,
    dragged there); another leaves at frame 43 (between planes)."""
    base = two_rows(51, fps=10)
    P = base.positions.copy()
    P[:12, 3] = np.nan
    P[41:, 3] = np.nan
    P[44:, 4] = np.nan
    m = Motion(P, list(base.ids), 10.0)
    g, ed, target = _dragged(m, plane=4, by=(0.3, 0.5), agent=3, pin=(0, 0))
    for tw in (True, False):
        r = postprocess(g, ed.positions, held=list(ed.fixed), threshold=0.2, timewarp=tw)
        out = r.motion
        f3 = np.nonzero(out.present[:, 3])[0]
        f4 = np.nonzero(out.present[:, 4])[0]
        assert abs(_at(out, f3[-1], 3) - target) < 1e-9          # its dragged end is written
        # the end pieces end at the first / last source frame, moved with the end vertex
        v_first, v_last = g.vid[2, 3], g.vid[4, 4]
        want_first = complex(*m.positions[12, 3]) + ed.positions[v_first] - g.pos[v_first]
        want_last = complex(*m.positions[43, 4]) + ed.positions[v_last] - g.pos[v_last]
        assert abs(_at(out, f3[0], 3) - want_first) < 1e-9
        assert abs(_at(out, f4[-1], 4) - want_last) < 1e-9
        if not tw:                                                 # same frames as the source
            assert (f3[0], f3[-1], f4[-1]) == (12, 40, 43)


@pytest.mark.parametrize("post", ['op = "postprocess"\nthreshold = 0.3',
                                  'op = "timewarp"',
                                  'op = "postprocess"\nsample_every = 7',    # frame 50 not a plane
                                  'op = "timewarp"\nsample_every = 7'])
def test_the_scene_route_keeps_the_dragged_end(folder, post):
    """[[post]] after a drag at the last plane, through `stviz apply`."""
    body = ('[[constraints]]\nop = "pin"\nagent = 0\nsample = 0\n'
            '[[constraints]]\nop = "drag"\nagent = 0\nsample = 5\nat = [6.5, 0.9]\n'
            f'[[post]]\n{post}\n')
    scene = _scene(folder, "s.toml", body, 0.3)
    out = folder / "out.csv"
    rc, _, err = _cli("apply", scene, "-o", out)
    assert rc == 0, err
    m = read_motion(out, fps=10)
    assert abs(_at(m, m.n_frames - 1, 0) - (6.5 + 0.9j)) < 1e-9
    assert abs(_at(m, 0, 0) - (0 + 0.6j)) < 1e-9


def test_a_time_warp_on_a_one_frame_clip():
    m = two_rows(1, fps=10)
    g = MotionGraph(m, sample_every=10)
    r = postprocess(g, g.pos + 0.25, threshold=0.3)
    assert r.motion.n_frames == 1
    np.testing.assert_allclose(r.motion.positions[0], m.positions[0] + [0.25, 0], atol=1e-12)


def test_frame_grid_far_below_the_planes_rate_keeps_both_ends():
    t = np.array([0.0, 0.1, 0.2, 0.31])
    q = frame_grid(t, 4.0)                    # planes closer than one output frame
    assert q[0] == 0.0 and q[-1] * 4.0 == round(q[-1] * 4.0)
    assert (np.diff(q) > 0).all()


# -- non-finite output and bounded resampling ----------------------------------------------
def test_non_finite_positions_are_refused_naming_individual_and_frame():
    from solver.motion import runs_of
    m0 = two_rows(11, fps=10)
    P = m0.positions.copy()

    def computed():
        # a computed result that skipped the Motion's own checks (a Motion keeps
        # its own runs, no view of the caller's array, so it is built that way)
        m = object.__new__(type(m0))
        m._set(m0.ids, m0.fps, m0.frame0, m0.source, m0.meta, m0.clip, *runs_of(P), len(P),
               check=False)
        return m
    P[7, 2, 0] = np.inf
    with pytest.raises(StvizError, match=r"x gives individual 2 at frame 7 .*not finite"):
        check_finite(computed(), "x")
    P[7, 2, 0] = 3e8                           # finite, beyond every coordinate a reader takes
    with pytest.raises(StvizError, match="individual 2 at frame 7"):
        check_finite(computed(), "x")
    P[7, 2, 0] = np.nan                        # half a position
    with pytest.raises(StvizError, match="individual 2 at frame 7"):
        check_finite(computed(), "x")
    P[7, 2] = np.nan                           # absent: fine
    m = computed()
    assert check_finite(m, "x") is m


def test_export_time_scale_1e308_writes_nothing(folder):
    scene = _scene(folder, "s.toml", "", 0.5)
    for out in (folder / "o.vtm", folder / "o.csv"):
        rc, _, err = _cli("export", scene, "--time-scale", "1e308", "-o", out)
        assert rc == 2 and "--time-scale" in err and not out.exists(), err


@pytest.mark.parametrize("fps", [1e6, 2e5])
def test_resampling_is_bounded_before_it_allocates(fps):
    m = two_rows(51, fps=10)
    g = MotionGraph(m, sample_every=10)
    tracemalloc.start()
    try:
        with pytest.raises(StvizError, match=r"MAX_FRAMES|MAX_POSITIONS") as e:
            resample(g, g.pos, fps=fps)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert f"{fps:g} fps" in str(e.value)
    assert peak < 20e6                          # the million-frame array was never made
    assert 5 * fps + 1 > MAX_FRAMES


def test_a_later_time_warp_may_not_undo_what_a_collision_pass_achieved(folder):
    """collisions, then timewarp: the time warp's written frames are judged at the
    threshold the collisions entry kept."""
    from solver.scene.replay import run_scene
    from solver.scene.document import load_scene
    body = '[[post]]\nop = "collisions"\n[[post]]\nop = "timewarp"\n'
    r = run_scene(load_scene(_scene(folder, "s.toml", body, 0.5)))
    assert unresolved(r.post) == []
    import dataclasses
    m = r.post[1]["result"].motion
    P = m.positions.copy()                                           # a Motion is read-only
    P[20:23, 1] = P[20:23, 0] + [0.1, 0.0]                           # two of them 0.1 m apart
    r.post[1]["result"] = dataclasses.replace(r.post[1]["result"], motion=m.with_(positions=P))
    (p,) = unresolved(r.post)
    assert (p["index"], p["op"], p["reason"], p["pairs"]) == (1, "timewarp", "retimed", 1)
    assert p["frames"] == [20, 21, 22] and abs(p["closest"] - 0.1) < 1e-9
