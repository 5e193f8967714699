"""The plan view's trails (SpaceTimeBuilder._trails, built for all individuals at
once): the same points and polylines, in the same order, as one polyline per
present individual through its vertices of the last `trail` seconds (time
order) and on to its position now -- on individuals who leave, who arrive late,
at times between planes and windows shorter than a plane step."""
import numpy as np
import pytest

from solver.dev.synth import marching_group
from solver.graph import MotionGraph
from solver.motion import Motion

from spacetime_common import builder, gap_graph


def reference(b):
    """The trails written out individual by individual (what the view draws)."""
    g = b.graph
    A, B, w = b._moment_ab
    now = (1 - w) * b.positions[A] + w * b.positions[B]
    past = np.nonzero((g.times <= b.time) & (g.times >= b.time - b.options.trail))[0]
    pts, lines, k = [], [], 0
    for j, n in enumerate(g.vagent[A]):
        vs = g.vertices_of(n)
        ps = g.vsample[vs]
        vs = vs[(ps >= past[0]) & (ps <= past[-1])] if len(past) else vs[:0]
        chain = [b.positions[v] for v in vs] + [now[j]]
        if len(chain) < 2:
            continue
        pts += chain
        lines += [len(chain)] + list(range(k, k + len(chain)))
        k += len(chain)
    return np.asarray(pts, complex), np.asarray(lines, np.int64)


def late_graph():
    """8 marching individuals; individual 2 arrives at frame 20, 5 leaves after frame 33."""
    m = marching_group(8, 61, fps=10.0, path="s", spacing=2.0)
    P = np.array(m.positions, float)
    P[:20, 2] = np.nan
    P[34:, 5] = np.nan
    return MotionGraph(Motion(P, list(m.ids), m.fps), sample_every=5)


@pytest.mark.parametrize("make", [gap_graph, late_graph])
@pytest.mark.parametrize("trail", [0.05, 0.4, 1.0, 10.0])
def test_trails_are_the_per_individual_polylines(make, trail):
    g = make()
    pl, b = builder(g, trail=trail)
    b.camera("plan")
    seen_chains = 0
    for t in np.linspace(float(g.times[0]), float(g.times[-1]), 13):
        b.set_time_continuous(float(t))
        pts, lines = reference(b)
        mesh = b.meshes["trails"]
        if not len(pts):
            assert mesh.n_points == 0 and mesh.n_cells == 0
            continue
        assert np.array_equal(mesh.points[:, 0], pts.real) and np.array_equal(mesh.points[:, 1], pts.imag)
        assert np.array_equal(np.asarray(mesh.lines), lines)
        seen_chains += mesh.n_cells
    assert seen_chains > 0
    pl.close()
