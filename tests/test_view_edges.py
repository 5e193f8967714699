"""stviz/view/edges.py: formation edges by hand (issue 20 item 6, §3's
"users manually adjust the connectivity").

Headless (off-screen window, interactor events): `E` on two selected vertices
of one plane adds the edge when the graph lacks it and removes it when it has
it (a triangulation's edge goes to removed_edges, an added one just goes);
the slider removes every formation edge longer than L metres; both are saved
in [graph] and replayed, each one undo step; wrong selections are named.
A real window under Xvfb, driven by xdotool through iren.Start(): shift-click
two vertices, E, s, q -- the saved scene has the edge, and its replay's graph too.
"""
import numpy as np
import pytest

pytest.importorskip("pyvista")

from solver.scene.document import load_scene  # noqa: E402
from solver.scene.replay import graph_for, run_scene  # noqa: E402
from stviz.session import Session  # noqa: E402

from test_view import UI, small_motion  # noqa: E402
from test_window import SCENE, Window, xserver  # noqa: E402,F401,F811

pytestmark = pytest.mark.usefixtures("rendering")


def has_edge(g, a, b):
    e = g.formation_edges
    return bool(np.any(((e[:, 0] == a) & (e[:, 1] == b)) | ((e[:, 0] == b) & (e[:, 1] == a))))


def pairs(g, s, joined):
    pl = g.plane(s)
    return [(int(a), int(b)) for a in pl for b in pl if a < b and has_edge(g, a, b) == joined]


@pytest.fixture
def scene(tmp_path):
    from solver.io import write_csv
    write_csv(small_motion(), tmp_path / "group.csv")
    p = tmp_path / "scene.toml"
    p.write_text(SCENE)
    return p


@pytest.fixture
def ui(scene):
    u = UI(session=Session.open(scene))
    yield u
    u.close()


def test_E_adds_and_removes_a_formation_edge_saved_and_replayed(ui, scene):
    g = ui.session.graph
    ses = ui.session
    a, b = pairs(g, 3, joined=False)[0]
    n0 = len(g.formation_edges)
    ui.view.cmd.sel.vertices = {a, b}
    ui.key("E")
    g = ui.session.graph                                       # the graph was rebuilt
    assert has_edge(g, a, b) and len(g.formation_edges) == n0 + 1
    ids = [g.ids[g.vagent[a]], g.ids[g.vagent[b]]]
    assert ses.graph_options["added_edges"] == [[*ids, 3]]
    ses.save()
    s = load_scene(scene)
    assert s.graph["added_edges"] == [[*ids, 3]]
    assert "# the first plane held" in scene.read_text()          # the file's comments kept
    assert has_edge(run_scene(s).stage.graph, a, b)                # replayed
    # E again takes it away, and the file forgets it
    ui.view.cmd.sel.vertices = {a, b}
    ui.key("E")
    assert not has_edge(ui.session.graph, a, b) and "added_edges" not in ses.graph_options
    ses.save()
    assert "added_edges" not in load_scene(scene).graph
    # a triangulation's edge goes to removed_edges
    c, d = pairs(ui.session.graph, 5, joined=True)[0]
    ui.view.cmd.sel.vertices = {c, d}
    ui.key("E")
    g = ui.session.graph
    assert not has_edge(g, c, d)
    assert ses.graph_options["removed_edges"] == [[g.ids[g.vagent[c]], g.ids[g.vagent[d]], 5]]
    ses.undo()
    assert has_edge(ui.session.graph, c, d) and "removed_edges" not in ses.graph_options


@pytest.mark.parametrize("how,why", [("one", "select two vertices"), ("planes", "one plane"),
                                     ("three", "select two vertices")])
def test_E_names_a_wrong_selection(ui, how, why):
    g = ui.session.graph
    n0, before = len(g.formation_edges), dict(ui.session.graph_options)
    ui.view.cmd.sel.vertices = {"one": {0}, "planes": {int(g.plane(1)[0]), int(g.plane(2)[1])},
                                "three": set(map(int, g.plane(2)[:3]))}[how]
    ui.key("E")
    assert why in ui.view.message and ui.view.message.startswith("error")
    assert len(ui.session.graph.formation_edges) == n0 and ui.session.graph_options == before


def test_the_slider_prunes_long_edges_saved_and_replayed(ui, scene):
    g = ui.session.graph
    e = g.formation_edges
    length = np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]])
    L = float(np.median(length))
    rep = ui.view._prune_slider.GetRepresentation()
    rep.SetValue(L)
    ui.view._prune_slider.InvokeEvent("EndInteractionEvent")
    g = ui.session.graph
    e = g.formation_edges
    assert len(e) == int((length <= L).sum())
    assert np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]]).max() <= L
    assert ui.session.graph_options["prune_length"] == pytest.approx(L)
    ui.session.save()
    s = load_scene(scene)
    assert s.graph["prune_length"] == pytest.approx(L)
    assert len(run_scene(s).stage.graph.formation_edges) == len(e)
    # the top of the slider keeps every edge again
    rep.SetValue(rep.GetMaximumValue())
    ui.view._prune_slider.InvokeEvent("EndInteractionEvent")
    assert len(ui.session.graph.formation_edges) == len(length) and "prune_length" not in ui.session.graph_options


def test_a_real_window_adds_an_edge_and_saves_it(xserver, scene, tmp_path):
    s0 = load_scene(scene)
    g0 = graph_for(s0, s0.timeline().motion())
    w = Window(xserver, scene, tmp_path)
    try:
        probe = {int(k): xy for k, xy in w.ready["probe"].items()}
        # two vertices of the first plane (pinned: all in the probe) with no edge between
        cand = [(a, b) for a, b in pairs(g0, 0, joined=False) if a in probe and b in probe]
        assert cand, "no unjoined pair of probed vertices in the first plane"
        a, b = cand[0]
        for v in (a, b):
            n = len([r for r in w.lines() if r["event"] == "press"])
            x, y = probe[v]
            w.xdo("mousemove", x, y)
            w.xdo("keydown", "shift")
            w.xdo("click", 1)
            w.xdo("keyup", "shift")
            w.wait_for("press", n + 1)
        w.key("E")
        edge = w.wait_for("edge")
        assert edge["edges"] == len(g0.formation_edges) + 1
        assert edge["options"]["added_edges"] == [[g0.ids[g0.vagent[a]], g0.ids[g0.vagent[b]], 0]]
        shot = w.screen()
        w.key("s")
        w.key("q")
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
    from PIL import Image
    Image.fromarray(shot).save(tmp_path / "edge.png")
    s = load_scene(scene)
    assert s.graph["added_edges"] == [[g0.ids[g0.vagent[a]], g0.ids[g0.vagent[b]], 0]]
    g = run_scene(s).stage.graph
    assert has_edge(g, a, b) and len(g.formation_edges) == len(g0.formation_edges) + 1


@pytest.mark.parametrize("bad", ["-2.0", "0", "nan", '"far"'])
def test_a_bad_prune_length_in_a_file_is_named(scene, bad):
    from solver.errors import StvizError
    scene.write_text(scene.read_text().replace("[[constraints]]", f"[graph]\nprune_length = {bad}\n\n"
                                               "[[constraints]]", 1))
    with pytest.raises(StvizError, match=r"\[graph\] prune_length"):
        load_scene(scene)
