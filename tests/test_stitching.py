"""solver.stitching (paper §5): the rigid fit and the matching recover a known
alignment, Eq. 11's blend weights have their end conditions, and stitch_motions
joins two motions into Fa + Fb - 1 frames, continuous at the joint, with the
far ends kept and a split motion restitched exactly."""
import numpy as np
import pytest

from solver.dev.synth import marching_group, two_rows
from solver.errors import StvizError
from solver.motion import Motion, as_complex
from solver.stitching import (blend_weight, fit_rigid, heading_rotation, match_and_align,
                              stitch_motions, velocity_weight, _stitched_ids)


def cloud(n=7, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal(n) * 3 + 1j * rng.standard_normal(n)


def test_fit_rigid_recovers_a_rotation_and_translation():
    q = cloud()
    r0, t0 = np.exp(0.8j), 5 - 2j
    r, t = fit_rigid(r0 * q + t0, q)
    assert abs(r - r0) < 1e-12 and abs(t - t0) < 1e-10
    r, t = fit_rigid(r0 * q + t0, q, rotate=False)
    assert r == 1 and np.isclose(t, np.mean(r0 * q + t0) - np.mean(q))
    assert fit_rigid(np.array([3j]), np.array([1 + 0j])) == (1, 3j - 1)     # one point: no direction


def test_match_and_align_undoes_a_shuffle_and_a_rigid_motion():
    p = cloud(9, seed=1)
    shuffle = np.random.default_rng(2).permutation(9)
    r0, t0 = np.exp(-2.0j), 10 + 10j
    q = ((p - t0) / r0)[shuffle]                       # r0 q + t0 = p[shuffle]
    perm, r, t = match_and_align(p, q, rotations=(np.exp(-2.0j), 1.0))
    assert np.allclose(r * q[perm] + t, p, atol=1e-9)
    assert np.array_equal(shuffle[perm], np.arange(9))
    perm, r, t = match_and_align(p, q, match=False, align="none")
    assert np.array_equal(perm, np.arange(9)) and r == 1 and t == 0
    perm, r, t = match_and_align(p, p + 2, align="translate")
    assert r == 1 and np.isclose(t, -2) and np.array_equal(perm, np.arange(9))
    with pytest.raises(StvizError, match="align must be"):
        match_and_align(p, q, align="affine")


def test_heading_rotation_only_for_coherent_groups():
    va = np.full(4, 1.0 + 0j)
    vb = np.full(3, 1j)
    assert np.isclose(heading_rotation(va, vb), -1j)           # turns b's +y onto a's +x
    crossing = np.array([1, -1, 1, -1], complex)
    assert heading_rotation(crossing, vb) == 1
    assert heading_rotation(va, np.zeros(0)) == 1


def test_blend_weights_have_eq11_end_conditions():
    L = 20.0
    x = np.linspace(0, L, 2001)
    f, h = blend_weight(x, L), velocity_weight(x, L)
    assert f[0] == 1 and abs(f[-1]) < 1e-15 and np.all(np.diff(f) <= 1e-15)
    df = np.gradient(f, x)
    assert abs(df[0]) < 1e-3 and abs(df[-1]) < 1e-3
    assert np.isclose(blend_weight(L / 2, L), 0.5)
    assert blend_weight(2 * L, L) == 0 and blend_weight(-1, L) == 1
    dh = np.gradient(h, x)
    assert h[0] == 0 and abs(dh[0] - 1) < 1e-2 and abs(h[-1]) < 1e-12 and abs(dh[-1]) < 1e-2
    assert blend_weight(np.array([0, 1]), 0).tolist() == [1, 0]
    assert not velocity_weight(np.array([0.0, 1]), 0).any()


def continuation(m, shift=0j, rot=1.0):
    """m's next stretch: the same group continuing from m's last frame, moved."""
    z = as_complex(m.positions)
    z = z - z[0] + z[-1]
    z = rot * z + shift
    return Motion(np.stack([z.real, z.imag], 2), list(m.ids), m.fps)


def test_stitched_motion_has_fa_plus_fb_minus_one_frames_and_keeps_the_far_ends():
    a = two_rows(61)
    b = continuation(two_rows(46), shift=0.4 + 0.3j)
    s = stitch_motions(a, b)
    assert s.motion.n_frames == 61 + 46 - 1 and s.joint_frame == 60
    assert s.motion.ids == a.ids and sorted(s.matching) == [(i, i) for i in range(5)]
    assert np.allclose(s.motion.positions[0], a.positions[0], atol=1e-9)
    aligned = s.rotation * as_complex(b.positions[-1]) + s.translation
    assert np.allclose(as_complex(s.motion.positions[-1]), aligned, atol=1e-9)
    assert s.boundary_rms < 1e-9                      # a pure translation: aligned exactly
    step = np.abs(np.diff(as_complex(s.motion.positions), axis=0))
    assert step.max() < 1.3 / 30 * 1.5                # no jump at the joint (walking 1.3 m/s)


def test_a_split_motion_restitched_at_the_intermediate_joint_is_unchanged():
    m = marching_group(6, 91, fps=30, path="arc", jitter=0.05, seed=1)
    s = stitch_motions(m.window(0, 46), m.window(45, 91), joint="intermediate", match=False,
                       align="none")
    assert s.motion.n_frames == 91
    assert np.abs(s.motion.positions - m.positions).max() < 1e-6


def test_individuals_not_at_the_boundary_are_carried_unjoined_with_prefixed_ids():
    a = two_rows(31)
    P = a.positions.copy()
    P[20:, 4] = np.nan                                # individual 4 leaves before the end
    a = a.with_(positions=P)
    b0 = continuation(two_rows(31))
    with pytest.raises(StvizError, match=r"4 individuals at its last frame 30.*5 at its first frame 0"):
        stitch_motions(a, b0)
    keep = b0.select([0, 1, 2, 3])
    Q = np.concatenate([keep.positions, keep.positions[:, :1] + [0, 3]], axis=1)
    Q[:5, 4] = np.nan                                 # one arrives after b's start
    b = keep.with_(positions=Q, ids=[0, 1, 2, 3, 4])
    s = stitch_motions(a, b)
    assert s.motion.n_individuals == 6 and s.motion.ids[-1] == "b:4"
    assert np.isnan(s.motion.positions[35, 4]).all()        # 4 left, stays gone
    assert _stitched_ids([1, "2"], [2, 3], "x") == [1, "2", "x:2", 3]
    assert _stitched_ids(["x:2"], [2, "x:2"], "x") == ["x:2", 2, "x:x:2"]


@pytest.mark.parametrize("kw, msg", [
    (dict(joint="cubic"), "joint must be"),
    (dict(blend_frames=0), "blend_frames"),
    (dict(sample_every=0), "sample_every"),
    (dict(align="scale"), "align must be"),
])
def test_bad_parameters_are_named(kw, msg):
    a = two_rows(31)
    with pytest.raises(StvizError, match=msg):
        stitch_motions(a, continuation(a), **kw)


def test_fps_and_length_mismatches_are_named():
    a = two_rows(31)
    with pytest.raises(StvizError, match="30 fps to second motion at 25 fps"):
        stitch_motions(a, two_rows(31, fps=25))
    with pytest.raises(StvizError, match="second motion: stitching needs at least 2 frames"):
        stitch_motions(a, a.window(0, 1))
