"""The window's parts (stviz/view: picking, gestures, keys, playback, display,
status, trace) measured one by one on an off-screen window, and the window
made only of them: its own class holds the wiring (the size rule is
tests/test_layout_sizes_stviz.py)."""
from __future__ import annotations

import io
import json

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.dev.synth import marching_group  # noqa: E402
from stviz.app.session import Session  # noqa: E402
from stviz.spacetime import SpaceTimeBuilder  # noqa: E402
from stviz.view import EditorView  # noqa: E402
from stviz.view.display import Display  # noqa: E402
from stviz.view.gestures import Gestures  # noqa: E402
from stviz.view.keys import Keys  # noqa: E402
from stviz.view.picking import Picking  # noqa: E402
from stviz.view.playback import SPEEDS, Playback  # noqa: E402
from stviz.view.status import Status  # noqa: E402
from stviz.view.trace import Trace  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def win():
    ses = Session.for_motion(marching_group(6, 61, fps=10, path="s", spacing=2.0), sample_every=10)
    pl = pv.Plotter(off_screen=True, window_size=[400, 300])
    pl.disable_anti_aliasing()
    b = SpaceTimeBuilder(pl, ses.graph, ses.positions)
    b.camera("iso")
    trace = io.StringIO()
    view = EditorView(pl, b, ses, trace=trace)
    pl.show(auto_close=False)
    view.trace_out = trace
    yield view
    pl.close()


def _display(view, v):
    p = view.builder.meshes["vertices"].points[v]
    view.renderer.SetWorldPoint(float(p[0]), float(p[1]), float(p[2]), 1.0)
    view.renderer.WorldToDisplay()
    x, y, _ = view.renderer.GetDisplayPoint()
    return x, y


def test_the_window_is_made_of_its_parts():
    for part in (Picking, Gestures, Keys, Playback, Display, Status, Trace):
        assert issubclass(EditorView, part)
    own = {k for k, v in vars(EditorView).items() if callable(v) or isinstance(v, property)}
    assert not own & {"pick", "_drag_to", "_keys", "toggle_play", "_rebuild", "_show_info", "_traced"}


def test_picking_the_ray_meets_a_vertex_in_its_plane(win):
    g = win.graph
    for v in (0, g.V // 2, g.V - 1):
        x, y = _display(win, v)
        hit = win.ray_plane(x, y, float(win.builder.z[v]))
        assert abs(hit - win.builder.positions[v]) < 1e-6 * (1 + abs(hit))
        assert win.pick(int(round(x)), int(round(y))) == v
    assert win.box_select(0, 0, 1, 1) == set()                        # too small: nothing


def test_playback_stops_at_the_end_and_speeds_are_the_listed_ones(win):
    g = win.graph
    win.toggle_play()
    assert win._playing
    win.play_step(10 * float(g.times[-1]))
    assert not win._playing and win.builder.time == pytest.approx(float(g.times[-1]))
    for _ in range(10):
        win.change_speed(True)
    assert win._speed == SPEEDS[-1]
    win.step_time(-1)
    assert win.builder.sample == g.T - 2


def test_status_says_the_session_state_and_trace_writes_it(win):
    g = win.graph
    win.session.set_constraints([("pin", int(g.vid[0, 0]), None)])
    win._refresh()
    win._traced("probe", 0.0)
    rec = json.loads(win.trace_out.getvalue().strip().splitlines()[-1])
    assert rec["event"] == "probe" and rec["state"] == win.session.state == "exact"
    assert win.seen()["constraints"] == 1


def test_display_toggles_and_rebuild_keep_the_time(win):
    win.step_time(2)
    t = win.builder.time
    old = win.builder
    win._rebuild()
    assert win.builder is not old and win.builder.time == pytest.approx(t)
    win._toggle("edges")
    assert "edges: off" in win.message or "edges: on" in win.message
    assert np.array_equal(win.shown_positions(), win.session.positions)
