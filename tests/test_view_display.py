"""stviz.view.display: what the window draws after an update or a rebuild is
the session's positions (or the postprocess result when it is up to date);
the markers are the session's pins, drags and selection; the display toggles
never leave nothing shown; colours cycle; help toggles."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from stviz.app.session import Session  # noqa: E402
from stviz.view.display import COLOURS, Display  # noqa: E402

from test_view import UI  # noqa: E402
from test_view_ops import two_groups  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def ui():
    u = UI()
    yield u
    u.close()


def _drawn_xy(ui):
    p = ui.drawn("vertices")
    return p[:, 0] + 1j * p[:, 1]


def test_the_view_is_a_display(ui):
    assert isinstance(ui.view, Display)


def test_after_a_command_the_drawn_vertices_are_the_sessions_positions(ui):
    v = ui.graph.V // 2
    ui.view.cmd.sel.picked = v
    moved = ui.session.positions.copy()
    moved[v] += 1.0 - 0.5j
    ui.view._run(ui.view.cmd.toggle_pin, moved)
    assert np.allclose(_drawn_xy(ui), ui.session.positions, atol=1e-9)
    assert abs(_drawn_xy(ui)[v] - moved[v]) < 1e-6


def test_a_rebuild_draws_the_new_graph_keeps_the_time_and_clears_the_selection(ui):
    w = ui.view
    w.step_time(3)
    t, old = w.builder.time, w.builder
    w.cmd.sel.vertices = {0, 1}
    w.cmd.duplicate_clip()                         # a new graph, twice the vertices
    w._rebuild()
    assert w.builder is not old and w.builder.graph is ui.session.graph
    ui.builder = w.builder
    assert len(_drawn_xy(ui)) == ui.session.graph.V == 2 * old.graph.V
    assert np.allclose(_drawn_xy(ui), ui.session.positions, atol=1e-9)
    assert w.builder.time == pytest.approx(t) and w.selection == set()
    rep = w._slider.GetRepresentation()
    assert rep.GetValue() == pytest.approx(t)
    assert w.picker.GetPickList().IsItemPresent(w.builder.actors["vertices"])


def test_the_markers_are_the_sessions_constraints_and_the_selection(ui):
    w, ses = ui.view, ui.session
    ses.set_constraints([("pin", 0, None), ("pin", 5, None), ("drag", 7, (1.0, 1.0))])
    w.cmd.sel.vertices = {1, 2, 3}
    w.cmd.sel.picked = 2
    w.builder.update(w.shown_positions())
    w._refresh()
    xyz = ui.builder.xyz(ses.positions)
    for name, vs in (("pinned", [0, 5]), ("dragged", [7]), ("selected", [1, 2, 3]), ("picked", [2])):
        np.testing.assert_allclose(ui.drawn(name), xyz[vs], atol=1e-9)


def test_shown_positions_are_the_postprocess_result_while_it_is_up_to_date():
    u = UI(session=Session.for_motion(two_groups(), threshold=0.5))
    try:
        w, ses = u.view, u.session
        assert np.array_equal(w.shown_positions(), ses.positions)
        ses.run_postprocess("collisions")
        post = ses.post_positions()
        assert post is not None and not np.allclose(post, ses.positions)
        assert np.array_equal(w.shown_positions(), post)
        ses.set_constraints([("pin", 0, None)])          # stale now: the solve again
        assert np.array_equal(w.shown_positions(), ses.positions)
    finally:
        u.close()


def test_o_and_e_toggle_the_tubes_and_never_hide_both(ui):
    w = ui.view
    opts = w.builder.options
    assert opts.show == "both"
    w._toggle_show("original")
    assert opts.show == "edited" and w.message == "trajectories: edited"
    w._toggle_show("edited")                           # the only one shown: the other instead
    assert opts.show == "original"
    w._toggle_show("edited")
    assert opts.show == "both"


def test_toggles_colours_cameras_and_help(ui):
    w = ui.view
    was = w.builder.options.edges
    w._toggle("edges")
    assert w.builder.options.edges is (not was) and w.message == f"edges: {'on' if not was else 'off'}"
    seen = []
    for _ in COLOURS:
        w.cycle_colour()
        seen.append(w.builder.options.colour)
    assert sorted(seen) == sorted(COLOURS) and seen[-1] == "individual"
    cam = ui.ren.GetActiveCamera()
    iso = cam.GetPosition()
    w.set_camera("top")
    assert w.message == "camera: top" and cam.GetPosition() != iso
    w.reset_view()
    assert cam.GetPosition() == pytest.approx(iso)
    assert not w.overlays.help.GetVisibility()
    w.toggle_help()
    assert w.overlays.help.GetVisibility() and not w.overlays.hint.GetVisibility()
    assert w.render_s >= 0
