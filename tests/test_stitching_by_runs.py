"""Issue 17 item 4: §5's stitching works run by run -- the intermediate motion
W~ (Eq. 11), the blended temporal features and the result are the dense
formulas' numbers (exactly) on motions where people come and go, stand still
and leave gaps, and its memory follows the samples, not frames x individuals."""
import tracemalloc

import numpy as np
import pytest

from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group, two_rows
from solver.motion import Motion, as_complex
from solver.stitching import blend_weight, stitch_motions, velocity_weight


def dense_reference(ma, mb, s, velocity_blend=False, blend_frames=None):
    """W~ (Eq. 11) on the dense (F, N) tables and the result W~ + the graph's
    displacement (graph.displacement, its dense table), from the stitch's own
    matching, alignment and solve."""
    A = as_complex(ma.positions)
    B = s.rotation * as_complex(mb.positions) + s.translation
    Fa, Fb = len(A), len(B)
    F, N, tb = Fa + Fb - 1, s.motion.n_agents, Fa - 1
    a_col = {a: n for n, a in enumerate(ma.ids)}
    b_col = {b: j for j, b in enumerate(mb.ids)}
    partner = {a_col[a]: b_col[b] for a, b in s.matching}
    b_only = [j for j in range(mb.n_agents) if j not in set(partner.values())]
    Acat = np.full((F, N), np.nan + 0j)
    Bcat = np.full((F, N), np.nan + 0j)
    Acat[:Fa, :A.shape[1]] = A
    for n, j in enumerate([partner.get(n) for n in range(A.shape[1])] + b_only):
        if j is not None:
            Bcat[tb:, n] = B[:, j]
    J = np.array(sorted(partner))
    La = tb if blend_frames is None else min(tb, blend_frames)
    Lb = Fb - 1 if blend_frames is None else min(Fb - 1, blend_frames)
    w_t = (Acat[tb, J] + Bcat[tb, J]) / 2
    da, db = tb - np.arange(tb + 1), np.arange(Fb)
    W = np.where(np.isnan(Acat), Bcat, Acat)
    W[:tb + 1, J] = Acat[:tb + 1, J] + blend_weight(da, La)[:, None] * (w_t - Acat[tb, J])
    W[tb:, J] = Bcat[tb:, J] + blend_weight(db, Lb)[:, None] * (w_t - Bcat[tb, J])
    if velocity_blend:
        va = np.nan_to_num(Acat[tb, J] - Acat[tb - 1, J])
        vb = np.nan_to_num(Bcat[tb + 1, J] - Bcat[tb, J])
        vm = (va + vb) / 2
        W[:tb + 1, J] -= velocity_weight(da, La)[:, None] * (vm - va)
        W[tb:, J] += velocity_weight(db, Lb)[:, None] * (vm - vb)
    r0 = tb % s.graph.sample_every
    D = s.graph.displacement(s.editor.positions, frames=np.arange(F) - r0)
    return W, W + D


def with_gaps():
    """Someone standing still, a gap on each side of the joint, one who left
    before the end of the first and one who arrives after the start of the second."""
    P = two_rows(31).positions.copy()
    P[5:8, 1] = np.nan
    P[:, 2] = P[0, 2]
    P[20:, 4] = np.nan
    z = as_complex(two_rows(31).positions)
    z = z - z[0] + z[-1]
    Q = np.stack([z.real, z.imag], 2)[:, :4]
    Q = np.concatenate([Q, Q[:, :1] + [0, 3]], axis=1)
    Q[:5, 4] = np.nan
    Q[10:14, 0] = np.nan
    return Motion(P, list(range(5)), 30), Motion(Q, list(range(5)), 30)


def real_pair(lo=0, n=None):
    r = real_structured(2)
    _, f = r.run_index()
    count = np.bincount(f, minlength=r.n_frames)
    H = int(np.argmax(count[300:700])) + 301
    return r.window(lo, H), r.window(H - 1, r.n_frames if n is None else H + n)


CASES = {
    "gaps": (with_gaps, {}),
    "gaps, velocity blend": (with_gaps, {"velocity_blend": True, "blend_frames": 7}),
    "split arc": (lambda: (lambda m: (m.window(0, 46), m.window(45, 91)))(
        marching_group(6, 91, fps=30, path="arc", jitter=0.05, seed=1)),
        {"joint": "intermediate", "match": False, "align": "none"}),
    "real": (real_pair, {}),
    "real, every 3rd frame": (lambda: real_pair(100, 200), {"sample_every": 3, "velocity_blend": True}),
}


@pytest.mark.parametrize("name", CASES)
def test_the_stitch_is_the_dense_formulas_exactly(name):
    make, kw = CASES[name]
    ma, mb = make()
    s = stitch_motions(ma, mb, **kw)
    W, out = dense_reference(ma, mb, s, kw.get("velocity_blend", False), kw.get("blend_frames"))
    np.testing.assert_array_equal(as_complex(s.intermediate.positions), W)
    np.testing.assert_array_equal(as_complex(s.motion.positions), out)
    assert s.samples.shape == (s.graph.T, s.graph.N, 2)
    np.testing.assert_array_equal(as_complex(s.samples[s.graph.vsample, s.graph.vagent]),
                                  s.editor.positions)


def sparse_pair(frames=20_000, people=200):
    """Two long motions, each individual present for 20 frames one after another;
    the last of the first and the first of the second meet at the joint."""
    rng = np.random.default_rng(5)
    gap = frames // people

    def motion(first_at_start):
        starts = np.arange(people) * gap + (0 if first_at_start else frames - (people - 1) * gap - 20)
        runs = [rng.normal(0, 1, 2) + np.cumsum(rng.normal(0.05, 0.02, (20, 2)), axis=0)
                for _ in starts]
        return Motion.from_runs([f"p{k}" for k in range(people)], starts, runs, 10.0, n_frames=frames)
    return motion(False), motion(True)


def test_memory_follows_the_samples_not_frames_times_individuals(monkeypatch):
    from solver.graph import MotionGraph
    blocks = MotionGraph._displacement_blocks       # its own bound: a block of 2M cells at most
    monkeypatch.setattr(MotionGraph, "_displacement_blocks",
                        lambda self, d, starts, offsets, budget=0: blocks(self, d, starts, offsets, 1 << 15))
    ma, mb = sparse_pair()
    assert ma.at(ma.n_frames - 1, people := ma.n_agents - 1).size and mb.at(0, 0).size
    tracemalloc.start()
    s = stitch_motions(ma, mb)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    F, N = s.motion.n_frames, s.motion.n_agents
    assert (F, N) == (39_999, 399) and people == 199
    assert peak < F * N * 16 / 10, peak                 # one dense (F, N) complex table: 255 MB
    assert "positions" not in s.motion._cache and "positions" not in s.intermediate._cache
    assert s.motion.n_samples == ma.n_samples + mb.n_samples - 20 + 19   # the joined one's runs meet
