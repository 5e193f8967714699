"""Work ahead in the worker (issue 17), without a window: stviz.app.jobs.Ahead
running Session.graph_ahead / Session.drag_ahead, and what they leave.

Measured: the per-graph parts are built by the job, in its thread, and the
first constraint set afterwards builds none of them (constructor counts) and
gives the same answer; a first set started while the job still runs builds
each part once; the energies are built once when two threads ask at once; a
drag prepared ahead serves the gesture's first move from the kept gesture
(no cluster solved, no gesture made), and its answer is never adopted."""
import threading

import numpy as np
import pytest

import solver.editor as E
from solver import subspace, subspace_base
from solver.dev.synth import marching_group
from solver.edit import direct, pieces
from solver.edit import problem as problem_module
from stviz.app.jobs import Ahead
from stviz.app.session import Session


def _crowd():
    return marching_group(40, 601, fps=10, path="s", spacing=1.5, jitter=0.05, seed=2)   # 2 440 vertices


@pytest.fixture
def iterative_session(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)              # the two-level PCG path
    ses = Session.for_motion(_crowd())
    ses.background = True
    return ses


def _count_builds(monkeypatch):
    """{'subspace': n, 'reduced_base': n, 'threads': {names}} counted from now on."""
    seen = {"subspace": 0, "reduced_base": 0, "threads": set()}
    for name, cls in (("subspace", subspace.Subspace), ("reduced_base", subspace_base.ReducedBase)):
        real = cls.__init__

        def init(self, *a, _real=real, _name=name, **k):
            seen[_name] += 1
            seen["threads"].add(threading.current_thread().name)
            _real(self, *a, **k)
        monkeypatch.setattr(cls, "__init__", init)
    return seen


def _first_pins(ses):
    g = ses.graph
    return [("pin", int(v), None) for v in np.nonzero(g.vsample == 0)[0][:10]] + \
        [("drag", int(np.nonzero(g.vsample == g.T - 1)[0][5]), (3.0, 4.0))]


def _solve_set(ses):
    """The first new set, as the window runs it: pending, then its job (in this thread)."""
    ses.set_constraints(_first_pins(ses))
    assert ses.state == "pending"
    sol = ses.exact_job().run()
    assert ses.adopt(sol) and ses.state == "exact"
    return ses.positions.copy()


def test_the_graph_prepared_ahead_leaves_the_first_set_nothing_per_graph_to_build(
        iterative_session, monkeypatch):
    ses = iterative_session
    assert ses.prepared_parts() is None                      # nothing built at opening
    seen = _count_builds(monkeypatch)
    ahead = Ahead()
    ahead.want("graph", ses.graph_ahead)
    assert ahead.start_next() == "graph"
    done = ahead.wait(300)
    assert done["error"] is None and done["result"] == "iterative"
    assert seen["subspace"] == 1 and seen["reduced_base"] == 2          # both steps
    assert seen["threads"] == {"stviz-ahead-graph"}                     # in the worker
    assert ses.prepared_parts() == {"subspace": True, "reduced_bases": 2, "trajectory_factors": 2}
    assert ses.state == "exact" and np.array_equal(ses.positions, ses.graph.pos)  # nothing shown changed
    seen.update(subspace=0, reduced_base=0)
    got = _solve_set(ses)
    assert seen["subspace"] == 0 and seen["reduced_base"] == 0          # the first set built none
    monkeypatch.undo()
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    cold = Session.for_motion(_crowd())
    cold.background = True
    ref = _solve_set(cold)
    assert np.abs(got - ref).max() < 1e-9


def test_a_first_set_started_while_the_graph_is_prepared_builds_each_part_once(
        iterative_session, monkeypatch):
    ses = iterative_session
    seen = _count_builds(monkeypatch)
    ahead = Ahead()
    ahead.want("graph", ses.graph_ahead)
    ahead.start_next()
    ses.set_constraints(_first_pins(ses))                    # at once: the job is still running
    job = ses.exact_job()
    box = {}
    t = threading.Thread(target=lambda: box.setdefault("sol", job.run()), name="exact")
    t.start()
    t.join(300)
    assert ahead.wait(300)["error"] is None
    assert seen["subspace"] == 1 and seen["reduced_base"] == 2
    assert ses.adopt(box["sol"]) and ses.state == "exact"
    assert ses.solve_stats.residual <= 1e-8


def test_the_energies_are_built_once_when_two_threads_ask_at_once(iterative_session, monkeypatch):
    ses = iterative_session
    made = []
    real = problem_module.Problem.__init__

    def init(self, *a, **k):
        made.append(threading.current_thread().name)
        real(self, *a, **k)
    monkeypatch.setattr(problem_module.Problem, "__init__", init)
    ed = ses.editor
    got = []
    threads = [threading.Thread(target=lambda: got.append(ed.problem()), name=f"t{k}") for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert len(made) == 1 and len(got) == 3 and all(p is got[0] for p in got)


@pytest.fixture
def piece_session(monkeypatch):
    """One 2 440-vertex piece on the piece-by-piece Schur path, its drags previewed."""
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    monkeypatch.setattr(E, "BANDED_ABOVE", 1000)
    monkeypatch.setattr(direct, "KEEP_COLUMNS_ABOVE", 1000)
    monkeypatch.setattr(pieces, "PREVIEW_ABOVE", 1000)
    ses = Session.for_motion(_crowd())
    g = ses.graph
    ses.set_constraints([("pin", int(v), None) for v in np.nonzero(g.vsample == 0)[0]])
    assert ses.state == "exact" and ses.solve_stats.mode == "schur"
    ses.background = True
    v = int(np.nonzero(g.vsample == g.T - 5)[0][3])
    return ses, v


def _first_move(ses, v):
    before = ses.kept_keys() or (frozenset(), frozenset())
    ses.drag_to({v: ses.positions[v] + 1.0 + 1.0j}, preview=True)
    after = ses.kept_keys()
    return len(after[0] - before[0]), len(after[1] - before[1])


def test_a_drag_prepared_ahead_serves_the_first_move_and_is_never_adopted(piece_session, monkeypatch):
    ses, v = piece_session
    cons, shown = ses.constraint_value, ses.positions.copy()
    adopted = []
    monkeypatch.setattr(type(ses), "adopt", lambda self, sol: adopted.append(sol) or False)
    ahead = Ahead()
    ahead.want("drag", lambda: ses.drag_ahead([v]), key=(cons, (v,)))
    assert ahead.start_next() == "drag"
    done = ahead.wait(300)
    assert done["error"] is None and done["result"].converged
    assert adopted == []                                     # the job's answer went nowhere
    assert ses.constraint_value is cons and np.array_equal(ses.positions, shown)
    assert not ahead.want("drag", lambda: ses.drag_ahead([v]), key=(cons, (v,)))   # asked already
    assert _first_move(ses, v) == (0, 0) and ses.state == "preview"


def test_without_the_drag_prepared_the_first_move_solves(piece_session):
    """The measure of the test above can fail: unprepared, the first move solves its cluster."""
    ses, v = piece_session
    solved, _ = _first_move(ses, v)
    assert solved >= 1


def test_the_queue_keeps_the_newest_wish_and_holds_while_told(piece_session):
    ses, v = piece_session
    ahead = Ahead()
    asked = []
    ahead.want("drag", lambda: asked.append("first"))
    ahead.want("drag", lambda: asked.append("second"))           # replaces the waiting one
    assert ahead.start_next(hold=True) is None and asked == [] and ahead.waiting == "drag"
    assert ahead.start_next() is None and asked == ["second"]    # make() gave no job: none runs
    assert not ahead.running and ahead.waiting is None

    class Boom:
        def run(self):
            raise ValueError("no such thing")
    ahead.want("graph", Boom)
    ahead.start_next()
    done = ahead.wait(30)
    assert isinstance(done["error"], ValueError) and not ahead.running
    assert ahead.poll() is None                                  # taken once


def _count_prepared(monkeypatch):
    from solver.edit import iterative
    threads = []
    real = iterative.IterativePrepared.__init__

    def init(self, *a, **k):
        threads.append(threading.current_thread().name)
        real(self, *a, **k)
    monkeypatch.setattr(iterative.IterativePrepared, "__init__", init)
    return threads


def _iterative_pinned(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    ses = Session.for_motion(_crowd())
    ses.set_constraints(_first_pins(ses)[:10])                     # solved exactly (not background yet)
    ses.background = True
    g = ses.graph
    return ses, int(np.nonzero(g.vsample == g.T // 2)[0][7])


def test_on_the_iterative_path_a_drag_prepared_ahead_is_the_first_moves_structure(monkeypatch):
    ses, v = _iterative_pinned(monkeypatch)
    made = _count_prepared(monkeypatch)
    cons, shown = ses.constraint_value, ses.positions.copy()
    ahead = Ahead()
    ahead.want("drag", lambda: ses.drag_ahead([v]))
    ahead.start_next()
    done = ahead.wait(300)
    assert done["error"] is None and done["result"] == "iterative"
    assert made == ["stviz-ahead-drag"]                             # prepared in the worker
    assert ses.constraint_value is cons and np.array_equal(ses.positions, shown)
    target = ses.positions[v] + 2.0 - 1.0j
    ses.drag_to({v: target}, preview=True)                          # the gesture's first move
    assert made == ["stviz-ahead-drag"] and ses.state == "preview"  # nothing prepared in this thread
    assert ses.solve_stats.refactored                                # (a new structure for the editor)
    got = ses.positions.copy()
    monkeypatch.undo()
    cold, _ = _iterative_pinned(monkeypatch)
    cold.drag_to({v: target}, preview=True)
    assert np.abs(got - cold.positions).max() < 1e-9                # the same preview


def test_a_structure_prepared_ahead_that_does_not_come_is_not_used_and_let_go(monkeypatch):
    ses, v = _iterative_pinned(monkeypatch)
    ahead = Ahead()
    ahead.want("drag", lambda: ses.drag_ahead([v]))
    ahead.start_next()
    assert ahead.wait(300)["error"] is None
    made = _count_prepared(monkeypatch)
    other = v + 1                                                   # the person drags another vertex
    target = ses.positions[other] + 1.0
    ses.drag_to({other: target}, preview=True)
    assert made == ["MainThread"] and ses.editor._ahead is None     # its own structure; the kept one gone
    got = ses.positions.copy()
    monkeypatch.undo()
    cold, _ = _iterative_pinned(monkeypatch)
    cold.drag_to({other: target}, preview=True)
    assert np.abs(got - cold.positions).max() < 1e-9
