"""stviz/view/pathtool.py: the window's path tool, driven by interactor events on
an off-screen window -- 'a', clicks on the plane shown, Backspace, Enter, Esc;
the layer's paths drawn with their handles, a handle dragged re-solves; and
its no-VTK parts (who follows, the entry a drawing makes)."""
import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.dev.synth import marching_group  # noqa: E402
from solver.io import write_csv  # noqa: E402
from solver.scene.path import Curve  # noqa: E402
from stviz.session import Session  # noqa: E402
from stviz.view import HELP  # noqa: E402
from stviz.view.commands import Selection  # noqa: E402
from stviz.view.pathtool import followers, last_common_plane, moved_entry, path_entry  # noqa: E402

from test_view import UI  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")

SCENE = """
[scene]
name = "path tool"
sample_every = 10

[[clips]]
name = "crowd"
source = "g.csv"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
frame = 0
"""
CLICKS = [(2.6, 0.0), (6.0, 1.5), (10.0, 1.5), (14.0, 0.0)]


@pytest.fixture
def session(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_csv(marching_group(6, 121, fps=10, spacing=1.0, columns=3), tmp_path / "g.csv")
    (tmp_path / "s.toml").write_text(SCENE)
    return Session.open(tmp_path / "s.toml")


@pytest.fixture
def ui(session):
    u = UI(session)
    yield u
    u.close()


def px(ui, x, y, z):
    ui.ren.SetWorldPoint(x, y, z, 1.0)
    ui.ren.WorldToDisplay()
    return np.round(ui.ren.GetDisplayPoint()[:2]).astype(int)


def click(ui, x, y):
    ui.press(x, y)
    ui.release(x, y)


def draw(ui, clicks=CLICKS, planes=2):
    ui.key("5")                                   # the plan view
    for _ in range(ui.graph.T):                   # to the first plane ...
        ui.key("bracketleft")
    for _ in range(planes):                       # ... and on
        ui.key("bracketright")
    ui.key("a")
    z = ui.view._draft["z"]
    for x, y in clicks:
        click(ui, *px(ui, x, y, z))
    return z


def test_the_help_lists_the_path_key():
    assert "a  path:" in HELP and "Enter ends" in HELP and "handle" in HELP


def test_clicks_draw_a_path_the_crowd_follows(ui):
    z = draw(ui)
    d = ui.view._draft
    assert d["sample"] == 2 and len(d["points"]) == 4
    got = np.array(d["points"])
    assert np.abs(got - np.array([complex(*c) for c in CLICKS])).max() < 0.15   # a pixel or two
    ui.key("Return")
    assert ui.view._draft is None
    (c,) = [c for c in ui.session.layer.values() if c.kind == "path"]
    assert c.frame == 20 and c.value[0] == 120 and c.value[2] == "spline" and c.value[3] == "frames"
    g = ui.session.graph
    cen = g.to_array(ui.session.positions)[2:13].mean(axis=1)
    assert Curve(c.value[1], "spline").distance(cen[:, 0] + 1j * cen[:, 1]).max() < 1e-9
    # drawn: the curve and a handle per point, at the first plane's height
    assert ui.view.plotter.actors.get("path_handles") is not None
    h = np.asarray(ui.view.plotter.actors["path_handles"].GetMapper().GetInput().GetPoints().GetData())
    assert len(h) == 4 and np.allclose(h[:, 2], z)


def test_a_dragged_handle_moves_its_point_and_resolves_and_undo_takes_it_back(ui):
    z = draw(ui)
    ui.key("Return")
    before = ui.session.positions.copy()
    (key,) = [k for k, c in ui.session.layer.items() if c.kind == "path"]
    x, y = px(ui, 10.0, 1.5, z)
    ui.press(x, y)
    assert ui.view._handle is not None and ui.view._handle["k"] == 2
    tx, ty = px(ui, 10.0, 4.0, z)
    for k in (1, 2, 3):
        ui.move(x + (tx - x) * k // 3, y + (ty - y) * k // 3)
    ui.release(tx, ty)
    c = ui.session.layer[key]
    assert abs(c.value[1][2][1] - 4.0) < 0.15 and len(ui.session.layer) == 7
    g = ui.session.graph
    cen = g.to_array(ui.session.positions)[2:13].mean(axis=1)
    assert Curve(c.value[1], "spline").distance(cen[:, 0] + 1j * cen[:, 1]).max() < 1e-9
    assert np.abs(ui.session.positions - before).max() > 0.5
    ui.key("z")
    assert np.array_equal(ui.session.positions, before)


def test_backspace_takes_a_point_back_and_escape_drops_the_drawing(ui):
    draw(ui)
    ui.key("BackSpace")
    assert len(ui.view._draft["points"]) == 3
    n = len(ui.session.layer)
    ui.key("Escape")
    assert ui.view._draft is None and len(ui.session.layer) == n and not ui.view.closed


def test_enter_with_one_point_says_so_and_keeps_drawing(ui):
    draw(ui, clicks=CLICKS[:1])
    ui.key("Return")
    assert "click two or more points" in ui.view.message and ui.view._draft is not None
    assert not any(c.kind == "path" for c in ui.session.layer.values())


def test_enter_at_a_later_plane_ends_the_path_there(ui):
    draw(ui)
    for _ in range(5):
        ui.key("bracketright")
    ui.key("Return")
    (c,) = [c for c in ui.session.layer.values() if c.kind == "path"]
    assert (c.frame, c.value[0]) == (20, 70)


def test_who_follows(session):
    g = session.graph
    assert followers(session, Selection(), 0) == {"agent": "all"}
    assert followers(session, Selection(picked=int(g.vertex(3, 2))), 2) == {"group": "crowd"}
    sel = Selection(vertices={int(g.vertex(1, 2)), int(g.vertex(4, 2)), int(g.vertex(4, 3))})
    assert followers(session, sel, 2) == {"agent": [1, 4]}
    assert followers(session, Selection(vertices={int(g.vertex(5, 0))}), 0) == {"agent": 5}


def test_the_entry_of_a_drawing(session):
    g = session.graph
    e = path_entry(session, {"agent": [1, 4]}, 2, None, CLICKS)
    assert e["frames"] == [20, 120] and e["keep"] == "frames" and e["curve"] == "spline"
    assert last_common_plane(g, [1, 4], 2) == g.T - 1
    session.post = [{"op": "postprocess"}]
    assert path_entry(session, {"group": "crowd"}, 2, 5, CLICKS)["keep"] == "speed"
    session.add_constraint(path_entry(session, {"group": "crowd"}, 2, 5, CLICKS))
    (c,) = [c for c in session.layer.values() if c.kind == "path"]
    m = moved_entry(c, 1, (7.0, 2.0))
    assert m["points"][1] == [7.0, 2.0] and m["group"] == "crowd" and m["frames"] == [20, 50]


def test_a_clicked_handle_picks_its_path_and_x_removes_it_undoably(ui):
    z = draw(ui)
    ui.key("Return")
    with_path = ui.session.positions.copy()
    x, y = px(ui, *CLICKS[1], z)
    click(ui, x, y)                                  # a click, no drag: the path is picked
    assert ui.view._path_picked is not None and "x or Delete removes" in ui.view.message
    assert sum(c.kind == "path" for c in ui.session.layer.values()) == 1
    ui.key("x")
    assert not any(c.kind == "path" for c in ui.session.layer.values())
    assert len(ui.session.layer) == 6 and np.abs(ui.session.positions - with_path).max() > 0.5
    ui.key("z")
    assert np.array_equal(ui.session.positions, with_path)
    ui.key("x")                                      # nothing picked now: x releases nothing
    assert sum(c.kind == "path" for c in ui.session.layer.values()) == 1
