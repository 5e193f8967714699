"""The motion graph built from the runs (solver.graph_runs): memory O(V) (no (T, N) table), the
same vertices (time-major order), edges and positions as a dense scan of the
planes, lookups (plane, vertices_of, vid_at, pred, succ) equal to what the
dense vertex table holds, and the displaced motion equal to the dense
displacement bit for bit."""
import tracemalloc

import numpy as np
import pytest

from solver.dev.realdata import real_structured
from solver.graph import MotionGraph
from solver.graph_runs import displacement_blocks
from solver.io import read_motion
from solver.motion import Motion

DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "scenes" / "data"


def dense_reference(m, s):
    """The vertices as the dense graph numbered them: nonzero of the (T, N)
    presence of the sampled frames, time-major."""
    P = m.positions[np.arange(0, m.n_frames, s)]
    t, n = np.nonzero(~np.isnan(P[..., 0]))
    vid = np.full(P.shape[:2], -1)
    vid[t, n] = np.arange(len(t))
    a, b = vid[:-1], vid[1:]
    ok = (a >= 0) & (b >= 0)
    return t, n, P[t, n, 0] + 1j * P[t, n, 1], vid, np.stack([a[ok], b[ok]], axis=1)


def graph_arrays_nbytes(g):
    return sum(v.nbytes for v in vars(g).values() if isinstance(v, np.ndarray))


def test_graph_memory_follows_the_vertices_not_planes_times_individuals():
    rng = np.random.default_rng(1)
    n, frames, length = 20_000, 20_000, 10
    starts = np.sort(rng.integers(0, frames - length, n))
    xy = rng.uniform(-500, 500, (n * length, 2))
    m = Motion.from_runs(list(range(n)), starts, xy, 25.0, offsets=np.arange(n + 1) * length,
                         n_frames=frames)
    tracemalloc.start()
    try:
        g = MotionGraph(m, sample_every=10)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert g.T == 2000 and g.N == n and 15_000 < g.V < 25_000
    # a (T, N) int64 table would be 320 MB, a (T, N, 2) float one 640 MB
    assert graph_arrays_nbytes(g) < 300 * g.V + 30 * (g.T + g.N), graph_arrays_nbytes(g)
    assert peak < 40e6, peak
    assert "positions" not in m._cache
    with pytest.raises(Exception, match="dense vertex table"):
        g.vid                                            # refused at this size, not built


@pytest.mark.parametrize("source", ["students003.txt", "crowds_zara01.txt", "real x3"])
@pytest.mark.parametrize("s", [None, 1, 3])
def test_vertices_edges_and_lookups_equal_the_dense_scan(source, s):
    m = real_structured(3) if source == "real x3" else read_motion(DATA / source)
    g = MotionGraph(m, sample_every=s)
    t, n, z, vid, motion_edges = dense_reference(m, g.sample_every)
    np.testing.assert_array_equal(g.vsample, t)
    np.testing.assert_array_equal(g.vagent, n)
    assert g.pos.tobytes() == z.tobytes()
    np.testing.assert_array_equal(g.motion_edges, motion_edges)
    np.testing.assert_array_equal(g.vid, vid)            # the small graph's table on demand
    # the same graph from the dense constructor of the same motion
    h = MotionGraph(Motion(m.positions, m.ids, m.fps, m.frame0), sample_every=s)
    for k in ("vsample", "vagent", "pos", "motion_edges", "formation_edges", "triangles", "chains",
              "component"):
        assert getattr(g, k).tobytes() == getattr(h, k).tobytes(), k
    # lookups
    T, N = vid.shape
    for k in range(T):
        np.testing.assert_array_equal(g.plane(k), vid[k][vid[k] >= 0])
    for j in range(0, N, 7):
        np.testing.assert_array_equal(g.vertices_of(j), vid[:, j][vid[:, j] >= 0])
    rng = np.random.default_rng(0)
    qt, qn = rng.integers(-2, T + 2, 4000), rng.integers(-2, N + 2, 4000)
    inside = (qt >= 0) & (qt < T) & (qn >= 0) & (qn < N)
    want = np.full(4000, -1)
    want[inside] = vid[qt[inside], qn[inside]]
    np.testing.assert_array_equal(g.vid_at(qt, qn), want)
    nxt = np.full(g.V, -1)
    nxt[motion_edges[:, 0]] = motion_edges[:, 1]
    np.testing.assert_array_equal(g.succ, nxt)
    prv = np.full(g.V, -1)
    prv[motion_edges[:, 1]] = motion_edges[:, 0]
    np.testing.assert_array_equal(g.pred, prv)


@pytest.mark.parametrize("source", ["crowds_zara01.txt", "real x3", "gappy"])
@pytest.mark.parametrize("s", [None, 1, 4])
def test_the_displaced_motion_equals_the_dense_displacement_bit_for_bit(source, s):
    if source == "gappy":
        # gaps at sampled planes inside runs (a dense Motion may have them), runs
        # that begin and end between planes, one individual without any vertex
        rng = np.random.default_rng(2)
        P = rng.normal(size=(61, 12, 2)) * 3
        for j in range(12):
            a, b = sorted(rng.integers(0, 62, 2))
            P[:a, j] = P[b:, j] = np.nan
        P[rng.random((61, 12)) < 0.15] = np.nan
        P[:, 5] = np.nan
        P[17, 5] = (1.0, 1.0)
        m = Motion(P, list(range(12)), 10.0)
    else:
        m = real_structured(3) if source == "real x3" else read_motion(DATA / source)
    g = MotionGraph(m, sample_every=s)
    rng = np.random.default_rng(7)
    z = g.pos + rng.normal(size=g.V) + 1j * rng.normal(size=g.V)
    D = g.displacement(z)                               # the dense (F, N) interpolation
    want = m.positions.copy()
    want[..., 0] += D.real
    want[..., 1] += D.imag
    got = g.displaced_motion(z)
    assert got.positions.tobytes() == want.tobytes()
    np.testing.assert_array_equal(got.starts, m.starts)
    np.testing.assert_array_equal(got.offsets, m.offsets)


def test_small_blocks_give_the_same_displacement():
    # the block size only changes how many individuals are interpolated together
    m = real_structured(2)
    g = MotionGraph(m)
    z = g.pos + 0.3 * np.exp(1j * np.arange(g.V))
    d = z - g.pos
    whole = {}
    for cols, frames, D in displacement_blocks(g, d, m.starts, m.offsets, budget=1 << 40):
        for j, c in enumerate(cols):
            whole[int(c)] = (frames[0], D[:, j])
    assert len(whole) > 100
    tiny = 0
    for cols, frames, D in displacement_blocks(g, d, m.starts, m.offsets, budget=50):
        tiny += 1
        for j, c in enumerate(cols):
            f0, col = whole[int(c)]
            a, b = m.starts[c], m.starts[c] + m.lengths[c]
            assert col[a - f0:b - f0].tobytes() == D[a - frames[0]:b - frames[0], j].tobytes()
    assert tiny > 50
