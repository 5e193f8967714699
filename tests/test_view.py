"""The interactive editor, driven by real interactor events on an off-screen window."""

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402
from vtkmodules.vtkRenderingCore import vtkCoordinate  # noqa: E402

from solver import Editor, StvizError  # noqa: E402
from solver.io import write_csv  # noqa: E402
from solver.dev.synth import marching_group  # noqa: E402
from stviz.spacetime import SpaceTimeBuilder  # noqa: E402
from stviz.session import Session  # noqa: E402
from stviz.view import EditorView  # noqa: E402

SIZE = (400, 300)


pytestmark = pytest.mark.usefixtures("rendering")


def small_motion():
    # 6 individuals, 7 planes (sampled every 10 frames at 10 fps)
    return marching_group(6, 61, fps=10, path="s", spacing=2.0, jitter=0.05, seed=1)


class UI:
    """An editor view on an off-screen window, and the events a user makes."""

    def __init__(self, session=None, motion=None):
        self.session = session or Session.for_motion(motion or small_motion())
        self.graph = self.session.graph
        self.plotter = pv.Plotter(off_screen=True, window_size=list(SIZE))
        self.plotter.disable_anti_aliasing()
        self.builder = SpaceTimeBuilder(self.plotter, self.graph, self.editor.positions)
        self.builder.camera("iso")
        self.view = EditorView(self.plotter, self.builder, self.session)
        self.plotter.show(auto_close=False)
        self.iren = self.plotter.iren.interactor
        self.ren = self.plotter.renderer

    @property
    def editor(self):
        return self.session.editor

    def close(self):
        self.plotter.close()

    # measured from the camera, not from the view's code
    def display(self, v):
        p = self.points()[v]
        self.ren.SetWorldPoint(p[0], p[1], p[2], 1.0)
        self.ren.WorldToDisplay()
        return np.array(self.ren.GetDisplayPoint()[:2])

    def drawn(self, name="vertices"):
        """Points of what the actor `name` draws (its mapper's input)."""
        data = self.builder.actors[name].GetMapper().GetInput()
        return vtk_to_numpy(data.GetPoints().GetData()).astype(float)

    def points(self):
        return self.drawn("vertices")

    def xy(self):
        p = self.points()
        return p[:, 0] + 1j * p[:, 1]

    def ray_plane(self, x, y, z):
        """Where the mouse ray through display (x, y) meets the plane at height z,
        from vtkCoordinate (display -> world at the near and far clipping depths)."""
        c = vtkCoordinate()
        c.SetCoordinateSystemToDisplay()
        ends = []
        for depth in (0.0, 1.0):
            c.SetValue(float(x), float(y), depth)
            ends.append(np.array(c.GetComputedWorldValue(self.ren)))
        a, b = ends
        s = (z - a[2]) / (b[2] - a[2])
        return a + s * (b - a)

    def isolated_vertices(self, min_px=12):
        """Vertices at least `min_px` pixels from every other vertex on screen."""
        d = np.array([self.display(v) for v in range(self.graph.V)])
        dist = np.linalg.norm(d[:, None] - d[None], axis=2)
        np.fill_diagonal(dist, np.inf)
        inside = (d[:, 0] > 30) & (d[:, 0] < SIZE[0] - 30) & (d[:, 1] > 40) & (d[:, 1] < SIZE[1] - 30)
        return [int(v) for v in np.nonzero((dist.min(axis=1) > min_px) & inside)[0]]

    # events
    def event(self, name, x, y, shift=False, ctrl=False):
        self.iren.SetEventInformation(int(x), int(y), int(ctrl), int(shift))
        self.iren.InvokeEvent(name)

    def press(self, x, y, **kw):
        self.event("LeftButtonPressEvent", x, y, **kw)

    def move(self, x, y, **kw):
        self.event("MouseMoveEvent", x, y, **kw)

    def release(self, x, y, **kw):
        self.event("LeftButtonReleaseEvent", x, y, **kw)

    def key(self, sym):
        self.iren.SetKeySym(sym)
        self.iren.InvokeEvent("KeyPressEvent")

    def drag(self, v, dx, dy, steps=3):
        x, y = np.round(self.display(v)).astype(int)
        self.press(x, y)
        for k in range(1, steps + 1):
            self.move(x + dx * k // steps, y + dy * k // steps)
        self.release(x + dx, y + dy)
        return x + dx, y + dy


@pytest.fixture
def ui():
    u = UI()
    yield u
    u.close()


def test_click_picks_the_vertex_under_the_mouse(ui):
    vs = ui.isolated_vertices()
    assert len(vs) >= 5
    for v in vs[:: max(1, len(vs) // 5)]:
        x, y = np.round(ui.display(v)).astype(int)
        ui.press(x, y)
        ui.release(x, y)
        assert ui.view.picked == v
        g = ui.graph
        info = ui.view.overlays.text
        assert f"individual {g.ids[g.vagent[v]]}" in info and f"plane {g.vsample[v] + 1} of {g.T}" in info
    assert ui.editor.fixed == {}                      # a click is not an edit
    assert len(ui.drawn("picked")) == 1


def test_drag_moves_the_vertex_in_its_plane_to_the_mouse_ray(ui):
    g = ui.graph
    v = ui.isolated_vertices()[0]
    z_before = ui.points()[:, 2].copy()
    x, y = ui.drag(v, 30, 12)
    assert ui.view.picked == v
    assert ui.editor.kind == {v: "drag"}
    hit = ui.ray_plane(x, y, z_before[v])
    target = ui.editor.fixed[v]
    assert abs(target - complex(hit[0], hit[1])) < 1e-6
    p = ui.points()
    np.testing.assert_array_equal(p[:, 2], z_before)           # every vertex stays in its plane
    assert abs(complex(p[v, 0], p[v, 1]) - target) < 1e-9
    # the vertex is drawn under the mouse
    assert np.max(np.abs(ui.display(v) - (x, y))) < 1e-6
    # the others moved as the solver says: the mesh is the editor's solution, which
    # is what a fresh editor with the same constraint gives
    np.testing.assert_allclose(p[:, 0] + 1j * p[:, 1], ui.editor.positions, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ui.drawn("formation_edges"), p)   # the edges follow
    fresh = Editor(g)
    fresh.drag(g.ids[g.vagent[v]], int(g.vsample[v]), (target.real, target.imag))
    fresh.solve()
    np.testing.assert_allclose(ui.editor.positions, fresh.positions, rtol=0, atol=1e-9)
    moved = np.abs(ui.editor.positions - g.pos)
    assert moved[v] > 0.1 and np.sum(moved > 1e-3) > g.V // 2
    # full-quality drawing is back, and the tubes follow the solution
    assert not ui.builder._interactive
    tube = ui.builder._tubes["edited"].GetOutput()
    tb = np.array(tube.GetBounds())
    assert tb[0] <= p[:, 0].min() and tb[1] >= p[:, 0].max()


def test_drag_session_factors_once_per_gesture(ui):
    v = ui.isolated_vertices()[0]
    x, y = np.round(ui.display(v)).astype(int)
    ui.press(x, y)
    refactored = []
    for k in range(1, 6):
        ui.move(x + 5 * k, y + 2 * k)
        refactored.append(ui.view.timing["refactored"])
        assert ui.builder._interactive                   # cheap drawing while dragging
    ui.release(x + 25, y + 10)
    assert refactored == [True, False, False, False, False]


def test_pin_key_pins_the_picked_vertex_and_toggles_back(ui):
    v = ui.isolated_vertices()[1]
    x, y = np.round(ui.display(v)).astype(int)
    ui.press(x, y)
    ui.release(x, y)
    ui.key("p")
    assert ui.editor.kind == {v: "pin"}
    assert ui.editor.fixed[v] == ui.graph.pos[v]
    np.testing.assert_array_equal(ui.drawn("pinned"), ui.points()[[v]])
    ui.key("p")
    assert ui.editor.fixed == {}
    assert len(ui.drawn("pinned")) == 0


def test_undo_restores_the_previous_state_exactly(ui):
    a, b = ui.isolated_vertices()[:2]
    xa, ya = np.round(ui.display(a)).astype(int)
    ui.press(xa, ya)
    ui.release(xa, ya)
    ui.key("p")                                        # gesture 1: pin a
    before = (dict(ui.editor.fixed), dict(ui.editor.kind), ui.editor.positions.copy(), ui.points())
    ui.drag(b, -25, 15)                                # gesture 2: drag b
    after = (dict(ui.editor.fixed), dict(ui.editor.kind), ui.editor.positions.copy(), ui.points())
    assert after[1] == {a: "pin", b: "drag"}
    ui.key("z")
    assert ui.editor.fixed == before[0] and ui.editor.kind == before[1]
    np.testing.assert_array_equal(ui.editor.positions, before[2])
    np.testing.assert_array_equal(ui.points(), before[3])
    ui.key("y")
    assert ui.editor.fixed == after[0] and ui.editor.kind == after[1]
    np.testing.assert_allclose(ui.points(), after[3], rtol=0, atol=1e-12)
    ui.key("z")
    ui.key("z")                                        # the pin too
    assert ui.editor.fixed == {}
    np.testing.assert_array_equal(ui.editor.positions, ui.graph.pos)
    ui.key("z")                                        # nothing left: no change
    assert ui.editor.fixed == {} and "nothing to undo" in ui.view.message


def test_redragging_a_vertex_is_one_undo_step(ui):
    v = ui.isolated_vertices()[0]
    ui.drag(v, 20, 0)
    first = ui.editor.fixed[v]
    ui.drag(v, 0, 0)       # press on its new place and move back a little
    x, y = np.round(ui.display(v)).astype(int)
    ui.press(x, y)
    ui.move(x + 10, y + 10)
    ui.release(x + 10, y + 10)
    ui.key("z")
    assert ui.editor.fixed[v] == first


def test_selection_drags_together_by_one_offset(ui):
    g = ui.graph
    vs = ui.isolated_vertices()
    a, b, c = vs[0], vs[1], vs[2]
    for v in (a, b):                                   # shift-click a and b
        x, y = np.round(ui.display(v)).astype(int)
        ui.press(x, y, shift=True)
        ui.release(x, y, shift=True)
    assert ui.view.selection == {a, b}
    base = ui.editor.positions.copy()
    x, y = ui.drag(a, 24, -18)
    assert ui.editor.kind == {a: "drag", b: "drag"}
    hit = ui.ray_plane(x, y, ui.builder.z[a])
    off = complex(hit[0], hit[1]) - base[a]
    assert abs(ui.editor.fixed[a] - complex(hit[0], hit[1])) < 1e-6
    assert abs(ui.editor.fixed[b] - (base[b] + off)) < 1e-6
    assert c not in ui.editor.fixed
    ui.key("z")                                        # one gesture, one undo
    assert ui.editor.fixed == {}
    # shift-click again removes from the selection
    x, y = np.round(ui.display(b)).astype(int)
    ui.press(x, y, shift=True)
    ui.release(x, y, shift=True)
    assert ui.view.selection == {a}
    assert len(g.ids) == g.N


def test_box_select_takes_the_vertices_inside_the_rubber_band(ui):
    d = np.array([ui.display(v) for v in range(ui.graph.V)])
    cx, cy = np.median(d, axis=0)
    x0, y0, x1, y1 = int(cx - 40), int(cy - 30), int(cx + 40), int(cy + 30)
    # start the band on empty space
    assert ui.view.pick(x0, y0) is None
    ui.press(x0, y0, shift=True)
    ui.move((x0 + x1) // 2, (y0 + y1) // 2, shift=True)
    assert ui.view.overlays.band_actor.GetVisibility()
    ui.move(x1, y1, shift=True)
    ui.release(x1, y1, shift=True)
    assert not ui.view.overlays.band_actor.GetVisibility()
    inside = {v for v in range(ui.graph.V)
              if x0 + 1 < d[v, 0] < x1 - 1 and y0 + 1 < d[v, 1] < y1 - 1}
    border = {v for v in range(ui.graph.V)
              if x0 - 1 <= d[v, 0] <= x1 + 1 and y0 - 1 <= d[v, 1] <= y1 + 1}
    assert len(inside) >= 3
    assert inside <= ui.view.selection <= border
    ui.key("p")                                        # pin the set
    assert set(ui.editor.kind) == ui.view.selection
    assert set(ui.editor.kind.values()) == {"pin"}
    ui.key("Escape")
    assert ui.view.selection == set()


def test_press_on_empty_space_turns_the_camera(ui):
    cam = ui.ren.GetActiveCamera()
    before = np.array(cam.GetPosition())
    x, y = 20, 20
    assert ui.view.pick(x, y) is None
    ui.press(x, y)
    ui.move(x + 40, y + 10)
    ui.release(x + 40, y + 10)
    assert np.linalg.norm(np.array(cam.GetPosition()) - before) > 1e-3
    assert ui.editor.fixed == {}
    ui.key("r")                                        # reset view
    np.testing.assert_allclose(cam.GetPosition(), before, rtol=1e-9, atol=1e-9)


def test_keys_step_time_toggle_layers_and_help(ui):
    s = ui.builder.sample
    ui.key("bracketright")
    assert ui.builder.sample == s + 1
    assert np.allclose(ui.drawn("highlight")[:, 2], ui.builder.sample_z[s + 1])
    glyphs = ui.builder.meshes["glyph_points"].points
    assert len(glyphs) == np.sum(ui.graph.vid[s + 1] >= 0)
    assert ui.view._slider.GetRepresentation().GetValue() == pytest.approx(ui.graph.times[s + 1])
    ui.key("bracketleft")
    assert ui.builder.sample == s
    ui.key("g")
    assert not ui.builder.actors["formation_edges"].GetVisibility()
    ui.key("o")
    assert ui.builder.options.show == "edited" and not ui.builder.actors["original"].GetVisibility()
    ui.key("e")                                        # hiding the other too shows the first again
    assert ui.builder.options.show == "original"
    assert not ui.view.overlays.help.GetVisibility()
    ui.key("h")
    assert ui.view.overlays.help.GetVisibility()


def test_save_writes_a_scene_of_its_own_and_never_the_source(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    src = tmp_path / "group.csv"
    write_csv(small_motion(), src)
    data = src.read_bytes()
    session = Session.open(src, fps=10)
    u = UI(session)
    try:
        v = u.isolated_vertices()[0]
        u.drag(v, 20, 10)
        u.key("s")
        saved = tmp_path / "group.scene.toml"
        assert saved.exists() and "saved" in u.view.message
        assert src.read_bytes() == data                # the source is untouched
        again = Session.open(src, fps=10)              # reopening continues the edits
        assert again.editor.fixed == session.editor.fixed
        np.testing.assert_allclose(again.editor.positions, session.editor.positions, atol=0)
        with pytest.raises(StvizError, match="refusing"):
            session.save(src)
    finally:
        u.close()


def test_a_large_crowd_draws_a_subset_while_dragging_and_all_on_release():
    from stviz.spacetime import LOD_INDIVIDUALS, TUBES_UP_TO
    m = marching_group(320, 601, fps=10, path="s", spacing=1.0)   # 61 planes: every 3rd kept
    u = UI(Session.for_motion(m))
    try:
        g, sc = u.graph, u.builder
        assert g.N > TUBES_UP_TO > LOD_INDIVIDUALS
        full = sc.actors["edited"].GetMapper().GetInput().GetNumberOfLines()
        assert full == g.N and sc.actors["edited"].GetMapper() is sc._line_mappers["edited"]
        v = int(g.vid[-1, 7])
        sc.set_interactive(True, planes={int(g.vsample[v])}, individuals={7})
        drawn = sc.actors["edited"].GetMapper().GetInput().GetNumberOfLines()
        assert drawn <= LOD_INDIVIDUALS + 1 and drawn < g.N
        shown = sc.actors["vertices"].GetMapper().GetInput().GetNumberOfVerts()
        assert shown < g.V
        sc.set_interactive(False)
        assert sc.actors["edited"].GetMapper().GetInput().GetNumberOfLines() == g.N
        assert sc.actors["vertices"].GetMapper().GetInput().GetNumberOfVerts() == g.V
    finally:
        u.close()


def test_a_drag_on_a_large_graph_previews_then_shows_the_exact_solve(monkeypatch):
    """Beyond the direct limit (lowered here so the graph is small): the window
    shows the subspace preview while dragging, and after the release the exact
    solve, computed in a worker thread, replaces it."""
    import solver.editor as E
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    m = marching_group(40, 601, fps=10, path="s", spacing=1.5)       # 40 x 61 = 2440 vertices
    ses = Session.for_motion(m)
    g = ses.graph
    ses.set_constraints([("pin", int(v), None) for v in g.vid[0][g.vid[0] >= 0][:6]])
    u = UI(ses)
    try:
        v = int(g.vid[-1, 20])
        x, y = np.round(u.display(v)).astype(int)
        u.press(x, y)
        states = []
        for k in range(1, 5):
            u.move(x + 6 * k, y - 4 * k)
            states.append(u.view.timing.get("state"))
        assert states == ["preview"] * 4
        u.release(x + 24, y - 16)
        assert u.view.wait_exact()
        assert ses.editor.stats["state"] == "exact"
        fresh = Editor(g)
        for w, t in ses.editor.fixed.items():
            if ses.editor.kind[w] == "pin":
                fresh.pin(g.ids[g.vagent[w]], int(g.vsample[w]), at=(t.real, t.imag))
            else:
                fresh.drag(g.ids[g.vagent[w]], int(g.vsample[w]), (t.real, t.imag))
        fresh.solve()
        np.testing.assert_allclose(ses.editor.positions, fresh.positions, rtol=0, atol=1e-7)
        np.testing.assert_allclose(u.xy(), fresh.positions, rtol=0, atol=1e-7)   # the meshes
    finally:
        u.close()
