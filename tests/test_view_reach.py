"""stviz/view/reach.py: the reach in the window (issue 20 item 5), on an
off-screen window driven by interactor events.

* `n` turns the gesture's reach on: a disc in the picked vertex's plane of the
  reach's radius around the individual's original position, and a band on the
  time axis from t - seconds to t + seconds (clipped to the graph);
* `,` `.` and `<` `>` shrink and grow seconds and metres by the step, the
  drawing follows;
* a drag made with the reach on holds everything outside it (measured), and
  is saved with its reach;
* the keys change the reach of a picked pin (one undo step);
* nothing is drawn without a picked vertex or with the reach off.
"""
import numpy as np
import pytest

pytest.importorskip("pyvista")

from solver.edit.reach import Spec, held_vertices  # noqa: E402
from stviz.view.commands import DEFAULT_REACH, REACH_STEP  # noqa: E402

from stviz.session import Session  # noqa: E402
from test_view import UI  # noqa: E402
from solver.dev.synth import marching_group  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


def long_motion():
    # 8 individuals walking 40 s (planes every second): a reach of 10 s holds a lot
    return marching_group(8, 401, fps=10, path="s", spacing=2.0, jitter=0.05, seed=2)


@pytest.fixture
def ui(tmp_path):
    from solver.io import write_csv
    write_csv(long_motion(), tmp_path / "walk.csv")
    (tmp_path / "walk.toml").write_text('[scene]\nname = "walk"\nsample_every = 10\n\n'
                                        '[[clips]]\nname = "walk"\nsource = "walk.csv"\nfps = 10\n')
    u = UI(session=Session.open(tmp_path / "walk.toml"))
    yield u
    u.close()


def drawn(ui):
    return ui.view.reach_geometry()


def test_n_draws_the_disc_and_the_band_of_the_picked_vertex(ui):
    g, b = ui.graph, ui.builder
    v = int(g.plane(20)[3])
    assert not any(vis for _, vis in drawn(ui).values())
    ui.view.cmd.sel.picked = v
    ui.key("n")
    assert ui.session.reach == DEFAULT_REACH
    geo = drawn(ui)
    assert all(vis for _, vis in geo.values())
    disc = geo["reach_disc"][0]
    r = np.hypot(disc[:, 0] - g.pos[v].real, disc[:, 1] - g.pos[v].imag)
    assert abs(r.max() - DEFAULT_REACH.metres) < 1e-4 and r.min() < 1e-4
    assert np.allclose(disc[:, 2], b.z[v], atol=0.05 * b.spacing)
    band = geo["reach_band"][0]
    t = g.times[20]
    assert abs(band[:, 2].min() - b.z_of(t - 10)) < 1e-4 and abs(band[:, 2].max() - b.z_of(t + 10)) < 1e-4
    # the keys grow and shrink it, and the drawing follows
    ui.key("period")
    ui.key("less")
    assert ui.session.reach == Spec(10 * REACH_STEP, 5 / REACH_STEP)
    geo = drawn(ui)
    band, disc = geo["reach_band"][0], geo["reach_disc"][0]
    assert abs(band[:, 2].max() - b.z_of(min(t + 15, g.times[-1]))) < 1e-4
    assert abs(np.hypot(disc[:, 0] - g.pos[v].real, disc[:, 1] - g.pos[v].imag).max()
               - 5 / REACH_STEP) < 1e-4
    ui.key("comma")
    ui.key("greater")
    assert ui.session.reach == Spec(10, 5)
    ui.key("n")
    assert ui.session.reach is None and not any(vis for _, vis in drawn(ui).values())


def test_a_drag_with_the_reach_on_holds_the_rest_and_is_saved(ui, tmp_path):
    g = ui.graph
    v = int(g.plane(20)[3])
    ui.view.cmd.sel.picked = v
    ui.key("n")
    ui.key("comma")                               # 6.7 s
    x, y = np.round(ui.display(v)).astype(int)
    ui.drag(v, 30, -20)
    c = ui.session.layer[ui.session.point_key(v)]
    assert c.kind == "drag" and c.reach == Spec(10 / REACH_STEP, 5)
    held = held_vertices(g, ui.session.editor.constraints)
    assert held.sum() > g.V / 2
    assert np.abs(ui.session.positions[held] - g.pos[held]).max() <= 1e-9
    assert np.abs(ui.session.positions[v] - g.pos[v]) > 0.1
    out = ui.session.save(tmp_path / "saved.toml")
    assert "reach = {seconds = 6.66" in out.read_text()          # inline, as a person writes it
    assert Session.open(out).layer[ui.session.point_key(v)].reach == Spec(10 / REACH_STEP, 5)


def test_the_keys_change_a_picked_drags_reach_in_one_undo_step(ui):
    g = ui.graph
    ses = ui.session
    b = int(g.plane(30)[4])
    ses.end_drag({b: g.pos[b] + 1.5})                 # no reach: the whole crowd slides
    free = ses.positions.copy()
    ui.view.cmd.sel.picked = b
    ui.key("n")                                   # the drag now reaches 10 s, 5 m
    assert ses.layer[ses.point_key(b)].reach == DEFAULT_REACH
    held = held_vertices(g, ses.editor.constraints)
    assert np.abs(ses.positions[held] - g.pos[held]).max() <= 1e-9
    assert not np.array_equal(free, ses.positions)
    ses.undo()
    assert ses.layer[ses.point_key(b)].reach is None
    assert np.array_equal(free, ses.positions)


def test_a_reach_beside_a_constraint_without_one_says_why_it_holds_nothing(ui):
    g = ui.graph
    ses = ui.session
    a = int(g.plane(2)[0])
    ses.set_constraints([("pin", a, None)])           # no reach: it reaches the whole piece
    v = int(g.plane(30)[4])
    ui.view.cmd.sel.picked = v
    ui.key("n")
    ui.drag(v, 30, -20)
    assert "1 other constraint on this piece has no reach" in ui.view.message
    assert held_vertices(g, ses.editor.constraints).sum() == 0
    ui.view.cmd.sel.picked = a
    ui.key("n")                                        # off ...
    ui.key("n")                                        # ... and on again: the pin takes it too
    assert ses.layer[ses.point_key(a)].reach == DEFAULT_REACH
    assert "no reach" not in ui.view.message
    held = held_vertices(g, ses.editor.constraints)
    assert held.sum() > 40 and np.abs(ses.positions[held] - g.pos[held]).max() <= 1e-9
