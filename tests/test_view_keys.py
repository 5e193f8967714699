"""Every key the help ('h') lists does what it says, driven by real VTK interactor
key events on an off-screen window (issue 12: no key without a test)."""
import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.io import write_csv  # noqa: E402
from stviz.session import Session  # noqa: E402
from stviz.view import HELP  # noqa: E402

from test_view import UI  # noqa: E402
from test_view_ops import TWO_CLIPS, two_groups  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")

# the key names of HELP as VTK's key symbols
SYMS = {"[": "bracketleft", "]": "bracketright", "space": "space", "+": "plus", "-": "minus",
        "/": "slash", "Esc": "Escape", ",": "comma", ".": "period", "<": "less", ">": "greater"}
HELP_KEYS = ["p", "x", "i", "l", "/", "z", "y", "s", "q", "Esc", "[", "]", "space", "+", "-",
             "1", "2", "3", "4", "5", "o", "e", "g", "t", "f", "C", "r", "h",
             "k", "K", "d", "m", "j", "c", "w", "E", "n", ",", ".", "<", ">"]


def test_the_help_lists_every_bound_key_and_nothing_else():
    for k in HELP_KEYS:
        assert f"{k} " in HELP or f"{k}  " in HELP or f" {k}" in HELP, k
    ui = UI()
    try:
        bound = set(ui.view._bindings) | {"Escape"}
        assert {SYMS.get(k, k) for k in HELP_KEYS} <= bound
        # pyvista's own keys are gone: 'b' (box), 'v' (view) do nothing
        cam = np.array(ui.ren.GetActiveCamera().GetPosition())
        for k in ("b", "v"):
            ui.key(k)
        np.testing.assert_array_equal(ui.ren.GetActiveCamera().GetPosition(), cam)
    finally:
        ui.close()


@pytest.fixture
def ui(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_csv(two_groups(), tmp_path / "groups.csv")
    (tmp_path / "scene.toml").write_text(TWO_CLIPS.format(threshold=0.5))
    u = UI(Session.open(tmp_path / "scene.toml"))
    yield u
    u.close()


@pytest.fixture
def ui1():
    u = UI()
    yield u
    u.close()


def _pick(ui):
    v = ui.isolated_vertices()[0]
    x, y = np.round(ui.display(v)).astype(int)
    ui.press(x, y)
    ui.release(x, y)
    return v


def test_camera_keys_give_different_cameras_and_r_resets(ui):
    cams = {}
    for k in "12345":
        ui.key(k)
        c = ui.ren.GetActiveCamera()
        cams[k] = (tuple(np.round(c.GetPosition(), 6)), bool(c.GetParallelProjection()),
                   ui.builder.preset)
    assert len({v[0] for v in cams.values()} | set()) >= 4          # iso, top, side differ
    assert [cams[k][2] for k in "12345"] == ["iso", "top", "side", "slice", "plan"]
    assert not cams["1"][1] and all(cams[k][1] for k in "2345")       # top, side ... orthographic
    assert ui.builder.actors["discs"].GetVisibility() and not ui.builder.actors["vertices"].GetVisibility()
    ui.key("r")
    assert ui.builder.preset == "iso" and tuple(np.round(ui.ren.GetActiveCamera().GetPosition(), 6)) \
        == cams["1"][0]


def test_a_drag_in_the_top_view_moves_the_vertex_in_its_plane(ui1):
    ui = ui1
    ui.key("2")
    v = ui.isolated_vertices()[0]
    z = ui.points()[v, 2]
    x, y = ui.drag(v, 20, 15)
    hit = ui.ray_plane(x, y, z)
    assert abs(ui.editor.fixed[v] - complex(hit[0], hit[1])) < 1e-6
    assert ui.points()[v, 2] == z


def test_space_plays_and_speed_keys_change_the_rate(ui):
    t0 = ui.builder.time
    ui.key("plus")
    assert ui.view._speed == 2.0
    ui.key("minus")
    ui.key("minus")
    assert ui.view._speed == 0.5
    ui.key("space")
    assert ui.view._playing
    ui.view.play_step(1.0)                        # what the timer does with 1 s of wall time
    assert ui.builder.time == pytest.approx(t0 + 0.5)
    ui.key("space")
    assert not ui.view._playing


def test_fade_and_colour_keys(ui):
    fe = ui.builder.meshes["formation_edges"].point_data["rgba"]
    faded = fe[:, 3].copy()
    assert faded.min() < 255                      # planes away from the moment are fainter
    ui.key("f")
    assert (ui.builder.meshes["formation_edges"].point_data["rgba"][:, 3] == 255).all()
    rgb = ui.builder.meshes["vertices"].point_data["rgb"].copy()
    ui.key("C")
    assert ui.builder.options.colour == "group"
    ui.key("C")
    assert ui.builder.options.colour == "clip"
    clip_rgb = ui.builder.meshes["vertices"].point_data["rgb"]
    assert len({tuple(c) for c in clip_rgb}) == 2 and not np.array_equal(rgb, clip_rgb)


def test_find_by_id_selects_and_highlights_the_individual(ui):
    ui.key("slash")
    ui.iren.SetKeyCode("4")
    ui.key("4")
    ui.iren.SetKeyCode("\r")
    ui.key("Return")
    g = ui.graph
    n = [i for i, a in enumerate(g.ids) if str(a) == "4"][0]
    assert ui.view.selection == set(g.vid[:, n][g.vid[:, n] >= 0].tolist())
    assert ui.view.picked in ui.view.selection and "individual 4" in ui.view.message


def test_x_releases_and_t_hides_planes(ui1):
    ui = ui1
    v = _pick(ui)
    ui.key("p")
    assert v in ui.editor.fixed
    ui.key("x")
    assert v not in ui.editor.fixed
    ui.key("t")
    assert not ui.builder.actors["planes"].GetVisibility()


def test_escape_clears_the_selection_then_quits(ui1):
    ui = ui1
    _pick(ui)
    ui.key("Escape")
    assert ui.view.picked is None and not ui.view.closed
    ui.key("Escape")
    assert ui.view.closed


def test_hovering_a_vertex_names_it(ui1):
    ui = ui1
    v = ui.isolated_vertices()[0]
    x, y = np.round(ui.display(v)).astype(int)
    ui.move(x, y)
    g = ui.graph
    info = ui.view.overlays.info
    assert f"under the mouse: individual {g.ids[g.vagent[v]]}" in ui.view.overlays.text


def test_l_selects_the_picked_vertexs_plane(ui1):
    ui = ui1
    v = _pick(ui)
    ui.key("l")
    g = ui.graph
    plane = g.vid[g.vsample[v]]
    assert ui.view.selection == set(plane[plane >= 0].tolist())
    assert f"{len(ui.view.selection)} selected" in ui.view.message
