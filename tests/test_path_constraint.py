"""[[constraints]] op = "path" (issue 20, guide curves): a group's centroid, or
the selected individuals', follows a curve from frame A to frame B through the
§4 solve; keep = "speed" re-times by the §6.2 time warp, keep = "frames" keeps
the frame count; one live constraint in the session (undo, handles, saving with
comments), replayed bit for bit; hostile entries give one line naming the key."""
import numpy as np
import pytest

from solver.dev.synth import marching_group
from solver.errors import StvizError
from solver.io import write_csv
from solver.scene.document import load_scene
from solver.scene.path import Curve
from solver.scene.replay import run_scene
from stviz.session import Session

POINTS = [[2.6, 0.0], [5.0, 0.0], [8.0, 1.5], [11.0, 1.5], [14.0, 0.0], [16.0, 0.0]]   # a detour

SCENE = """
# a path scene: its comments survive saving
[scene]
name = "path"
sample_every = 10
threshold = 0.5

[[clips]]
name = "crowd"
source = "g.csv"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
frame = 0

# the detour
[[constraints]]
op = "path"
{who}
frames = [20, 100]
points = {points}
curve = "{curve}"
keep = "{keep}"

[[post]]
op = "{post}"
"""


def write_scene(d, keep="frames", post="collisions", who='group = "crowd"', curve="spline",
                points=POINTS, name="s.toml"):
    if not (d / "g.csv").exists():
        write_csv(marching_group(6, 121, fps=10, spacing=1.0, columns=3, path="line"), d / "g.csv")
    p = d / name
    p.write_text(SCENE.format(keep=keep, post=post, who=who, curve=curve, points=points))
    return p


def centroids(motion, frames, ids=None):
    cols = [motion.index_of(a) for a in (ids if ids is not None else motion.ids)]
    c = np.nanmean(motion.positions[np.asarray(frames) - motion.frame0][:, cols], axis=1)
    return c[:, 0] + 1j * c[:, 1]


def test_the_group_follows_the_path_at_every_plane_after_the_edit_and_the_collisions(tmp_path):
    res = run_scene(load_scene(write_scene(tmp_path)))
    curve = Curve(POINTS, "spline")
    planes = np.arange(20, 101, 10)
    assert curve.distance(centroids(res.stage.motion(), planes)).max() < 1e-9     # the §4 solve
    assert curve.distance(centroids(res.motion, planes)).max() < 0.1              # after [[post]]
    # the whole curve is walked: the centroid starts at its start and ends at its end
    c = centroids(res.motion, [20, 100])
    assert abs(c[0] - complex(*POINTS[0])) < 0.1 and abs(c[1] - complex(*POINTS[-1])) < 0.1
    assert res.motion.n_frames == res.composed.motion().n_frames                  # keep = "frames"


def test_the_formation_is_carried_by_the_solve_along_a_side_step(tmp_path):
    pts = [[2.6, 0.0], [13.0, 3.0]]          # about the source's length: no speed change
    res = run_scene(load_scene(write_scene(tmp_path, points=pts, curve="polyline")))
    planes = np.arange(0, 121, 10)
    P = res.stage.motion().positions[planes]
    Q = res.composed.motion().positions[planes]
    dp = np.linalg.norm(P[:, :, None] - P[:, None], axis=-1)
    dq = np.linalg.norm(Q[:, :, None] - Q[:, None], axis=-1)
    near = (dq > 0) & (dq < 1.1)                               # formation neighbours
    assert np.abs(dp[near] / dq[near] - 1).max() < 0.15
    # ... and not individual by individual: each one is off the curve by its place in it
    z = res.stage.motion().positions[50]
    off = Curve(pts).distance(z[:, 0] + 1j * z[:, 1])
    assert off.max() > 0.8


def test_one_individual_follows_the_path_itself(tmp_path):
    pts = [[3.0, -1.0], [8.0, -3.0], [14.0, -1.0]]
    res = run_scene(load_scene(write_scene(tmp_path, who="agent = 4", curve="polyline", points=pts)))
    m = res.motion
    z = m.positions[np.arange(20, 101, 10), m.index_of(4)]
    assert Curve(pts).distance(z[:, 0] + 1j * z[:, 1]).max() < 0.1
    assert abs(complex(*z[-1]) - complex(*pts[-1])) < 0.1


def mean_speed(P, t):
    """(N,) path length over duration of positions P (K, N, 2) at times t (K,)."""
    return np.hypot(*np.diff(P, axis=0).transpose(2, 0, 1)).sum(axis=0) / (t[-1] - t[0])


def test_keep_speed_keeps_each_followers_mean_speed_and_the_duration_changes(tmp_path):
    res = run_scene(load_scene(write_scene(tmp_path, keep="speed", post="postprocess")))
    rec = res.post[-1]
    g, pr = rec["graph"], rec["result"]
    src = res.composed.motion()
    s = np.arange(2, 11)                                      # the planes of frames 20..100
    new = mean_speed(g.to_array(pr.positions)[s], pr.times[s])
    old = mean_speed(src.positions[g.sample_frames[s]], g.times[s])
    assert np.abs(new / old - 1).max() < 0.05, new / old
    # the edit alone (frames kept) walks the longer curve faster: 20 % and more
    frames = mean_speed(res.stage.motion().positions[g.sample_frames[s]], g.times[s])
    assert (frames / old).min() > 1.2
    # the duration changed by about the curve's length over the source's
    ratio = (pr.times[10] - pr.times[2]) / (g.times[10] - g.times[2])
    assert ratio == pytest.approx(Curve(POINTS, "spline").length / np.abs(np.diff(
        centroids(src, g.sample_frames[s]))).sum(), rel=0.1)
    assert res.motion.n_frames > src.n_frames + 20
    # over the whole clip too, in the written frames
    whole = mean_speed(res.motion.positions, np.array([0, res.motion.n_frames - 1]) / 10)
    assert np.abs(whole / mean_speed(src.positions, np.array([0, 120]) / 10) - 1).max() < 0.05
    # and the path is still followed at the re-timed planes
    z = g.to_array(pr.positions)[s].mean(axis=1)
    assert Curve(POINTS, "spline").distance(z[:, 0] + 1j * z[:, 1]).max() < 0.1


def test_a_path_replays_bit_for_bit(tmp_path):
    for keep, post in (("frames", "collisions"), ("speed", "postprocess")):
        p = write_scene(tmp_path, keep=keep, post=post)
        a, b = run_scene(load_scene(p)), run_scene(load_scene(p))
        assert np.array_equal(a.motion.positions, b.motion.positions, equal_nan=True)
        ses = Session.open(p)
        ses.run_postprocess()
        assert np.array_equal(ses.motion().positions, a.motion.positions, equal_nan=True)


def test_the_session_holds_one_live_path_undoable_movable_and_saved_with_comments(tmp_path):
    p = write_scene(tmp_path)
    text = p.read_text()
    no_path = text[:text.index("# the detour")] + text[text.index("[[post]]"):]
    p.write_text(no_path)
    ses = Session.open(p)
    before = ses.positions.copy()
    op = {"op": "path", "group": "crowd", "frames": [20, 100], "points": POINTS, "curve": "spline"}
    ses.add_constraint(op)
    paths = [c for c in ses.layer.values() if c.kind == "path"]
    assert len(paths) == 1 and len(ses.layer) == 7               # 6 pins and one path
    moved = ses.positions.copy()
    assert np.abs(moved - before).max() > 1.0
    # a handle moved: the same constraint, its point changed, re-solved
    pts2 = [list(q) for q in POINTS]
    pts2[2] = [9.0, 4.0]
    ses.add_constraint({**op, "points": pts2})
    assert [c.value[1][2] for c in ses.layer.values() if c.kind == "path"] == [(9.0, 4.0)]
    g = ses.graph
    planes = np.arange(2, 11)
    cen = g.to_array(ses.positions)[planes].mean(axis=1)
    assert Curve(pts2, "spline").distance(cen[:, 0] + 1j * cen[:, 1]).max() < 1e-9
    ses.undo()
    assert np.array_equal(ses.positions, moved)
    ses.undo()
    assert np.array_equal(ses.positions, before) and not any(c.kind == "path" for c in ses.layer.values())
    ses.redo(), ses.redo()
    out = ses.save(tmp_path / "saved.toml")
    saved = out.read_text()
    assert "# a path scene: its comments survive saving" in saved and 'op = "path"' in saved
    again = run_scene(load_scene(out))
    assert np.array_equal(again.stage.motion().positions, ses.stage.motion().positions, equal_nan=True)
    (e,) = [c for c in load_scene(out).constraints if c["op"] == "path"]
    assert e["group"] == "crowd" and e["points"][2] == [9.0, 4.0] and e["frames"] == [20, 100]


def test_an_unchanged_path_entry_is_saved_as_written(tmp_path):
    p = write_scene(tmp_path)
    ses = Session.open(p)
    ses.set_constraints([("drag", ses.graph.vertex(0, 12), (20.0, 1.0))])
    saved = ses.save(tmp_path / "out.toml").read_text()
    assert "# the detour" in saved and saved.count('op = "path"') == 1


HOSTILE = [
    ("points = [[1, 2]]", "points: a path needs at least 2 points"),
    ("points = [[1, 2], [1, 2]]", "points: the path has no length"),
    ("points = [[1, 2], [3]]", "points[1] must be a pair"),
    ("frames = [20, 900]", "frames: frame 900 is outside"),
    ("frames = [-50, 100]", "frames: frame -50 is outside"),
    ("frames = [100, 20]", "frames: A must come before B"),
    ("frames = [21, 29]", "frames: frames 21..29 hold 0 graph plane"),
    ("frames = 20", "frames must be [A, B]"),
    ('agent = 99', "agent: no individual 99"),
    ('agent = [1, 99]', "agent: no individual 99"),
    ('group = "nobody"', "group: no group 'nobody'"),
    ('agent = 1\ngroup = "crowd"', "give 'agent' (individuals) or 'group'"),
    ('keep = "other"', "keep must be one of frames, speed"),
    ('curve = "bezier"', "curve must be one of polyline, spline"),
    ('keep = "speed"', "keep: keep = \"speed\" re-times"),
    ("colour = 3", "colour"),
    ("points = [[nan, 0], [3, 4]]", "points[0] must be finite"),
    ("points = [[1e300, 0], [3, 4]]", "points[0] must lie within"),
    ("frames = [20.5, 100]", "frames must be an integer"),
    ('agent = 1\nclip = "zz"', "clip: no clip 'zz'"),
    ("agent = []", "agent must not be empty"),
    ('agent = [1, 1]', "names an individual twice"),
]


@pytest.mark.parametrize("line, words", HOSTILE)
def test_hostile_path_entries_give_one_line_naming_the_key(tmp_path, capsys, line, words):
    from stviz.cli import main
    key = line.split(" =")[0]
    base = {"points": f"points = {POINTS}", "frames": "frames = [20, 100]",
            "group": 'group = "crowd"', "keep": 'keep = "frames"', "curve": 'curve = "spline"'}
    if key == "agent":
        base.pop("group")
    body = "\n".join(v for k, v in base.items() if k != key) + "\n" + line
    write_scene(tmp_path)
    p = tmp_path / "h.toml"
    p.write_text(SCENE.split("# the detour")[0] + '[[constraints]]\nop = "path"\n' + body
                 + '\n\n[[post]]\nop = "collisions"\n')
    rc = main(["apply", str(p), "-o", str(tmp_path / "out.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert words in err and "constraints[1] (path)" in err, err
    assert not (tmp_path / "out.csv").exists()


def test_a_follower_absent_inside_the_span_is_named(tmp_path):
    m = marching_group(4, 121, fps=10, path="line")
    P = m.positions.copy()
    P[60:, 2] = np.nan                                       # individual 2 leaves at frame 60
    from solver.motion import Motion
    write_csv(Motion(P, m.ids, m.fps), tmp_path / "g.csv")
    p = write_scene(tmp_path, who="agent = [0, 1, 2]")
    with pytest.raises(StvizError, match=r"individual 2 is not present at frame 60"):
        run_scene(load_scene(p))
    ses = Session.open(write_scene(tmp_path, who="agent = [0, 1]", name="ok.toml"))
    with pytest.raises(StvizError, match="not present at frame 60"):
        ses.add_constraint({"op": "path", "agent": [0, 2], "frames": [20, 100], "points": POINTS})
    assert sum(c.kind == "path" for c in ses.layer.values()) == 1       # nothing changed


def test_the_review_tells_the_path_and_a_split_in_time_carries_it(tmp_path):
    from stviz.review.describe import constraint_phrases
    p = write_scene(tmp_path, keep="speed", post="postprocess")
    s = load_scene(p)
    (phrase,) = [x for x in constraint_phrases(s, run_scene(s).stage) if "along" in x]
    assert "group 'crowd'" in phrase and "2 s to 10 s" in phrase and "speed" in phrase
    ses = Session.open(write_scene(tmp_path, name="f.toml"))
    note = ses.apply_compose([{"op": "duplicate", "clip": "crowd", "name": "copy"}])
    assert sum(c.kind == "path" for c in ses.layer.values()) == 1, note


def test_a_path_against_the_pins_of_its_first_plane_is_named_with_the_gap(tmp_path, capsys):
    from stviz.cli import main
    p = write_scene(tmp_path)
    p.write_text(p.read_text().replace("frames = [20, 100]", "frames = [0, 100]"))
    rc = main(["apply", str(p), "-o", str(tmp_path / "out.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "pin of individual 0 at plane 1" in err and "path of the centroid" in err and "off by 2.6 m" in err


def test_the_session_refuses_a_speed_path_without_a_time_warp_and_removes_one_undoably(tmp_path):
    ses = Session.open(write_scene(tmp_path))          # [[post]] collisions only
    op = {"op": "path", "agent": [1, 2], "frames": [30, 90], "points": POINTS, "keep": "speed"}
    with pytest.raises(StvizError, match='keep: keep = "speed" re-times'):
        ses.add_constraint(op)
    (key,) = [k for k, c in ses.layer.items() if c.kind == "path"]
    before = ses.positions.copy()
    ses.remove_constraint(key)
    assert key not in ses.layer and np.abs(ses.positions - before).max() > 0.5
    ses.undo()
    assert key in ses.layer and np.array_equal(ses.positions, before)
    with pytest.raises(StvizError, match="no constraint"):
        ses.remove_constraint(("path", ("9",), 0, 1))
