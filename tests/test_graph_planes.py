"""solver/graph_planes.py: every plane's Delaunay topology at once equals the
per-plane construction (plane_topology on each plane, each group's part of
it), edge for edge, on real-structured, synthetic and degenerate planes; and
the check that decides a candidate triangulation rejects wrong ones."""
import numpy as np
import pytest

from solver import Motion, MotionGraph
from solver import graph_planes as GP
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.graph_planes import plane_topology


def reference(g):
    """The per-plane construction (the graph's formation before graph_planes):
    plane_topology on each plane's (each group's) vertices, pruned per plane."""
    edges, tris, chains = [], [], []
    one = len(np.unique(g.group)) <= 1
    for t in range(g.T):
        here = g.plane(t)
        g_here = g.group[g.vagent[here]]
        for grp in np.unique(g_here):
            v = here if one else here[g_here == grp]
            p = np.stack([g.pos[v].real, g.pos[v].imag], axis=1)
            e, tr, ch = plane_topology(p)
            e, tr, ch = v[e], v[tr], v[ch]
            if g.prune_factor is not None and len(e):
                length = np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]])
                e = e[length <= g.prune_factor * np.median(length)]
            edges.append(e), tris.append(tr), chains.append(ch)
    cat = lambda a, w: np.vstack(a) if a else np.zeros((0, w), int)
    return cat(edges, 2), cat(tris, 3), cat(chains, 3)


def tri_set(t):
    return np.unique(np.sort(np.asarray(t).reshape(-1, 3), axis=1), axis=0)


def assert_same(g):
    e, t, c = reference(g)
    assert np.array_equal(g.formation_edges, e)
    assert np.array_equal(g.chains, c)
    assert np.array_equal(tri_set(g.triangles), tri_set(t))
    assert len(g.triangles) == len(t)


@pytest.fixture
def batch(monkeypatch):
    """The batch path on graphs of any size; counts the cells left to plane_topology."""
    monkeypatch.setattr(GP, "BATCH_CELLS", 0)
    seen = {"fallback": 0}
    orig = GP._per_cell

    def counting(x, y, ptr, cells, tol=1e-9):
        seen["fallback"] += len(cells)
        return orig(x, y, ptr, cells, tol)
    monkeypatch.setattr(GP, "_per_cell", counting)
    return seen


def test_real_structured_equals_per_plane_and_the_batch_decides_most_planes(batch):
    g = MotionGraph(real_structured(3))
    assert_same(g)
    n = np.bincount(g.vsample, minlength=g.T)
    assert g.T > 500 and batch["fallback"] < 0.05 * (n >= 3).sum()


def test_real_structured_groups_and_pruning_equal_per_plane(batch):
    m = real_structured(2)
    groups = [i.split(":")[0] + ("a" if k % 3 else "b") for k, i in enumerate(m.ids)]
    g = MotionGraph(m, groups=groups)
    assert_same(g)
    g.prune(1.5)
    assert_same(g)
    assert len(g.formation_edges) < len(reference(MotionGraph(m, groups=groups))[0])


@pytest.mark.parametrize("jitter", [0.05, 0.0])
def test_synthetic_crowd_equals_per_plane(batch, jitter):
    # jitter 0: a perfect grid, four people on a circle in every square (no
    # unique Delaunay triangulation): the check must leave those to plane_topology
    m = marching_group(40, 30 * 12, fps=30.0, path="s", jitter=jitter)
    assert_same(MotionGraph(m))
    if jitter == 0.0:
        assert batch["fallback"] > 0


def _plane_motion(planes):
    """A Motion whose frame t holds planes[t] ((n, 2) positions of individuals
    0..n-1; fps 1, so every frame is a plane); absent individuals NaN."""
    N = max(len(p) for p in planes)
    P = np.full((len(planes), N, 2), np.nan)
    for t, p in enumerate(planes):
        P[t, :len(p)] = p
    return Motion(P, [f"p{i}" for i in range(N)], 1.0)


def test_degenerate_planes_equal_per_plane(batch):
    rng = np.random.default_rng(3)
    base = rng.uniform(0, 10, (12, 2))
    planes = [base[:1], base[:2], base[:3],
              np.array([[0, 0], [1, 0], [2, 0], [3.5, 0]]),            # a row
              np.array([[0, 0], [1, 1e-13], [2, 0], [3, 1e-13]]),      # nearly a row
              np.array([[0, 0], [1, 0], [2, 0], [1, 1]]),              # three in a row + one
              np.array([[0, 0], [0, 0], [1, 0], [0, 1]]),              # two on one spot
              np.array([[1, 1], [1, 1], [1, 1]]),                      # everyone on one spot
              np.array([[0, 0], [1, 1], [2, 2], [2, 2]]),              # a row with a duplicate
              np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]),  # cocircular square + centre
              np.array([[0, 0], [1, 0], [0, 1]]) * 1e-6,               # a tiny triangle
              base + [5e5, 4e6],                                       # UTM-sized coordinates
              base, base + 0.01 * rng.normal(size=base.shape)]
    planes = planes * 30                                               # enough cells for the batch
    assert_same(MotionGraph(_plane_motion(planes)))


def test_people_coming_and_going_equal_per_plane(batch):
    rng = np.random.default_rng(5)
    P = np.cumsum(rng.normal(0, 0.3, (400, 30, 2)), axis=0) + rng.uniform(0, 20, (1, 30, 2))
    for n in range(30):                                # each present for a random stretch
        a = rng.integers(0, 300)
        P[:a, n] = np.nan
        P[a + rng.integers(1, 150):, n] = np.nan
    g = MotionGraph(Motion(P, [f"i{k}" for k in range(30)], 1.0))
    assert_same(g)


def _unit_cell(p):
    p = np.asarray(p, float)
    x, y, ptr = p[:, 0], p[:, 1], np.array([0, len(p)])
    cid = np.zeros(len(p), np.int64)
    xc, yc, scale = GP._centred(x, y, ptr, cid)
    return xc / scale[0], yc / scale[0], cid


def test_the_check_rejects_wrong_triangulations():
    rng = np.random.default_rng(7)
    p = rng.uniform(0, 10, (30, 2))
    ux, uy, cid = _unit_cell(p)
    _, tri, _ = plane_topology(p)
    tri = tri.copy()
    flip = GP._cross(ux, uy, tri[:, 0], tri[:, 1], tri[:, 2]) < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    assert not GP._check(ux, uy, tri, cid, len(p), 1)[0]           # the true one passes
    assert GP._check(ux, uy, tri[1:], cid, len(p), 1)[0]           # a missing triangle
    assert GP._check(ux, uy, np.vstack([tri, tri[:1]]), cid, len(p), 1)[0]   # a doubled one
    assert GP._check(ux, uy, tri[:, [0, 2, 1]], cid, len(p), 1)[0]  # clockwise
    # flip one interior edge: still a triangulation, no longer Delaunay
    fr, to = tri.ravel(), tri[:, [1, 2, 0]].ravel()
    ap = tri[:, [2, 0, 1]].ravel()
    key = np.minimum(fr, to) * 100 + np.maximum(fr, to)
    for k in np.unique(key):
        i, j = np.nonzero(key == k)[0][:2] if (key == k).sum() == 2 else (None, None)
        if i is None:
            continue
        a, b, c, d = fr[i], to[i], ap[i], ap[j]
        if GP._cross(ux, uy, np.array([c]), np.array([d]), np.array([b]))[0] > 0 and \
                GP._cross(ux, uy, np.array([d]), np.array([c]), np.array([a]))[0] > 0:
            keep = np.ones(len(tri), bool)
            keep[[i // 3, j // 3]] = False
            flipped = np.vstack([tri[keep], [[c, d, b], [d, c, a]]])
            assert GP._check(ux, uy, flipped, cid, len(p), 1)[0]
            break
    else:
        pytest.fail("no convex quadrilateral to flip")


def test_small_graphs_keep_the_per_plane_order():
    g = MotionGraph(marching_group(6, 91, fps=30))
    e, t, c = reference(g)
    assert np.array_equal(g.triangles, t) and np.array_equal(g.formation_edges, e)


@pytest.mark.parametrize("per_group", [1, 2, 3])
def test_many_small_groups_equal_per_plane(batch, per_group):
    # every cell of one, two or three people (no triangle at all for 1 and 2)
    m = marching_group(30, 301, seed=7, spacing=3.0)
    g = MotionGraph(m, groups=[k // per_group for k in range(30)])
    assert_same(g)


def _rotated_grid(nx, ny, angle, spacing=0.7):
    X, Y = np.meshgrid(np.arange(nx) * spacing, np.arange(ny) * spacing)
    z = (X.ravel() + 1j * Y.ravel()) * np.exp(1j * angle)
    return np.stack([z.real, z.imag], axis=1)


def test_a_plane_geos_cannot_triangulate_goes_to_qhull(batch):
    # a marching block of 1000 people in a regular grid, turned 1 degree: GEOS's
    # incremental Delaunay raises LocateFailureException on it (checked below, so
    # the test keeps its point if GEOS changes); the graph must still build, and
    # equal the per-plane construction, the failing plane done by Qhull
    import shapely
    grid = _rotated_grid(40, 25, np.pi / 180)
    x, y, _ = _unit_cell(grid)
    with pytest.raises(shapely.errors.GEOSException):
        shapely.delaunay_triangles(shapely.multipoints(np.stack([x, y], axis=1)))
    rng = np.random.default_rng(9)
    others = [rng.uniform(0, 30, (1000, 2)) for _ in range(3)]
    planes = [others[0], grid, others[1], grid, others[2]] * 3
    g = MotionGraph(_plane_motion(planes))
    assert_same(g)
    assert batch["fallback"] >= 6                        # the six grid planes, at least
    grid_plane = g.plane(1)
    assert len(np.unique(g.triangles[np.isin(g.triangles[:, 0], grid_plane)], axis=0)) > 1800
