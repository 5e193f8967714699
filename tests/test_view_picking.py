"""stviz.view.picking on an off-screen window: pick() names the vertex drawn
under a display point and nothing far from every vertex; ray() is the line
of sight through the point; ray_plane() meets the time plane where the point
projects, and refuses a ray along the planes; box_select() is the vertices
whose projection lies inside the rectangle."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from stviz.view.picking import GRAZING, Picking  # noqa: E402

from test_view import SIZE, UI  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def ui():
    u = UI()
    yield u
    u.close()


def _world_to_display(ui, p):
    ui.ren.SetWorldPoint(float(p[0]), float(p[1]), float(p[2]), 1.0)
    ui.ren.WorldToDisplay()
    return np.array(ui.ren.GetDisplayPoint()[:2])


def test_the_view_is_a_picking(ui):
    assert isinstance(ui.view, Picking)


def test_pick_names_the_vertex_drawn_there_and_nothing_far_from_every_vertex(ui):
    vs = ui.isolated_vertices()
    assert len(vs) >= 4
    for v in vs:
        x, y = np.round(ui.display(v)).astype(int)
        assert ui.view.pick(x, y) == v
    d = np.array([ui.display(v) for v in range(ui.graph.V)])
    corners = [(2, 2), (SIZE[0] - 3, 2), (2, SIZE[1] - 3), (SIZE[0] - 3, SIZE[1] - 3)]
    far = [c for c in corners if np.min(np.linalg.norm(d - c, axis=1)) > 40]
    assert far
    for x, y in far:
        assert ui.view.pick(x, y) is None


def test_the_ray_runs_through_the_display_point(ui):
    for x, y in [(50, 60), (200, 150), (333, 222)]:
        near, far = ui.view.ray(x, y)
        assert np.linalg.norm(far - near) > 1e-3
        for p in (near, far, (near + far) / 2):
            assert np.max(np.abs(_world_to_display(ui, p) - (x, y))) < 1e-3


def test_ray_plane_is_where_the_point_projects_in_that_plane(ui):
    for v in (0, ui.graph.V // 2, ui.graph.V - 1):
        z = float(ui.builder.z[v])
        for x, y in [(120, 90), (260, 200)]:
            hit = ui.view.ray_plane(x, y, z)
            assert np.max(np.abs(_world_to_display(ui, (hit.real, hit.imag, z)) - (x, y))) < 1e-3


def test_a_ray_along_the_time_planes_meets_none(ui):
    ui.builder.camera("side")                 # looking along the planes
    ui.plotter.render()
    near, far = ui.view.ray(200, 150)
    d = far - near
    assert abs(d[2]) <= GRAZING * np.linalg.norm(d)
    assert ui.view.ray_plane(200, 150, float(ui.builder.z[0])) is None


def test_box_select_is_the_vertices_projected_inside(ui):
    d = np.array([ui.display(v) for v in range(ui.graph.V)])
    for box in [(0, 0, SIZE[0] // 2, SIZE[1]), (SIZE[0] - 1, SIZE[1] - 1, 100, 80)]:
        x0, x1 = sorted(box[::2])
        y0, y1 = sorted(box[1::2])
        got = ui.view.box_select(*box)               # corners in either order
        inside = {v for v, (x, y) in enumerate(d) if x0 + 1 < x < x1 - 1 and y0 + 1 < y < y1 - 1}
        border = {v for v, (x, y) in enumerate(d) if x0 - 1 <= x <= x1 + 1 and y0 - 1 <= y <= y1 + 1}
        assert inside and inside <= got <= border
    assert ui.view.box_select(10, 10, 11, 200) == set()          # a line, not a box


def test_hovering_a_vertex_marks_it_and_leaving_clears_it(ui):
    v = ui.isolated_vertices()[0]
    x, y = np.round(ui.display(v)).astype(int)
    ui.view._hover_at(x, y)
    g = ui.graph
    assert ui.view._hover == v
    assert f"under the mouse: individual {g.ids[g.vagent[v]]}" in ui.view.overlays.text
    ui.view._hover_at(2, 2)
    assert ui.view._hover is None and "under the mouse" not in ui.view.overlays.text
