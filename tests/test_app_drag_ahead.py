"""Session.drag_ahead (stviz/app/background.py, issue 17): a drag prepared in a
worker before its first move, on a real crowd that is one connected piece (the
bundled scenes overlapping by 75 %; the large path, the block factor and the
preview forced by lowered limits).  Measured: the first move afterwards does
no back-substitution and previews close to the exact answer; running the job
changes nothing the session shows; and when there is nothing to prepare it
gives no job."""
import threading

import numpy as np
import pytest

import solver.editor as E
from solver.dev.compare import SHIFT, real_edit
from solver.dev.realdata import real_structured
from solver.edit import Problem, blockfactor, direct, elimination, pieces
from solver.linsolve import Factored
from stviz.app.session import Session


@pytest.fixture
def session(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 5000)
    monkeypatch.setattr(E, "BANDED_ABOVE", 5000)
    monkeypatch.setattr(direct, "KEEP_COLUMNS_ABOVE", 5000)
    monkeypatch.setattr(pieces, "PREVIEW_ABOVE", 5000)
    monkeypatch.setattr(pieces, "BLOCK_ABOVE", 5000)
    ses = Session.for_motion(real_structured(2, overlap=0.75))
    g = ses.graph
    c0, _ = real_edit(g, n_pinned=6)
    ses.set_constraints([("pin", v, None) for v, (kind, _) in c0.points.items() if kind == "pin"])
    assert ses.state == "exact"
    big = int(np.argmax(np.bincount(g.component)))
    piece = np.nonzero(g.component == big)[0]
    v = int(next(u for u in piece[len(piece) // 2:] if u not in ses.constraint_value.points))
    ses.background = True
    return ses, v


def _count(monkeypatch):
    sizes = []
    for cls in (Factored, blockfactor.BlockFactor):
        real = cls.solve

        def spy(self, b, x0=None, real=real):
            sizes.append(self.n)
            return real(self, b)
        monkeypatch.setattr(cls, "solve", spy)
    return sizes


def test_the_first_move_after_a_drag_prepared_ahead_solves_nothing(session, monkeypatch):
    ses, v = session
    g = ses.graph
    before, cons = ses.positions.copy(), ses.constraint_value
    job = ses.drag_ahead([v])
    assert job is not None
    box = {}
    t = threading.Thread(target=lambda: box.setdefault("sol", job.run()))
    t.start()
    t.join(300)
    assert not t.is_alive() and box["sol"].converged
    # nothing the session shows changed, and the answer is not the session's to adopt
    assert ses.constraint_value is cons and np.array_equal(ses.positions, before)
    assert not ses.adopt(box["sol"]) and ses.state == "exact"
    sizes = _count(monkeypatch)
    target = before[v] + SHIFT
    ses.drag_to({v: target}, preview=True)                 # the gesture's first move
    assert sizes == [] and ses.state == "preview"
    monkeypatch.undo()
    c = ses.constraint_value
    ref = elimination.prepare(Problem(g), c)
    exact = g.pos + ref.solve(ref.targets(c)).d
    dev = np.abs(ses.positions - exact) / abs(SHIFT)
    assert float(np.sqrt(np.mean(dev ** 2))) <= 0.02 and float(dev.max()) <= 0.10
    assert abs(ses.positions[v] - target) < 1e-9


def test_no_job_when_there_is_nothing_to_prepare(session, monkeypatch):
    ses, v = session
    held = next(iter(ses.constraint_value.points))
    assert ses.drag_ahead([held]) is None                  # already held: a drag changes a target only
    small = next(int(u) for u in range(ses.graph.V)
                 if np.sum(ses.graph.component == ses.graph.component[u]) < pieces.PREVIEW_ABOVE)
    assert ses.drag_ahead([small]) is None                 # a piece that solves exactly at every move
    monkeypatch.setattr(E, "BANDED_ABOVE", 10 ** 9)
    job = ses.drag_ahead([v])                              # the iterative strategy: it only prepares
    assert job is not None and job.run() == "iterative"    # (tests/test_app_work_ahead.py measures it)
    monkeypatch.setattr(E, "DIRECT_LIMIT", 10 ** 9)
    assert ses.drag_ahead([v]) is None                     # within the direct limit
