"""stviz.view.window: EditorView's wiring on an off-screen window -- the style
takes the left button, mouse moves and VTK's character keys; the keys go to
the binding table; the picker picks the vertices only; the slider spans the
graph's times; handlers' errors become the status line; a command that
changes the graph rebuilds; the background exact solve is polled, adopted
and drawn."""
from __future__ import annotations

import io
import json
from types import SimpleNamespace

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import Cancelled, StvizError  # noqa: E402
from solver.dev.synth import marching_group  # noqa: E402
from stviz.app.session import Session  # noqa: E402
from stviz.spacetime import SpaceTimeBuilder  # noqa: E402
from stviz.view.window import EditorView, _EditStyle, _x_connection  # noqa: E402

from test_view import SIZE, UI  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def ui():
    u = UI()
    yield u
    u.close()


def test_the_style_takes_the_mouse_and_the_character_keys(ui):
    st = ui.view.style
    assert isinstance(st, _EditStyle) and ui.iren.GetInteractorStyle() is st
    for ev in ("LeftButtonPressEvent", "LeftButtonReleaseEvent", "MouseMoveEvent", "CharEvent"):
        assert st.HasObserver(ev), ev
    assert ui.iren.HasObserver("KeyPressEvent")
    cam = ui.ren.GetActiveCamera().GetPosition()
    ui.iren.SetKeyCode("3")                     # VTK's stereo toggle: swallowed
    ui.iren.InvokeEvent("CharEvent")
    assert not ui.plotter.render_window.GetStereoRender() and ui.ren.GetActiveCamera().GetPosition() == cam


def test_keys_run_their_bindings(ui):
    v = ui.isolated_vertices()[0]
    ui.view.cmd.sel.picked = v
    ui.key("p")
    assert ui.session.pinned() == [v] and ui.view.message == "pinned 1"
    ui.key("z")
    assert ui.session.pinned() == [] and ui.view.message == "undone"
    assert {"p", "z", "space", "q", "slash"} <= set(ui.view._bindings)


def test_the_picker_picks_vertices_only_and_the_slider_spans_the_times(ui):
    pl = ui.view.picker.GetPickList()
    assert pl.GetNumberOfItems() == 1 and pl.GetItemAsObject(0) is ui.builder.actors["vertices"]
    g = ui.graph
    rep = ui.view._slider.GetRepresentation()
    assert (rep.GetMinimumValue(), rep.GetMaximumValue()) == pytest.approx((g.times[0], g.times[-1]))
    assert ui.session.background is True
    assert ui.view._status_px() == min(EditorView.STATUS_PX, 0.06 * SIZE[1])


def test_without_a_slider_or_with_one_plane_there_is_none():
    ses = Session.for_motion(marching_group(3, 5, fps=10, path="s", spacing=2.0), sample_every=10)
    assert ses.graph.T == 1
    pl = pv.Plotter(off_screen=True, window_size=list(SIZE))
    try:
        b = SpaceTimeBuilder(pl, ses.graph, ses.positions)
        view = EditorView(pl, b, ses)
        assert view._slider is None
        view.step_time(1)                           # no slider to follow: no error
        assert view.builder.sample == 0
    finally:
        pl.close()


def test_errors_in_handlers_become_the_status_line(ui):
    w = ui.view

    def bad():
        raise StvizError("no such thing")

    def stopped():
        raise Cancelled("collisions: cancelled")

    w._guard(bad)
    assert w.message == "error: no such thing" and "error: no such thing" in w.overlays.text
    w._guard(stopped)
    assert w.message == "collisions: cancelled"
    ran = []
    w._busy = True
    w._guard(lambda: ran.append(1))
    w._busy = False
    assert ran == []
    with pytest.raises(ValueError):                 # not ours: not hidden
        w._guard(lambda: (_ for _ in ()).throw(ValueError("bug")))


def test_a_command_that_changes_the_graph_rebuilds_and_one_that_does_not_redraws(ui):
    w = ui.view
    old = w.builder
    w.cmd.sel.picked = 0
    w._run(w.cmd.toggle_pin, w.builder.positions)
    assert w.builder is old
    w._run(w.cmd.duplicate_clip)
    assert w.builder is not old and w.builder.graph.V == 2 * old.graph.V
    p = w.builder.meshes["vertices"].points
    assert np.allclose(p[:, 0] + 1j * p[:, 1], ui.session.positions, atol=1e-9)


def test_the_message_is_the_commands_message(ui):
    ui.view.message = "hello"
    assert ui.view.cmd.message == "hello"


def test_x_connection_is_none_without_an_x_display():
    assert _x_connection(object()) is None
    assert _x_connection(SimpleNamespace(GetGenericDisplayId=lambda: None)) is None
    assert _x_connection(SimpleNamespace(GetGenericDisplayId=lambda: "_0_p_void")) is None


def test_the_background_exact_solve_is_polled_adopted_and_drawn(monkeypatch):
    import solver.editor as E
    monkeypatch.setattr(E, "DIRECT_LIMIT", 5)          # the large-graph path on a small crowd
    u = UI()
    try:
        w, ses = u.view, u.session
        out = io.StringIO()
        w._trace = out
        v = u.isolated_vertices()[0]
        w.cmd.sel.picked = v
        moved = ses.positions.copy()
        moved[v] += 1.0
        w._run(w.cmd.toggle_pin, moved)
        assert w.exact.running and "exact solve running" in w.message
        for _ in range(600):
            if w._poll_exact():
                break
        else:
            pytest.fail("the exact solve was not adopted")
        assert ses.state == "exact" and not ses.needs_exact
        assert w.message.startswith("exact solve done in")
        p = w.builder.meshes["vertices"].points
        assert np.allclose(p[:, 0] + 1j * p[:, 1], ses.positions, atol=1e-9)
        assert abs(ses.positions[v] - moved[v]) < 1e-6
        events = [json.loads(line)["event"] for line in out.getvalue().splitlines()]
        assert events[-1] == "exact"
        assert w._poll_exact() is False                  # nothing running: nothing to do
    finally:
        u.close()
