"""§3 shared timeline, split, merge, copy and §5 stitching, measured."""
import json

import numpy as np
import pytest

from solver import Motion, MotionGraph, StvizError, read_motion
from solver.clip import Clip
from solver.compose import (Timeline, apply_op, merge, split_group, split_time,
                            stitch)
from solver.dev.synth import marching_group
from solver.scene.replay import compose as replay

from conftest import data_file


def z_of(P):
    return P[..., 0] + 1j * P[..., 1]


def step_speed(P, fps):
    """Largest per-frame speed (m/s) of (F, N, 2) positions."""
    return float(np.nanmax(np.linalg.norm(np.diff(P, axis=0), axis=-1)) * fps)


@pytest.fixture(scope="module")
def walk():
    # an S-shaped march: the formation turns +-43 degrees over 8 s
    return marching_group(12, 241, fps=30, path="s", jitter=0.05, seed=3)


@pytest.fixture(scope="module")
def zara():
    m = read_motion(data_file("crowds_zara01.txt"))          # 2.5 fps
    return m


# -- stitching back what split_time cut ----------------------------------------------
@pytest.mark.parametrize("frame", [37, 120, 200])
def test_split_then_stitch_reproduces_the_original(walk, frame):
    a, b = split_time(Clip(walk, "walk"), frame)
    assert (a.stop - 1, b.start) == (frame, frame)            # the frame belongs to both
    st = stitch(a, b)
    P = st.clip.motion.positions
    assert P.shape == walk.positions.shape and st.clip.motion.ids == walk.ids
    assert st.matching == [(i, i) for i in walk.ids]
    assert st.boundary_rms < 1e-12
    # the paper's joint (temporal features interpolated across the joint plane)
    # only differs where the path bends between planes 1 s apart: measured
    # 0.123 m (frame 37), 0.057 m (120), 0.088 m (200) on this S path
    dev = np.abs(P - walk.positions).max()
    assert dev < 0.15
    # W~'s own feature at the joint reproduces the original exactly
    exact = stitch(a, b, joint="intermediate").clip.motion.positions
    assert np.abs(exact - walk.positions).max() < 1e-9


@pytest.mark.parametrize("frame", [520, 530, 531])
def test_split_then_stitch_reproduces_real_crowd(zara, frame):
    w = zara.window(515, 545).present_throughout()            # 8 people in two crossing groups
    assert w.n_agents == 8
    a, b = split_time(Clip(w, "zara", start=515), frame)
    st = stitch(a, b)
    assert st.clip.start == 515
    dev = np.linalg.norm(st.clip.motion.positions - w.positions, axis=-1).max()
    assert dev < 0.03                                         # measured 0.018, 0.007, 0.019 m


def test_matching_recovers_permutation_and_alignment(walk):
    a, b = split_time(Clip(walk, "walk"), 120)
    rng = np.random.default_rng(1)
    perm = rng.permutation(walk.n_agents)
    bm = b.motion
    shuffled = Motion(bm.positions[:, perm], [f"p{k}" for k in range(len(perm))], bm.fps)
    want = [(int(perm[k]), f"p{k}") for k in np.argsort(perm)]
    for angle in (0.8, -2.0, 3.1):                            # placed far away, turned
        b2 = Clip(shuffled, "b", start=500).moved(by=(40.0, -25.0), rotate=angle)
        st = stitch(a, b2)
        assert st.matching == want
        # the alignment undoes the move: aligned b sits where the cut-off half was
        back = st.aligned_b.placed().positions
        assert np.abs(back - bm.positions[:, perm]).max() < 1e-9
        assert np.abs(st.clip.motion.positions - walk.positions).max() < 0.06   # as unpermuted


# -- stitching two different clips ------------------------------------------------------
def _signed_area(z, tri):
    p = z[:, tri]
    return (np.conj(p[..., 1] - p[..., 0]) * (p[..., 2] - p[..., 0])).imag / 2


def _flips_near_joint(st, a, planes=2, quality=0.05):
    """Triangles of the stitched graph's planes near the joint, checked on every frame
    within half a sample of each plane, against the original of that frame (a up to
    the joint, aligned b from it): (flipped, checked).  Only well-shaped triangles in
    the original (area >= quality * longest edge^2) are checked: near-collinear hull
    slivers of Delaunay change sign with any centimetre."""
    d = st.details
    g, tb, s = d.graph, d.joint_frame, d.graph.sample_every
    z = z_of(st.clip.motion.positions)
    F, N = z.shape
    orig_a = np.full((F, N), np.nan + 0j)
    orig_a[:tb + 1, :a.motion.n_agents] = z_of(a.motion.positions)
    orig_b = np.full((F, N), np.nan + 0j)
    bz = a.to_local(z_of(st.aligned_b.placed().positions))
    bcol = {ai: st.aligned_b.motion.ids.index(bi) for ai, bi in d.matching}
    for n, i in enumerate(st.clip.motion.ids):
        if i in bcol:
            orig_b[tb:, n] = bz[:, bcol[i]]
    r0 = tb - d.joint_sample * s
    bad = checked = 0
    for k in range(max(0, d.joint_sample - planes), min(g.T, d.joint_sample + planes + 1)):
        tri = g.vagent[g.triangles[g.vsample[g.triangles[:, 0]] == k]]
        rows = np.arange(max(0, r0 + k * s - s // 2), min(F, r0 + k * s + s // 2 + 1))
        for ref in (orig_a, orig_b):
            rr = rows[~np.isnan(ref[rows][:, tri]).any(axis=(1, 2))]
            if len(rr) == 0:
                continue
            area = _signed_area(ref[rr], tri)
            p = ref[rr][:, tri]
            longest = np.abs(p - np.roll(p, 1, axis=-1)).max(axis=-1)
            good = np.abs(area) >= quality * longest ** 2
            bad += int(np.sum((np.sign(_signed_area(z[rr], tri)) != np.sign(area)) & good))
            checked += int(good.sum())
    return bad, checked


@pytest.fixture(scope="module")
def two_clips():
    a = Clip(marching_group(12, 181, fps=30, path="line", jitter=0.05, seed=1), "a")
    bm = marching_group(12, 181, fps=30, path="s", spacing=1.2, speed=1.5, jitter=0.08, seed=7)
    b = Clip(bm, "b", start=300).moved(by=(-5.0, 20.0), rotate=1.0)
    return a, b


def test_stitched_result_has_no_teleport_and_no_flip(two_clips):
    a, b = two_clips
    st = stitch(a, b)
    P = st.clip.motion.positions
    assert P.shape == (181 + 181 - 1, 12, 2)
    assert 0.1 < st.boundary_rms < 0.4                  # different spacing: measured 0.249 m
    fastest_in = max(step_speed(a.motion.positions, 30), step_speed(b.motion.positions, 30))
    assert step_speed(P, 30) < 1.05 * fastest_in        # measured factor 1.010
    # the clips' ends stay where they were
    assert np.abs(P[0] - a.motion.positions[0]).max() < 1e-12
    end_b = a.to_local(z_of(st.aligned_b.placed().positions[-1]))
    cols = [st.aligned_b.motion.ids.index(j) for _, j in st.matching]
    assert np.abs(z_of(P[-1]) - end_b[cols]).max() < 1e-9
    bad, checked = _flips_near_joint(st, a)
    assert checked > 1000 and bad == 0                  # measured 0 of 1872


def test_velocity_blend_smooths_the_joint(two_clips):
    a, b = two_clips
    acc = lambda P: np.linalg.norm(np.diff(P, 2, axis=0), axis=-1).max() * 30 ** 2
    acc_in = max(acc(a.motion.positions), acc(b.motion.positions))      # 3.7 m/s^2
    plain = stitch(a, b).clip.motion.positions
    smooth_st = stitch(a, b, velocity_blend=True)
    smooth = smooth_st.clip.motion.positions
    # Eq. 11 joins positions only: b is faster, so speed jumps at the joint frame
    assert acc(plain) > 4 * acc_in                      # measured 22.9 m/s^2
    assert acc(smooth) < 1.5 * acc_in                   # measured 4.6 m/s^2
    assert step_speed(smooth, 30) < 1.1 * max(step_speed(a.motion.positions, 30),
                                              step_speed(b.motion.positions, 30))  # 1.042
    assert _flips_near_joint(smooth_st, a)[0] == 0


def test_stitch_carries_unjoined_individuals(zara):
    # real data: people leave before a's end and arrive after b's start
    a = Clip(zara.window(300, 340), "early", start=300)
    mb = zara.window(660, 710)
    na = int(a.motion.present[-1].sum())
    first = [i for k, i in enumerate(mb.ids) if mb.present[0, k]]
    later = [i for k, i in enumerate(mb.ids) if not mb.present[0, k]]
    assert (na, len(first), len(later)) == (8, 9, 8)
    b = Clip(mb.select(first[:na] + later), "late", start=660)
    st = stitch(a, b)
    m = st.clip.motion
    joined = {j for _, j in st.matching}
    assert len(st.matching) == na
    assert m.n_agents == a.motion.n_agents + b.motion.n_agents - na
    assert m.n_frames == 40 + 50 - 1
    # an unjoined individual of a is untouched before it leaves ...
    gone = [k for k in range(a.motion.n_agents) if not a.motion.present[-1, k]]
    k = gone[0]
    np.testing.assert_array_equal(np.isnan(m.positions[:, k, 0])[:40], ~a.motion.present[:, k])
    # ... and each of b's newcomers keeps its id (or a prefixed one) and its presence
    new = [i for i in b.motion.ids if i not in joined]
    for i in new:
        col = m.ids.index(i if i not in a.motion.ids else f"late:{i}")
        assert np.array_equal(~np.isnan(m.positions[39:, col, 0]), b.motion.present[:, b.motion.index_of(i)])


# -- split a group, merge it back ---------------------------------------------------------
def _edges_by_id(g):
    ids = g.ids
    e = g.formation_edges
    return {(g.vsample[u], frozenset((ids[g.vagent[u]], ids[g.vagent[v]]))) for u, v in e}


def test_split_group_then_merge_restores_group_and_graph():
    m = marching_group(12, 121, fps=30, path="s", jitter=0.1, seed=4)
    clip = Clip(m, "g", start=7, translation=(3.0, -1.0), angle=0.4)
    chosen = [0, 3, 5, 6, 10]
    g1, g2 = split_group(clip, chosen)
    assert g1.motion.ids == chosen and set(g2.motion.ids) == set(m.ids) - set(chosen)
    # each subgroup is its own graph: formation edges only among its members
    for sub in (g1, g2):
        gs = MotionGraph(sub.motion)
        assert all(pair <= set(sub.motion.ids) for _, pair in _edges_by_id(gs))
    back = merge([g1, g2], "g")
    assert (back.start, back.translation, back.angle) == (clip.start, clip.translation, clip.angle)
    assert sorted(back.motion.ids) == sorted(m.ids)
    for i in m.ids:
        np.testing.assert_array_equal(back.motion.positions[:, back.motion.index_of(i)],
                                      m.positions[:, m.index_of(i)])
    # re-triangulating the union gives the original graph, cross-group edges included
    gm, g0 = MotionGraph(back.motion), MotionGraph(m)
    assert gm.n_components == 1
    assert _edges_by_id(gm) == _edges_by_id(g0)
    assert any(not (pair <= set(chosen) or pair.isdisjoint(chosen)) for _, pair in _edges_by_id(gm))


def test_split_group_then_merge_on_real_data(zara):
    w = zara.window(500, 560)                           # 25 people, some only a few frames
    clip = Clip(w, "z", start=500)
    inside = ~w.present[0] & ~w.present[-1]             # arrive after 500, leave before 559
    chosen = [i for i, k in zip(w.ids, inside) if k][:3]
    g1, g2 = split_group(clip, chosen)
    rows = np.nonzero(w.select(chosen).present.any(axis=1))[0]
    assert (g1.start, g1.stop) == (500 + rows[0], 500 + rows[-1] + 1)  # trimmed to its presence
    back = merge([g2, g1])
    assert (back.start, back.motion.n_frames) == (500, 60)
    for i in w.ids:
        np.testing.assert_array_equal(back.motion.positions[:, back.motion.index_of(i)],
                                      w.positions[:, w.index_of(i)])
    g = MotionGraph(back.motion)
    assert g.V == int(w.present[MotionGraph(w).sample_frames].sum())
    assert len(g.triangles) == len(MotionGraph(w).triangles)


# -- copy and move -----------------------------------------------------------------------
def test_duplicate_and_transform_is_rigid_image(walk):
    src = Clip(walk, "walk", start=5, translation=(1.0, 2.0), angle=0.3)
    before = src.placed().positions.copy()
    about, by, turn = (4.0, -3.0), (10.0, 7.5), 1.1
    copy = src.duplicate("walk2").moved(by=by, rotate=turn, about=about, shift=30)
    zs, zc = z_of(src.placed().positions), z_of(copy.placed().positions)
    want = np.exp(1j * turn) * (zs - complex(*about)) + complex(*about) + complex(*by)
    assert np.abs(zc - want).max() < 1e-12
    d = lambda z: np.abs(z[:, :, None] - z[:, None, :])
    assert np.abs(d(zc) - d(zs)).max() < 1e-12
    assert copy.start == 35 and copy.motion.positions is not src.motion.positions
    np.testing.assert_array_equal(src.placed().positions, before)   # the source is untouched
    tl = Timeline([src, copy])
    m = tl.motion()
    assert m.frame0 == 5 and m.n_frames == 30 + walk.n_frames
    assert m.ids[:2] == ["walk:0", "walk:1"] and m.ids[12] == "walk2:0"
    np.testing.assert_array_equal(m.positions[30:, 12:], copy.placed().positions)
    assert np.isnan(m.positions[:30, 12:]).all() and np.isnan(m.positions[-30:, :12]).all()


# -- the edit list ---------------------------------------------------------------------------
def test_ops_replay_the_direct_calls():
    m = marching_group(9, 91, fps=30, path="line", jitter=0.05, seed=2)
    tl0 = Timeline([Clip(m, "m")])
    ops = [
        {"op": "duplicate", "clip": "m", "name": "m2"},
        {"op": "move", "clip": "m2", "by": [0.0, 6.0], "rotate": 0.2, "shift": 10},
        {"op": "split_time", "clip": "m", "frame": 45},
        {"op": "split_group", "clip": "m2", "agents": [0, 1, 2], "names": ["front", "rest"]},
        {"op": "merge", "clips": ["front", "rest"], "name": "m2"},
        {"op": "place", "clip": "m.2", "angle": 0.5, "translation": [2.0, 2.0]},
        {"op": "stitch", "clips": ["m.1", "m.2"], "name": "m", "alpha": 1.0},
    ]
    ops = json.loads(json.dumps(ops))                   # plain data
    tl = replay(tl0, ops)
    assert tl.names == ["m", "m2"] and tl0.names == ["m"]
    c = Clip(m, "m")
    a, b = split_time(c, 45)
    b = b.replace(angle=0.5, translation=2 + 2j)
    direct = stitch(a, b, "m").clip
    np.testing.assert_array_equal(tl["m"].motion.positions, direct.motion.positions)
    assert np.abs(tl["m"].motion.positions - m.positions).max() < 0.02
    m2 = c.duplicate("m2").moved(by=(0.0, 6.0), rotate=0.2, shift=10)
    p = tl["m2"].placed()
    for i in m.ids:
        np.testing.assert_allclose(p.positions[:, p.index_of(i)], m2.placed().positions[:, i], atol=1e-12)
    assert tl["m2"].start == 10


# -- bad input ---------------------------------------------------------------------------------
def test_bad_inputs_are_named(walk):
    a = Clip(walk, "walk")
    small = Clip(marching_group(9, 60, fps=30), "small")
    with pytest.raises(StvizError, match=r"clip 'walk' \(12 individuals.*clip 'small' \(9 "):
        stitch(a, small)
    with pytest.raises(StvizError, match="'slow' at 10 fps"):
        stitch(a, Clip(marching_group(12, 60, fps=10), "slow"))
    for f in (0, 240, 500, 12.5):
        with pytest.raises(StvizError, match="clip 'walk'.*split frame"):
            split_time(a, f)
    with pytest.raises(StvizError, match="clip 'walk': no individual with id 'ghost'"):
        split_group(a, [0, "ghost"])
    with pytest.raises(StvizError, match="at least one other"):
        split_group(a, walk.ids)
    tl = Timeline([a])
    with pytest.raises(StvizError, match="no clip named 'nope'"):
        apply_op(tl, {"op": "split_time", "clip": "nope", "frame": 5})
    with pytest.raises(StvizError, match="unknown operation 'explode'"):
        apply_op(tl, {"op": "explode"})
    with pytest.raises(StvizError, match="'split_time' needs 'frame'"):
        apply_op(tl, {"op": "split_time", "clip": "walk"})
    with pytest.raises(StvizError, match="'move' has no option 'rotat'"):
        apply_op(tl, {"op": "move", "clip": "walk", "rotat": 1.0})
    with pytest.raises(StvizError, match="no option 'alpah'"):
        apply_op(tl.add(a.duplicate("w2")), {"op": "stitch", "clips": ["walk", "w2"], "alpah": 1})
    with pytest.raises(StvizError, match="unique.*'walk'"):
        Timeline([a, a])
    with pytest.raises(StvizError, match="translation must be a pair"):
        a.replace(translation="left")
