"""§3: the graph on clean, degenerate and real data."""
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from solver import Editor, Motion, MotionGraph, StvizError, read_motion
from solver.graph import plane_topology
from solver.dev.synth import marching_group

from conftest import data_file


def _connected(n, edges):
    if n <= 1:
        return True
    A = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return connected_components(A, directed=False)[0] == 1


@pytest.mark.parametrize("pts", [
    [[0, 0], [1, 0]],                                   # two people
    [[0, 0], [1, 0], [2, 0], [3.5, 0]],                 # a row (collinear)
    [[0, 0], [0, 0], [1, 0], [0, 1]],                   # two on one spot
    [[1, 1], [1, 1], [1, 1]],                           # everyone on one spot
    [[0, 0], [1, 1], [2, 2], [2, 2]],                   # collinear with a duplicate
])
def test_degenerate_planes_give_connected_edges(pts):
    p = np.array(pts, float)
    e, tri, chains = plane_topology(p)
    assert _connected(len(p), e)
    assert (e[:, 0] < e[:, 1]).all()


def test_delaunay_plane_has_triangles():
    rng = np.random.default_rng(1)
    p = rng.uniform(0, 10, (40, 2))
    e, tri, _ = plane_topology(p)
    assert len(tri) > 40 and _connected(40, e)
    # every triangle's edges are formation edges
    es = {tuple(x) for x in e}
    for a, b, c in tri:
        for x, y in ((a, b), (b, c), (c, a)):
            assert (min(x, y), max(x, y)) in es


def test_vertices_only_where_present_and_motion_edges():
    m = marching_group(6, 91, fps=30)
    P = m.positions.copy()
    P[:40, 2] = np.nan          # agent 2 enters late
    P[70:, 4] = np.nan          # agent 4 leaves early
    g = MotionGraph(Motion(P, m.ids, m.fps))
    assert g.T == 4 and g.V == 4 * 6 - 2 - 1
    assert (g.vid[:2, 2] == -1).all() and g.vid[3, 4] == -1
    # motion edges join consecutive samples of one individual
    a, b = g.motion_edges.T
    assert (g.vagent[a] == g.vagent[b]).all() and (g.vsample[b] == g.vsample[a] + 1).all()
    assert len(g.motion_edges) == sum(max(0, c - 1) for c in (g.vid >= 0).sum(axis=0))


def test_edge_adjustments_persist_and_reach_the_solver():
    g = MotionGraph(marching_group(9, 91, fps=30, columns=3))
    n0 = len(g.formation_edges)
    e = g.formation_edges[0]
    a, b, s = g.ids[g.vagent[e[0]]], g.ids[g.vagent[e[1]]], int(g.vsample[e[0]])
    ed = Editor(g)
    ed.pin(0, 0)
    ed.pin(8, g.T - 1, at=(10.0, 3.0))
    P1 = ed.solve()
    g.remove_edge(a, b, s)
    assert len(g.formation_edges) == n0 - 1
    P2 = ed.solve()                     # the editor sees the new graph
    assert np.nanmax(np.abs(P1 - P2)) > 1e-6
    g.add_edge(a, b, s)
    assert len(g.formation_edges) == n0
    g.prune(1.2)
    assert len(g.formation_edges) < n0
    adj = g.adjustments()
    assert adj["prune_factor"] == 1.2
    g2 = MotionGraph(g.motion, prune_factor=adj["prune_factor"],
                     removed_edges=adj["removed_edges"], added_edges=adj["added_edges"])
    assert np.array_equal(g2.formation_edges, g.formation_edges)
    with pytest.raises(StvizError, match="not present|outside"):
        g.remove_edge(a, b, g.T + 5)


def test_standing_still_and_coincident_people_solve_rigidly():
    m = marching_group(6, 121, fps=30)
    P = m.positions.copy()
    P[:, 0] = P[0, 0]                   # agent 0 stands still throughout
    P[:, 5] = P[:, 4]                   # agent 5 walks exactly on agent 4
    g = MotionGraph(Motion(P, m.ids, m.fps))
    ed = Editor(g)
    target = np.exp(0.3j) * g.pos + (2 + 1j)
    for a, s in ((1, 0), (3, g.T - 1), (2, 2)):
        v = g.vertex(a, s)
        ed.pin(a, s, at=(target[v].real, target[v].imag))
    ed.solve()
    assert np.isfinite(ed.positions).all()
    assert np.max(np.abs(ed.positions - target)) < 1e-8


def test_separate_pieces_stay_translate_or_solve():
    # three groups that never share a plane: A frames 0-59, B 90-149, C 160-239
    P = np.full((240, 9, 2), np.nan)
    for k, (lo, hi) in enumerate([(0, 60), (90, 150), (160, 240)]):
        sub = marching_group(3, hi - lo, fps=30, seed=k, origin=(0, 10 * k)).positions
        P[lo:hi, 3 * k:3 * k + 3] = sub
    g = MotionGraph(Motion(P, list(range(9)), 30.0))
    assert g.n_components == 3
    ed = Editor(g)
    v = g.vertex(3, 4)                   # one drag on piece B
    ed.drag(3, 4, (g.pos[v].real + 1.0, g.pos[v].imag + 2.0))
    ed.pin(6, 6)                         # two constraints on piece C
    ed.drag(8, 7, (50.0, 30.0))
    ed.solve()
    comp = g.component
    cA, cB, cC = comp[g.vertex(0, 0)], comp[v], comp[g.vertex(6, 6)]
    d = ed.d
    assert np.all(d[comp == cA] == 0)                       # untouched: exactly still
    np.testing.assert_allclose(d[comp == cB], 1 + 2j, atol=1e-12)   # one point: translates
    assert np.abs(d[comp == cC]).max() > 1.0 and ed.constraint_residual() < 1e-9


def test_under_determined_piece_solves_without_error():
    g = MotionGraph(marching_group(6, 121, fps=30))
    ed = Editor(g)
    ed.constrain_line(2, 1, (0.0, 5.0), (1.0, 0.0))         # no point constraint at all
    ed.solve()
    assert ed.constraint_residual() < 1e-9
    assert np.isfinite(ed.positions).all()
    assert np.abs(ed.d).max() < 10


def test_zara_window_pin_and_drag():
    m = read_motion(data_file("crowds_zara01.txt"))
    w = m.window(100, 160)
    g = MotionGraph(w)
    assert g.n_components >= 1 and g.V > 100
    ed = Editor(g)
    ids = [g.ids[i] for i in np.nonzero((g.vid >= 0).all(axis=0))[0]]
    a, b = ids[0], ids[-1]
    ed.pin(a, 0)
    ed.pin(b, 0)
    v = g.vertex(a, g.T - 1)
    ed.drag(a, g.T - 1, (g.pos[v].real + 1.5, g.pos[v].imag - 0.5))
    ed.solve()
    assert ed.constraint_residual() < 1e-9
    assert np.isfinite(ed.positions).all()


def test_students003_whole_scene_single_graph():
    m = read_motion(data_file("students003.txt"))
    assert m.n_agents == 434
    g = MotionGraph(m)
    present = (g.vid >= 0).sum(axis=1)
    assert present.max() >= 40 and g.V == (g.vid >= 0).sum()
    ed = Editor(g)
    first = g.vid[0][g.vid[0] >= 0]
    va, vb = first[0], first[-1]
    ed.pin(g.ids[g.vagent[va]], 0)
    mid = g.V // 2
    ag, s = g.ids[g.vagent[mid]], int(g.vsample[mid])
    ed.drag(ag, s, (g.pos[mid].real + 2.0, g.pos[mid].imag))
    ed.pin(g.ids[g.vagent[vb]], 0)
    ed.solve()
    assert ed.constraint_residual() < 1e-9
    assert np.isfinite(ed.positions).all()
    # people the edit's piece does not contain stay exactly where they were
    untouched = ~np.isin(g.component, g.component[[va, vb, mid]])
    assert np.all(ed.d[untouched] == 0)
