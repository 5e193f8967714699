"""The exact solve in a worker thread while the main thread keeps editing (issue 18).

Contract (README, solver/edit/editor.py): `Editor.exact_solution()` may run in
a worker thread while the main thread pins, drags, releases and previews.  It
never raises because of those edits; `adopt` takes its result only when the
constraints are still those it solved, and then the shown positions are the
exact answer of the current constraints.  Large-graph path forced by a small
DIRECT_LIMIT.
"""
import threading

import numpy as np
import pytest

import solver.editor as E
from solver import Editor, MotionGraph
from solver.dev.synth import marching_group


@pytest.fixture(scope="module")
def graph():
    return MotionGraph(marching_group(20, 601, fps=30, path="s", jitter=0.05, seed=5))


def _edit(ed, g, rng, held):
    """One random main-thread edit: pin, drag, release, clear, a line, then a
    preview (or an exact solve)."""
    op = rng.choice(["pin", "drag", "release", "drag", "line", "clear", "exact"])
    if op == "release" and held:
        a, s = held.pop(int(rng.integers(len(held))))
        ed.release(a, s)
    elif op == "clear":
        ed.clear()
        held.clear()
    elif op == "line":
        v = int(rng.integers(g.V))
        if v not in ed.constrained() and not any(v in c.vertices for c in ed.general):
            p = g.pos[v]
            ed.constrain_line(g.ids[g.vagent[v]], int(g.vsample[v]), (p.real, p.imag + 0.5), (1.0, 0.3))
    elif op == "exact":
        ed.solve()
        return
    elif op in ("pin", "drag"):
        v = int(rng.integers(g.V))
        if any(v in c.vertices for c in ed.general):
            return
        a, s = g.ids[g.vagent[v]], int(g.vsample[v])
        if op == "pin":
            ed.pin(a, s)
        else:
            p = g.pos[v] + complex(*rng.normal(0, 1.0, 2))
            ed.drag(a, s, (p.real, p.imag))
        held.append((a, s))
    ed.solve(preview=True)


@pytest.mark.parametrize("seed, limit", [(s, 100) for s in range(8)] + [(s, None) for s in (8, 9)])
def test_edits_during_exact_solution_never_raise_and_stale_is_refused(graph, monkeypatch, seed, limit):
    if limit is not None:                  # the large-graph path; None: the direct one
        monkeypatch.setattr(E, "DIRECT_LIMIT", limit)
    g = graph
    rng = np.random.default_rng(seed)
    ed = Editor(g)
    held = []
    for a in (0, 3):
        ed.pin(a, 0)
        held.append((a, 0))
    ed.drag(5, g.T - 1, (float(g.pos[g.vertex(5, g.T - 1)].real + 2), 1.0))
    held.append((5, g.T - 1))
    ed.solve(preview=True)
    adopted = refused = 0
    for _ in range(8):
        box, errors = {}, []

        def work():
            try:
                box["sol"] = ed.exact_solution()
            except Exception as e:       # noqa: BLE001 - the test reports any
                errors.append(e)
        job = threading.Thread(target=work)
        job.start()
        n_edits = int(rng.integers(0, 4))
        for _ in range(n_edits):
            _edit(ed, g, rng, held)
        job.join()
        assert not errors, f"exact_solution raised {errors[0]!r}"
        ok = ed.adopt(box["sol"])
        if ok:
            adopted += 1
            assert ed.stats["state"] == "exact"
            # the adopted answer is the exact one of the constraints now held
            assert ed.constraint_residual() < 1e-7
            shown = ed.positions.copy()
            ed.solve()
            np.testing.assert_allclose(shown, ed.positions, rtol=0, atol=1e-6)
        else:
            refused += 1
            assert n_edits > 0, "a result of unchanged constraints was refused"
            assert not box["sol"].constraints.same(ed.constraints)
    assert adopted + refused == 8


def test_result_of_changed_constraints_is_refused(graph, monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 100)
    g = graph
    ed = Editor(g)
    ed.pin(0, 0)
    ed.drag(1, g.T - 1, (3.0, 2.0))
    ed.solve(preview=True)
    sol = ed.exact_solution()
    ed.drag(1, g.T - 1, (3.5, 2.0))          # the target moved: same structure
    ed.solve(preview=True)
    assert not ed.adopt(sol)
    sol = ed.exact_solution()
    ed.release(0, 0)                          # the structure changed
    ed.solve(preview=True)
    assert not ed.adopt(sol)
    sol = ed.exact_solution()
    assert ed.adopt(sol) and ed.stats["state"] == "exact"


def test_an_edit_in_the_middle_of_the_solve_cannot_reach_it(graph, monkeypatch):
    """The worker is held inside its solve while the main thread releases every
    pin, drags and previews; it finishes on its own snapshot, and is refused."""
    from solver.edit.iterative import IterativePrepared
    monkeypatch.setattr(E, "DIRECT_LIMIT", 100)
    g = graph
    ed = Editor(g)
    for a in (0, 4, 9):
        ed.pin(a, 0)
    ed.drag(7, g.T - 1, (30.0, 3.0))
    ed.solve(preview=True)
    inside, go = threading.Event(), threading.Event()
    real = IterativePrepared.solve

    def held_solve(self, targets, preview=False, warm=None, **kw):
        if threading.current_thread() is not threading.main_thread():
            inside.set()
            assert go.wait(30)
        return real(self, targets, preview, warm, **kw)
    monkeypatch.setattr(IterativePrepared, "solve", held_solve)
    box = {}
    job = threading.Thread(target=lambda: box.setdefault("sol", ed.exact_solution()))
    job.start()
    assert inside.wait(30)
    snapshot = ed.constraints
    for a in (0, 4, 9):
        ed.release(a, 0)
    ed.drag(7, g.T - 1, (31.0, 2.0))
    ed.solve(preview=True)
    go.set()
    job.join()
    sol = box["sol"]
    assert sol.constraints is snapshot and len(sol.constraints.points) == 4
    assert abs(sol.d[g.vertex(7, g.T - 1)] - (30 + 3j - g.pos[g.vertex(7, g.T - 1)])) < 1e-9
    assert not ed.adopt(sol) and ed.stats.state == "preview"


def test_a_job_taken_before_an_edit_solves_what_it_was_given(graph, monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 100)
    g = graph
    ed = Editor(g)
    ed.pin(0, 0)
    ed.drag(1, g.T - 1, (3.0, 2.0))
    ed.solve(preview=True)
    job = ed.exact_job()
    ed.release(0, 0)
    ed.clear()
    sol = job.run()
    assert sol.constraints.vertices == (g.vertex(0, 0), g.vertex(1, g.T - 1))
    assert abs(g.pos[g.vertex(1, g.T - 1)] + sol.d[g.vertex(1, g.T - 1)] - (3 + 2j)) < 1e-9
    assert not ed.adopt(sol)


def test_two_workers_and_main_thread_edits_through_the_session(monkeypatch):
    """As the window does it (stviz.session: end_drag(background=True), then
    exact_later() in worker threads), with releases, pins and drags in the main
    thread meanwhile (40 x 61 = 2440 vertices, the large-graph path forced)."""
    from stviz.session import Session
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    ses = Session.for_motion(marching_group(40, 601, fps=10, path="s", spacing=1.5))
    g = ses.graph
    first = [int(v) for v in g.vid[0][g.vid[0] >= 0][:6]]
    ses.set_constraints([("pin", v, None) for v in first])
    rng = np.random.default_rng(7)
    for round_ in range(3):
        v = int(g.vid[-1, 10 + round_])
        ses.end_drag({v: g.pos[v] + (1.5 - 0.5j)}, background=True)
        box, errors = [], []

        def work():
            try:
                box.append(ses.exact_later())
            except Exception as e:       # noqa: BLE001
                errors.append(e)
        jobs = [threading.Thread(target=work) for _ in range(2)]
        for j in jobs:
            j.start()
        w = first[int(rng.integers(len(first)))]
        ses.set_constraints([("release", w, None)])
        ses.set_constraints([("pin", w, None)])               # back: the same constraints again
        u = int(g.vid[-2, 5 + round_])
        ses.drag_to({u: g.pos[u] + 0.3j}, preview=True)
        ses.abort_drag()                                      # the editor back to the layer
        for j in jobs:
            j.join()
        assert not errors, errors
        for sol in box:
            if ses.adopt(sol):
                assert ses.state == "exact" and ses.editor.constraint_residual() < 1e-7
            else:
                assert not sol.constraints.same(ses.editor.constraints)
