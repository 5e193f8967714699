"""stviz.view.gestures, driven by interactor events on an off-screen window: a
press that moves less than DRAG_START_PIXELS is a click; a drag puts the
vertex at the mouse ray's meeting with its plane; ctrl-drag moves the whole
clip by that offset; shift-click toggles the selection; shift-drag on empty
space selects the box; no command runs in the middle of a gesture."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import StvizError  # noqa: E402
from stviz.view.gestures import DRAG_START_PIXELS, Gestures  # noqa: E402

from test_view import UI  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def ui():
    u = UI()
    yield u
    u.close()


def test_the_view_is_gestures(ui):
    assert isinstance(ui.view, Gestures)


def test_a_press_moving_less_than_the_drag_start_is_a_click(ui):
    v = ui.isolated_vertices()[0]
    x, y = np.round(ui.display(v)).astype(int)
    before = ui.session.positions.copy()
    ui.press(x, y)
    ui.move(x + DRAG_START_PIXELS - 1, y)
    ui.release(x + DRAG_START_PIXELS - 1, y)
    assert ui.view.picked == v and ui.session.constrained() == set()
    assert np.array_equal(ui.session.positions, before)


def test_a_drag_ends_with_the_vertex_at_the_ray_and_plane_meeting(ui):
    v = ui.isolated_vertices()[1]
    z = float(ui.builder.z[v])
    x, y = ui.drag(v, 25, -18, steps=4)
    hit = ui.ray_plane(x, y, z)
    assert ui.session.dragged() == [v]
    assert abs(ui.session.positions[v] - complex(hit[0], hit[1])) < 1e-6
    assert ui.view.timing["total"] >= ui.view.timing["solve"] >= 0
    assert ui.view._drag is None and not ui.builder._interactive
    assert ui.view.message == "dragged 1 vertex"


def test_ctrl_drag_moves_the_clip_by_the_offset_of_the_pressed_vertex(ui):
    v = ui.isolated_vertices()[0]
    z = float(ui.builder.z[v])
    before = ui.session.positions.copy()
    x, y = np.round(ui.display(v)).astype(int)
    ui.press(x, y, ctrl=True)
    ui.move(x + 10, y + 5, ctrl=True)
    assert ui.view._clip_drag is not None
    with pytest.raises(StvizError, match="finish the mouse gesture first"):
        ui.view._idle("save")
    ui.move(x + 30, y + 10, ctrl=True)
    ui.release(x + 30, y + 10, ctrl=True)
    hit = ui.ray_plane(x + 30, y + 10, z)
    by = complex(hit[0], hit[1]) - before[v]
    assert abs(by) > 0.1
    assert np.allclose(ui.session.positions - before, by, atol=1e-6)
    assert ui.session.constrained() == set()


def test_shift_click_toggles_a_vertex_in_the_selection(ui):
    a, b = ui.isolated_vertices()[:2]
    for v in (a, b, a):
        x, y = np.round(ui.display(v)).astype(int)
        ui.press(x, y, shift=True)
        ui.release(x, y, shift=True)
    assert ui.view.selection == {b} and ui.view.message == "1 selected"


def test_shift_drag_on_empty_space_selects_the_box_and_adds_to_the_selection(ui):
    d = np.array([ui.display(v) for v in range(ui.graph.V)])
    keep = ui.isolated_vertices()[-1]
    ui.view.cmd.sel.vertices = {keep}
    x0, y0 = 2, 2
    assert ui.view.pick(x0, y0) is None
    x1, y1 = int(np.median(d[:, 0])), int(np.median(d[:, 1]))
    ui.press(x0, y0, shift=True)
    ui.move(x1, y1, shift=True)
    ui.release(x1, y1, shift=True)
    new = ui.view.box_select(x0, y0, x1, y1)
    assert new and ui.view.selection == new | {keep}
    assert ui.view.message == f"box: {len(new)} vertices; {len(new | {keep})} selected"
    assert ui.session.constrained() == set()


def test_no_drag_along_the_time_planes(ui):
    ui.builder.camera("side")
    ui.plotter.render()
    v = next(v for v in range(ui.graph.V) if ui.view.pick(*np.round(ui.display(v)).astype(int)) == v)
    x, y = np.round(ui.display(v)).astype(int)
    ui.press(x, y)
    ui.move(x + 20, y + 20)
    assert "turn the camera to drag" in ui.view.message and ui.view._drag is None
    ui.release(x + 20, y + 20)
    assert ui.session.constrained() == set()
