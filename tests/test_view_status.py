"""stviz.view.status: the status line names the picked vertex (individual,
clip, plane k of T, its position, pinned / dragged / free), what is under the
mouse, the counts and the solve state; solve_text() says each state; the
postprocess from the window logs its progress and shows its result."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import Cancelled  # noqa: E402
from stviz.app.session import Session  # noqa: E402
from stviz.view.status import Status  # noqa: E402

from test_view import UI  # noqa: E402
from test_view_ops import two_groups  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def ui():
    u = UI()
    yield u
    u.close()


def test_the_line_names_the_picked_vertex_and_the_counts(ui):
    w, g, ses = ui.view, ui.graph, ui.session
    v = int(g.vid[g.T - 1, 2])
    a = int(g.vid[0, 0])
    ses.set_constraints([("pin", a, None)])
    w.cmd.sel.picked = v
    w.cmd.sel.vertices = {v, a}
    w._show_info()
    p = w.builder.positions[v]
    line = w.overlays.text
    assert (f"individual {g.ids[2]}   clip motion   plane {g.T} of {g.T}   t = {g.times[-1]:.2f} s   "
            f"({p.real:.2f}, {p.imag:.2f}) m   free") in line
    assert "1 clip   1 constrained   2 selected   solve: exact" in line
    w.cmd.sel.picked = a
    w._show_info()
    assert w.overlays.text.splitlines()[0].endswith("pinned")
    ses.set_constraints([("drag", v, (0.0, 0.0))])
    w.cmd.sel.picked = v
    w._hover = a
    w._show_info()
    lines = w.overlays.text.splitlines()
    assert lines[0].endswith("dragged") and "2 constrained" in lines[-1]
    assert lines[1] == f"under the mouse: individual {g.ids[0]} (plane 1)"


def test_nothing_picked_is_one_line(ui):
    ui.view._show_info()
    assert len(ui.view.overlays.text.splitlines()) == 1


def _stub(state, residual=None, progress=None):
    return SimpleNamespace(exact=SimpleNamespace(progress=progress),
                           session=SimpleNamespace(state=state,
                                                   solve_stats=SimpleNamespace(residual=residual)))


@pytest.mark.parametrize("stub, text", [
    (_stub("exact"), "exact"),
    (_stub("preview"), "preview"),
    (_stub("pending"), "not solved yet"),
    (_stub("unconverged", 1.5e-3), "exact (not converged: r = 1.5e-03)"),
    (_stub("unconverged", None), "exact (not converged: r = unknown)"),
    (_stub("preview", progress={"iteration": None, "seconds": 2.4}),
     "exact solve running: preparing (2 s)"),
    (_stub("preview", progress={"iteration": 7, "step": 1, "residual": 2e-4, "seconds": 3.6}),
     "exact solve running: step 1, iteration 7, r = 2.0e-04 (4 s)"),
])
def test_solve_text_says_each_state(stub, text):
    assert Status.solve_text(stub) == text


def test_the_postprocess_logs_its_progress_and_shows_its_result():
    u = UI(session=Session.for_motion(two_groups(), threshold=0.5))
    try:
        w, ses = u.view, u.session
        lines, stages = [], []
        w._log = lines.append
        w.progress_hooks.append(lambda stage, it, info: stages.append(stage))
        ses.post = [{"op": "collisions"}]
        ses.stale = True
        w._show_info()
        assert "postprocess: stale (c / w runs it)" in w.overlays.text
        w.run_postprocess("collisions")
        assert lines[0] == "collisions: threshold 0.5 m, 0 obstacles; Esc in the window cancels"
        assert lines[-1] == w.message and "collision pass" in w.message
        assert stages and set(stages) == {"collisions"} and not w._busy
        assert np.array_equal(w.builder.positions, ses.post_positions())
        assert not np.allclose(ses.post_positions(), ses.positions)
        assert "postprocess: up to date" in w.overlays.text
    finally:
        u.close()


def test_a_cancelled_postprocess_says_so_and_leaves_the_window_free():
    u = UI(session=Session.for_motion(two_groups(), threshold=0.5))
    try:
        w = u.view
        lines = []
        w._log = lines.append
        w.progress_hooks.append(lambda *a: setattr(w, "_cancel", True))
        before = w.builder.positions.copy()
        with pytest.raises(Cancelled):
            w.run_postprocess("collisions")
        assert lines[-1] == "collisions: cancelled" and not w._busy and not w._cancel
        assert np.array_equal(w.builder.positions, before)
    finally:
        u.close()
