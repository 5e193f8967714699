"""stviz/view/ahead.py: the window's scheduling of the work ahead, without a
window (its parts stubbed: a session whose jobs the test releases, an exact
solve that is running or not, a trace kept in a list).

Measured: which jobs start, when, and with what; that a press while the
exact solve runs waits for it; that the same press under the same
constraints asks nothing twice; what the status line says meanwhile; that a
failing job is reported and the next one still runs."""
import threading

import numpy as np

from stviz.app.jobs import Ahead
from stviz.view.ahead import AheadView


class _Job:
    def __init__(self, log, what):
        self.log, self.what, self.go = log, what, threading.Event()

    def run(self):
        self.go.wait(30)
        if self.what == "boom":
            raise RuntimeError("the preparation failed")
        self.log.append(("ran", self.what))
        return self.what


class _Graph:
    ids = np.array(["a", "b", "c", "d"])
    vagent = np.array([0, 1, 2, 3])


class _Session:
    def __init__(self):
        self.graph = _Graph()
        self.constraint_value = object()
        self.log, self.jobs = [], []

    def _job(self, what):
        j = _Job(self.log, what)
        self.jobs.append(j)
        return j

    def graph_ahead(self):
        self.log.append(("asked", "graph"))
        return self._job("graph")

    def drag_ahead(self, vertices):
        self.log.append(("asked", tuple(vertices), self.constraint_value))
        return self._job("boom" if vertices == [3] else "drag")

    def prepared_parts(self):
        return {"subspace": True}


class _Exact:
    running = False


class _Press:
    """What Gestures._on_press leaves: the press of the next vertex."""
    def _on_press(self, *_):
        self._press = self.next_press


class _View(AheadView, _Press):
    def __init__(self):
        self.session, self.ahead, self.exact = _Session(), Ahead(), _Exact()
        self.selection, self._busy, self._press, self.next_press = set(), False, None, None
        self.traced, self.timers, self._progress_drawn = [], 0, 0.0

    def _traced(self, what, t0, **extra):
        self.traced.append((what, extra))

    def _ensure_timer(self):
        self.timers += 1

    def _wake_fd(self):
        return None

    def _show_info(self):
        pass

    def _render(self):
        pass

    def press(self, v, mode="vertex"):
        self.next_press = (0, 0, v, mode)
        self._on_press()

    def finish(self):
        """Release the running job and poll until it is taken."""
        self.session.jobs[-1].go.set()
        self.ahead._run["done"].wait(30)
        self._poll_ahead(busy=False)


def _events(view, name):
    return [x for w, x in view.traced if w == name]


def test_the_graph_is_prepared_at_once_and_a_press_waits_for_it():
    w = _View()
    w._ahead_graph()
    assert _events(w, "ahead start") == [{"job": "graph", "label": "the solver's per-graph parts"}]
    assert w.timers == 1
    assert "preparing the solver's per-graph parts" in w.ahead_text()
    w.press(1)                                   # the graph job runs: the drag waits
    assert len(_events(w, "ahead start")) == 1 and w.ahead.waiting == "drag"
    w.finish()
    done = _events(w, "ahead done")
    assert done[0]["job"] == "graph" and done[0]["parts"] == {"subspace": True}
    starts = _events(w, "ahead start")           # the waiting drag started as the graph's ended
    assert [s["job"] for s in starts] == ["graph", "drag"] and starts[1]["label"] == "the drag of individual b"
    w.finish()
    assert ("ran", "drag") in w.session.log and w.ahead_text() == ""


def test_a_press_while_the_exact_solve_runs_waits_and_reads_the_session_when_it_starts():
    w = _View()
    w.exact.running = True
    w.press(2)
    assert _events(w, "ahead start") == [] and w.session.log == []      # held: nothing asked yet
    w._poll_ahead(busy=True)
    assert _events(w, "ahead start") == []
    w.exact.running = False
    later = w.session.constraint_value = object()                        # the exact answer came
    w._poll_ahead(busy=False)
    assert w.session.log == [("asked", (2,), later)]                     # the constraints as they are now
    w.finish()


def test_the_same_press_is_asked_once_a_new_constraint_set_asks_again():
    w = _View()
    w.press(1)
    w.finish()
    w.press(1)                                   # same vertex, same constraints: nothing new
    assert len(_events(w, "ahead start")) == 1
    w.session.constraint_value = object()
    w.press(1)
    assert len(_events(w, "ahead start")) == 2
    w.finish()


def test_a_selected_vertex_prepares_the_whole_selection_and_other_presses_nothing():
    w = _View()
    w.selection = {0, 2}
    w.press(2)
    assert w.session.log == [("asked", (0, 2), w.session.constraint_value)]
    assert _events(w, "ahead start")[0]["label"] == "the drag of 2 vertices"
    w.finish()
    w.press(1, mode="clip")                      # a clip move: no vertex drag to prepare
    w.next_press = None
    w._on_press()                                # a press on empty space
    w._busy = True
    w.press(1)                                   # the window is busy (a postprocess)
    assert len(w.session.log) == 2               # (the first and its run only)


def test_a_failing_job_is_reported_and_the_next_one_runs():
    w = _View()
    w.press(3)                                   # its job fails
    w.press(1)                                   # waits meanwhile
    w.finish()
    done = _events(w, "ahead done")
    assert done[0]["error"] == "the preparation failed"
    assert [s["job"] for s in _events(w, "ahead start")] == ["drag", "drag"]
    w.finish()
    assert ("ran", "drag") in w.session.log
