"""The window's background exact solve on the large-graph path (issue 17):
what a change of constraints leaves for the worker, the worker's progress and
cancellation, handing it the interpreter lock, and what the status line says
of the solve.  Headless (off-screen window for the status line); the large-
graph path is forced by a lowered DIRECT_LIMIT."""
from __future__ import annotations

import os
import threading
import time

import numpy as np
import pytest

import solver.editor as E
from solver import Editor
from solver.dev.synth import marching_group
from solver.edit.results import ExactJob, SolveStats
from stviz.app.jobs import ExactSolve
from stviz.app.session import Session


@pytest.fixture
def large(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 100)
    ses = Session.for_motion(marching_group(12, 301, fps=30, path="s", jitter=0.05, seed=3))
    ses.background = True
    return ses


def _plane(ses, s):
    g = ses.graph
    return [int(v) for v in g.vid[s][g.vid[s] >= 0]]


def _dragged(ses):
    """A pin and a drag, released: the preview shown, the exact solve to run."""
    g = ses.graph
    p, v = _plane(ses, 0)[0], _plane(ses, g.T - 1)[4]
    ses.set_constraints([("pin", p, None)])
    first = ExactSolve(ses)
    first.start()
    first.wait(120)           # done before the caller patches ExactJob.run (its thread reads it late)
    ses.drag_to({v: g.pos[v] + 1.5j}, preview=True)
    ses.end_drag({v: g.pos[v] + 1.5j}, background=True)
    assert ses.state == "preview"


def _fresh(ses):
    """The exact answer of the session's constraints, solved from scratch."""
    g = ses.graph
    ed = Editor(g)
    for v, (kind, t) in ses.constraint_value.points.items():
        a, s = g.ids[g.vagent[v]], int(g.vsample[v])
        if kind == "pin":
            ed.pin(a, s, at=(t.real, t.imag))
        else:
            ed.drag(a, s, (t.real, t.imag))
    ed.solve()
    return ed.positions


def test_a_new_structure_is_left_to_the_worker_and_its_answer_is_exact(large):
    ses, g = large, large.graph
    before = ses.positions.copy()
    ses.set_constraints([("drag", v, (g.pos[v].real + 1.0, g.pos[v].imag)) for v in _plane(ses, 0)])
    assert ses.state == "pending" and ses.needs_exact
    assert np.array_equal(ses.positions, before)          # nothing was solved in this thread
    job = ExactSolve(ses)
    job.start()
    assert job.current
    assert job.wait(120) == "adopted"
    assert ses.state == "exact" and not ses.needs_exact
    assert ses.solve_stats.residual <= 1e-8
    np.testing.assert_allclose(ses.positions, _fresh(ses), rtol=0, atol=1e-6)
    # the same structure again (a drag move of it): a preview at once, no pending
    v = _plane(ses, 0)[3]
    ses.set_constraints([("drag", v, (g.pos[v].real + 2.0, g.pos[v].imag))])
    assert ses.state == "preview"


def test_a_change_while_it_runs_makes_it_not_current_and_its_answer_is_refused(large):
    ses, g = large, large.graph
    ses.set_constraints([("pin", v, None) for v in _plane(ses, 0)])
    job = ExactSolve(ses)
    job.start()
    ses.set_constraints([("pin", v, None) for v in _plane(ses, g.T - 1)])
    assert not job.current and ses.state == "pending"
    assert job.wait(120) == "stale"
    assert ses.state == "pending"                          # still waiting for its own solve


def test_undo_in_a_background_session_is_not_solved_in_the_callers_thread(large):
    ses = large
    ses.set_constraints([("pin", v, None) for v in _plane(ses, 0)])
    ExactSolve(ses).start()
    ses.set_constraints([("pin", v, None) for v in _plane(ses, 5)])
    assert ses.undo()
    assert ses.state in ("pending", "preview") and ses.n_constraints == 12


def test_progress_is_reported_and_cancel_stops_the_worker(large, monkeypatch):
    ses, g = large, large.graph
    _dragged(ses)
    gate, hold, seen = threading.Event(), threading.Event(), []
    real = ExactJob.run

    def slow(self, callback=None):
        def cb(i, r):
            seen.append(i)
            out = callback(i, r)
            if i >= 1 and not gate.is_set():   # pcg also reports its start, as iteration 0
                gate.set()
                hold.wait(30)                  # stay in step 1 until the test has read the progress
            time.sleep(0.05)
            return out
        return real(self, callback=cb)
    monkeypatch.setattr(ExactJob, "run", slow)
    job = ExactSolve(ses)
    job.start()
    assert gate.wait(60)
    p = job.progress
    assert p["iteration"] >= 1 and p["residual"] > 0 and p["step"] == 1 and p["seconds"] > 0
    run = job._run
    job.cancel()
    hold.set()
    assert not job.running and job.progress is None and job.poll() is None
    run.thread.join(30)
    assert not run.thread.is_alive()                      # it stopped, at its next iteration
    assert run.box.get("cancelled") and "sol" not in run.box
    n = len(seen)
    time.sleep(0.2)
    assert len(seen) == n
    assert ses.state == "preview"                          # the cancelled answer was not shown


def test_yield_to_worker_returns_on_input_and_when_the_job_ends(large, monkeypatch):
    ses, g = large, large.graph
    _dragged(ses)
    go = threading.Event()
    real = ExactJob.run
    monkeypatch.setattr(ExactJob, "run", lambda self, callback=None: go.wait(30) and real(self, callback))
    job = ExactSolve(ses)
    job.start()
    r, w = os.pipe()
    try:
        t = time.perf_counter()
        assert job.yield_to_worker(0.3, wake_fd=r) is False          # nothing came: the full wait
        waited = time.perf_counter() - t
        os.write(w, b"x")                                           # an event on the connection
        t = time.perf_counter()
        assert job.yield_to_worker(30.0, wake_fd=r) is False
        early = time.perf_counter() - t
        assert waited >= 0.3 and early < waited
        os.read(r, 1)
        go.set()
        assert job.yield_to_worker(60.0, wake_fd=r) is True          # the job's end ends it
        assert job.poll() == "adopted"
    finally:
        os.close(r)
        os.close(w)


# -- the status line -------------------------------------------------------------------------
pv = pytest.importorskip("pyvista")


@pytest.fixture
def ui(large):
    pytest.importorskip("vtkmodules")
    from test_view import UI
    u = UI(large)
    yield u
    u.close()


@pytest.mark.usefixtures("rendering")
def test_the_status_says_exact_only_when_it_converged(ui):
    ses = ui.session
    ses.stage.editor.stats = SolveStats(state="unconverged", mode="iterative", residual=1.5e-3)
    ui.view._refresh()
    text = ui.view.overlays.text
    assert "solve: exact (not converged: r = 1.5e-03)" in text
    ses.stage.editor.stats = SolveStats(state="exact", mode="iterative", residual=4e-9)
    ui.view._refresh()
    assert "solve: exact " in ui.view.overlays.text + " " and "not converged" not in ui.view.overlays.text


@pytest.mark.usefixtures("rendering")
def test_pinning_a_plane_in_the_window_runs_in_the_worker_with_progress(ui, monkeypatch):
    ses, g, view = ui.session, ui.graph, ui.view
    gate, go = threading.Event(), threading.Event()
    real = ExactJob.run

    def held(self, callback=None):
        def cb(i, r):
            out = callback(i, r)
            if i >= 1:                 # pcg also reports its start, as iteration 0
                gate.set()
                go.wait(30)
            return out
        return real(self, callback=cb)
    monkeypatch.setattr(ExactJob, "run", held)
    view.cmd.sel.picked = _plane(ses, 0)[0]
    ui.key("l")
    ui.key("p")
    assert ses.n_constraints == 12 and ses.state == "pending" and view.exact.running
    assert gate.wait(60)
    view._show_info()
    assert "exact solve running: step 1, iteration 1, r = " in view.overlays.text
    go.set()
    assert view.wait_exact(60)
    assert ses.state == "exact" and "solve: exact " in view.overlays.text + " "


@pytest.mark.usefixtures("rendering")
def test_a_drag_cancels_the_running_solve(ui, monkeypatch):
    ses, g, view = ui.session, ui.graph, ui.view
    go = threading.Event()
    real = ExactJob.run
    monkeypatch.setattr(ExactJob, "run", lambda self, callback=None:
                        real(self, callback=lambda i, r: go.wait(30) and callback(i, r)))
    view.cmd.sel.picked = _plane(ses, 0)[0]
    ui.key("l")
    ui.key("p")
    assert gate_open(view)
    run = view.exact._run
    for v in _plane(ses, g.T - 1)[::-1]:            # a vertex the mouse picks
        x, y = np.round(ui.display(v)).astype(int)
        if v not in ses.constrained() and ui.view.pick(x, y) == v:
            break
    else:
        pytest.fail("no free vertex of the last plane can be picked")
    ui.press(x, y)
    ui.move(x + 8, y - 6)
    assert run.cancelled and view.exact._run is not run    # its answer would be stale
    go.set()
    ui.release(x + 8, y - 6)
    assert view.exact.running and view.exact.current     # the release solves the new set
    assert view.wait_exact(120)
    assert ses.state == "exact"


def gate_open(view, timeout=30.0):
    t = time.perf_counter()
    while time.perf_counter() - t < timeout:
        if view.exact.running:
            return True
        time.sleep(0.01)
    return False


def test_a_composition_in_a_background_session_is_shown_solved(large):
    """A new graph is solved at once (never shown as composed, unsolved)."""
    ses, g = large, large.graph
    v = _plane(ses, g.T - 1)[2]
    ses.set_constraints([("pin", _plane(ses, 0)[0], None), ("drag", v, (g.pos[v].real, g.pos[v].imag + 2))])
    ExactSolve(ses).wait(1)
    ses.apply_compose([{"op": "move", "clip": ses.clip_names[0], "by": [1.0, 0.0]}])
    assert ses.state == "exact"
    g2 = ses.graph
    w = ses.constrained()
    assert len(w) == 2
    assert max(abs(ses.positions[u] - t) for u, t in
               ((u, ses.constraint_value.points[u][1]) for u in w)) < 1e-6


def test_the_prepare_and_solve_job_runs_the_whole_structure_in_its_own_thread(large):
    """stviz.app.background._PrepareAndSolve: preparation and solve in run(), and
    its answer equals a from-scratch solve (the session is a BackgroundSolve)."""
    from stviz.app import background
    ses, g = large, large.graph
    assert isinstance(ses, background.BackgroundSolve)
    ses.set_constraints([("drag", v, (g.pos[v].real, g.pos[v].imag + 0.7)) for v in _plane(ses, 2)])
    job = ses.exact_job()
    assert isinstance(job, background._PrepareAndSolve)
    seen = []
    sol = job.run(callback=lambda it, r: seen.append((it, r)) and False)
    assert seen and seen[-1][1] <= 1e-8
    assert ses.adopt(sol) and ses.state == "exact"
    np.testing.assert_allclose(ses.positions, _fresh(ses), rtol=0, atol=1e-6)
