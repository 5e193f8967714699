"""The window's gestures against the walkable area (stviz.app.walkable), on an
off-screen EditorView of the bundled building: a drag whose moves go into the
column is drawn there while it moves, and its release is refused: the status
line names the individual and frame, the vertex is drawn back where it was,
nothing is in the layer; with clamp the release lands at body radius inside
and the status says so.  The pin command on a vertex drawn in a hole is
refused the same way."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

pv = pytest.importorskip("pyvista")

from stviz.app.session import Session  # noqa: E402

from serve_common import SCENES  # noqa: E402
from test_view import UI  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")
COLUMN = (2.5, 2.0)


def to_display(ui, x, y, z):
    ui.ren.SetWorldPoint(x, y, z, 1.0)
    ui.ren.WorldToDisplay()
    return np.array(ui.ren.GetDisplayPoint()[:2])


def drag_to_column(ui, v):
    """Press on v's drawn position (the vertex the press takes: v or one drawn over
    it) and move it in six steps onto the column.  (vertex, release position,
    the vertex's drawn positions during the moves)."""
    x0, y0 = np.round(ui.display(v)).astype(int)
    ui.press(x0, y0)
    v = ui.view._press[2]
    assert v not in ui.session.constrained() and int(ui.session.graph.vsample[v]) > 0
    x1, y1 = np.round(to_display(ui, *COLUMN, float(ui.builder.z[v]))).astype(int)
    seen = []
    for k in range(1, 7):
        ui.move(x0 + (x1 - x0) * k // 6, y0 + (y1 - y0) * k // 6)
        seen.append(ui.xy()[v])
    return v, (x1, y1), seen


def free_vertex(ses, plane=10):
    return next(int(v) for v in ses.graph.plane(plane) if int(v) not in ses.constrained())


@pytest.mark.parametrize("clamp", [False, True])
def test_a_drag_released_in_the_column(clamp):
    ses = Session.open(SCENES / "building.toml", clamp=clamp)
    ui = UI(session=ses)
    try:
        before = ui.xy().copy()
        v, (x1, y1), seen = drag_to_column(ui, free_vertex(ses))
        tid, frame = ses.vertex_key(v)
        col = shapely.box(2, 1.5, 3, 2.5)
        assert col.contains(shapely.Point(seen[-1].real, seen[-1].imag))   # the preview went there
        ui.release(x1, y1)
        msg = ui.view.message
        if not clamp:
            assert msg.startswith(f"error: the drag of individual {tid} at frame {frame} lies outside "
                                  f"the walkable area"), msg
            assert not ses.dragged() and not ses.can_undo
            assert np.abs(ui.xy() - before).max() < 1e-6          # drawn back where it was
            assert ui.view._drag is None and not ui.builder._interactive
        else:
            assert f"--clamp: the drag of individual {tid} at frame {frame} moved from" in msg, msg
            assert ses.dragged() == [v]
            got = ui.xy()[v]
            area = ses.scene.walkable.geometry
            p = shapely.Point(got.real, got.imag)
            assert area.contains(p) and abs(area.boundary.distance(p) - 0.201) < 1e-4
            assert col.distance(p) == pytest.approx(0.201, abs=1e-4)      # next to the column
            ui.key("z")
            assert not ses.dragged()
    finally:
        ui.close()


def test_the_pin_command_on_a_vertex_shown_in_a_hole_is_refused():
    from solver.errors import StvizError
    ses = Session.open(SCENES / "building.toml")
    ui = UI(session=ses)
    try:
        v = free_vertex(ses, plane=12)
        ui.view.cmd.sel.picked = v
        pos = ui.builder.positions.copy()
        pos[v] = complex(*COLUMN)             # as drawn there
        with pytest.raises(StvizError, match=r"the pin of individual \S+ at frame 60 lies outside the "
                                             r"walkable area"):
            ui.view.cmd.toggle_pin(pos)
        assert v not in ses.pinned() and not ses.can_undo
        ui.view._run(ui.view.cmd.toggle_pin, ui.builder.positions)      # where it is: inside
        assert v in ses.pinned() and ui.view.message == "pinned 1"
    finally:
        ui.close()
