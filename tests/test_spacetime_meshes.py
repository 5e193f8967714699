"""stviz/spacetime/meshes.py: the meshes are the graph (tubes on the
trajectories, one per individual, a vertex per graph vertex, glyphs for the
individuals present) and update() moves them in place."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from spacetime_common import builder, gap_graph, graph, present  # noqa: E402
from stviz.spacetime import MAX_PLANES  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


def _segments(mesh):
    """(S, 2, 3) line segments of a PolyData's polylines."""
    segs = []
    for k in range(mesh.n_cells):
        ids = mesh.get_cell(k).point_ids
        p = mesh.points[ids]
        segs += list(np.stack([p[:-1], p[1:]], axis=1))
    return np.asarray(segs)


def _distance_to_segments(points, segs):
    a, b = segs[:, 0][None], segs[:, 1][None]
    p = points[:, None, :]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-12), 0, 1)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=2).min(axis=1)


def _polyline_cells(mesh):
    return [np.asarray(mesh.get_cell(k).point_ids) for k in range(mesh.n_cells)]


@pytest.mark.parametrize("name", ["edited", "original"])
def test_tube_points_lie_on_the_trajectory_at_the_tube_radius(name):
    pl, b = builder(graph("march"))
    line = b.meshes["motion_edges"] if name == "edited" else b.meshes["original"]
    tube = b._tubes[name]
    tube.Update()
    out = pv.wrap(tube.GetOutput())
    assert out.n_points > 0
    d = _distance_to_segments(np.asarray(out.points), _segments(line))
    # every tube point is on the surface around the centre line (the caps' centres lie on it)
    assert d.max() <= b.tube_radius * 1.001
    assert np.median(d) == pytest.approx(b.tube_radius, rel=1e-3)
    pl.close()


def test_one_polyline_per_present_individual_through_its_vertices_in_time_order():
    g = gap_graph()
    pl, b = builder(g)
    cells = _polyline_cells(b.meshes["motion_edges"])
    assert len(cells) == g.N
    seen = set()
    for ids in cells:
        agents = set(np.asarray(g.vagent)[ids])
        assert len(agents) == 1
        n = agents.pop()
        seen.add(n)
        assert np.all(np.diff(np.asarray(g.vsample)[ids]) > 0)
        assert len(ids) == np.sum(np.asarray(g.vagent) == n)
    assert seen == set(range(g.N))
    # the original tubes share the connectivity
    assert [list(c) for c in _polyline_cells(b.meshes["original"])] == [list(c) for c in cells]
    pl.close()


def test_a_vertex_per_graph_vertex_at_its_time_height():
    g = graph()
    pl, b = builder(g)
    v = b.meshes["vertices"]
    assert v.n_points == g.V
    assert np.allclose(v.points[:, 0], g.pos.real) and np.allclose(v.points[:, 1], g.pos.imag)
    assert np.allclose(v.points[:, 2], (g.times[g.vsample] - g.times[0]) * b.time_scale)
    # formation edges: one line per graph edge, endpoints in the same plane
    fe = b.meshes["formation_edges"]
    assert fe.n_cells == len(g.formation_edges)
    assert np.all(g.vsample[g.formation_edges[:, 0]] == g.vsample[g.formation_edges[:, 1]])
    pl.close()


@pytest.mark.parametrize("s", [0, 3, 6])
def test_glyph_count_is_the_individuals_present_in_the_shown_plane(s):
    g = gap_graph()
    pl, b = builder(g)
    b.set_sample(s)
    pts = b.meshes["glyph_points"].points
    assert len(pts) == len(present(g, s)) == (5 if s < 3 else 4)
    assert np.allclose(pts[:, 2], b.sample_z[s])
    assert np.allclose(np.sort(pts[:, 0]), np.sort(g.pos[present(g, s)].real))
    pl.close()


def test_update_writes_the_shared_points_in_place():
    g = graph()
    pl, b = builder(g)
    verts = b.meshes["vertices"]
    before = verts.GetPoints()
    b.set_markers(pinned=[3])
    new = g.pos + (0.5 - 0.25j) * np.arange(g.V) / g.V
    b.update(new)
    assert verts.GetPoints() is before                        # not rebuilt
    assert np.allclose(verts.points[:, 0], new.real) and np.allclose(verts.points[:, 1], new.imag)
    # edges and edited tubes draw the same points, the original tubes do not move
    assert np.allclose(b.meshes["formation_edges"].points, verts.points)
    assert np.allclose(b.meshes["motion_edges"].points, verts.points)
    assert np.allclose(b.meshes["original"].points[:, 0], g.pos.real)
    assert np.allclose(b.meshes["pinned"].points[0, :2], [new[3].real, new[3].imag])
    pl.close()


def test_plane_outlines_are_at_most_max_planes_at_plane_heights():
    g = graph()
    pl, b = builder(g)
    planes = b.meshes["planes"]
    zs = np.unique(np.round(planes.points[:, 2], 9))
    assert len(zs) <= MAX_PLANES
    assert np.allclose(zs, b.sample_z[::b._plane_step])
    x0, x1, y0, y1 = b.ground
    assert np.allclose(planes.points[:, 0].min(), x0) and np.allclose(planes.points[:, 1].max(), y1)
    pl.close()


def test_obstacles_extruded_over_the_stack_at_their_radius():
    g = graph()
    from stviz.spacetime import DrawOptions, SpaceTimeBuilder
    pl = pv.Plotter(off_screen=True, window_size=[640, 480])
    circle = {"type": "circle", "center": [1.0, 3.0], "radius": 0.5}
    b = SpaceTimeBuilder(pl, g, obstacles=[circle], options=DrawOptions())
    m = b.meshes["obstacles"]
    r = np.hypot(m.points[:, 0] - 1.0, m.points[:, 1] - 3.0)
    assert r.max() == pytest.approx(0.5, rel=1e-6)
    assert m.points[:, 2].min() == pytest.approx(b.bounds[4]) and m.points[:, 2].max() == pytest.approx(b.bounds[5])
    assert b.ground[3] >= 3.5                                  # the ground covers the obstacle
    pl.close()


def test_colour_by_individual_and_group():
    g = graph()
    pl, b = builder(g)
    rgb = b.meshes["vertices"].point_data["rgb"]
    for n in range(g.N):                                       # one colour per individual
        assert len(np.unique(rgb[g.vagent == n], axis=0)) == 1
    assert len(np.unique(rgb, axis=0)) == g.N
    b.set_colour("group")
    rgb = b.meshes["vertices"].point_data["rgb"]
    assert len(np.unique(rgb, axis=0)) == len(np.unique(g.component))
    from solver.errors import StvizError
    with pytest.raises(StvizError):
        b.set_colour("rainbow")
    pl.close()
