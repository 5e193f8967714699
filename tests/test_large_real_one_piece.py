"""Issue 17 on a real crowd that is one connected piece: the bundled students003 /
zara01 repeated in time overlapping by 75 %, so the crowd never empties (11.5k
vertices, one piece of 11.1k here; the large path, the block factor and the
preview forced onto it by lowered limits).  Measured: the exact answer against
the direct solve of the whole graph (elimination, SuperLU); the preview's
deviation from the exact answer; the back-substitutions of a new set and of
each move (none on a move, the first included); and that what the per-problem
caches keep (columns, clusters, answers, gestures) gives the answer of a fresh
factorization as constraints are added, removed and put back."""
import numpy as np
import pytest

import solver.editor as E
from solver import MotionGraph
from solver._threads import single_threaded_blas
from solver.dev.compare import SHIFT, real_edit
from solver.dev.realdata import real_structured
from solver.edit import Constraints, Problem, blockfactor, direct, elimination, pieces
from solver.edit import constraints as C
from solver.linsolve import Factored


@pytest.fixture(autouse=True)
def one_thread():
    with single_threaded_blas():
        yield


@pytest.fixture(scope="module")
def crowd():
    g = MotionGraph(real_structured(2, overlap=0.75))
    c0, _ = real_edit(g)
    pins = Constraints()
    for u, (kind, t) in c0.points.items():
        if kind == "pin":
            pins = pins.with_point(u, "pin", t)
    big = int(np.argmax(np.bincount(g.component)))
    piece = np.nonzero(g.component == big)[0]
    free = [int(u) for u in piece[len(piece) // 2:] if u not in c0.points]
    return g, pins, free[0], free[len(free) // 3], Problem(g)


@pytest.fixture
def forced(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 5000)
    monkeypatch.setattr(E, "BANDED_ABOVE", 5000)
    monkeypatch.setattr(direct, "KEEP_COLUMNS_ABOVE", 5000)
    monkeypatch.setattr(pieces, "PREVIEW_ABOVE", 5000)
    monkeypatch.setattr(pieces, "BLOCK_ABOVE", 5000)


def _direct(p, c):
    ref = elimination.prepare(p, c)
    return ref.solve(ref.targets(c)).d


def _count(monkeypatch):
    """(piece size, columns) of every back-substitution, by either factor."""
    sizes = []
    for cls in (Factored, blockfactor.BlockFactor):
        real = cls.solve

        def spy(self, b, x0=None, real=real):
            sizes.append((self.n, 1 if np.ndim(b) == 1 else np.shape(b)[1]))
            return real(self, b)
        monkeypatch.setattr(cls, "solve", spy)
    return sizes


def test_the_crowd_is_one_piece_factored_by_blocks(crowd, forced):
    g, pins, v, _, p = crowd
    sizes = np.bincount(g.component)
    assert sizes.max() > 0.95 * g.V and sizes.max() > pieces.PREVIEW_ABOVE
    ed = E.Editor(g)
    ed.set_constraints(pins.with_point(v, "drag", g.pos[v]))
    ed.solve_in_place(preview=True)
    cache = pieces.cache_of(ed.problem())
    big = int(g.component[v])
    assert isinstance(cache.factor(big, 1), blockfactor.BlockFactor)
    assert isinstance(cache.factor(big, 2), blockfactor.BlockFactor)


def test_the_exact_answer_matches_the_direct_solve(crowd, forced):
    g, pins, v, w, p = crowd
    ed = E.Editor(g)
    for c in (pins.with_point(v, "drag", g.pos[v] + SHIFT),
              pins.with_point(v, "drag", g.pos[v] + SHIFT).with_point(w, "drag", g.pos[w] - 2),
              pins.with_general(C.velocity(g, g.ids[g.vagent[w]], int(g.vsample[w]), (0.5, -0.2)))):
        ed.set_constraints(c)
        ed.solve_in_place()
        assert ed.stats.state == "exact" and ed.stats.mode == "schur"
        assert np.max(np.abs(ed.d - _direct(p, c))) < 1e-6
        assert ed.constraint_residual() < 1e-9


def test_a_new_set_solves_the_gesture_and_no_move_solves(crowd, forced, monkeypatch):
    g, pins, v, _, p = crowd
    ed = E.Editor(g)
    ed.set_constraints(pins)
    ed.solve_in_place()
    sizes = _count(monkeypatch)
    ed.set_constraints(pins.with_point(v, "drag", g.pos[v]))          # the drag starts: a new set
    ed.solve_in_place(preview=True)
    assert ed.stats.state == "exact" and ed.stats.refactored
    n = int(np.sum(g.component == g.component[v]))
    # step 1: the handle's column; step 2: its column, b2 and the gesture's five responses
    assert sizes == [(n, 1), (n, 7)], sizes
    per_move = []
    for k in range(1, 6):
        sizes.clear()
        ed.set_constraints(pins.with_point(v, "drag", g.pos[v] + SHIFT * k / 5))
        ed.solve_in_place(preview=True)
        per_move.append(list(sizes))
        assert ed.stats.state == "preview" and not ed.stats.refactored
    assert per_move == [[]] * 5                                        # the first move included
    monkeypatch.undo()
    exact = _direct(p, ed.constraints)
    dev = np.abs(ed.d - exact) / abs(SHIFT)
    rms, worst = float(np.sqrt(np.mean(dev ** 2))), float(dev.max())
    assert 0 < rms <= 0.02 and worst <= 0.10, (rms, worst)            # issue 17's 2 % (10 %)
    for u, t in ed.constraints.targets().items():                      # the points hold in the preview
        assert abs(g.pos[u] + ed.d[u] - t) < 1e-9
    sol = ed.exact_job().run()                                         # release: the worker's exact solve
    assert sol.converged and ed.adopt(sol) and ed.stats.state == "exact"
    assert np.max(np.abs(ed.d - exact)) < 1e-6


def test_kept_parts_give_the_answer_of_a_fresh_factorization(crowd, forced):
    g, pins, v, w, p = crowd
    ed = E.Editor(g)
    first = next(iter(pins.points))
    sets = [pins,
            pins.with_point(v, "drag", g.pos[v] + 1),                  # a point added
            pins.with_point(w, "drag", g.pos[w] + 1j),                 # one removed, another added
            pins.with_point(v, "drag", g.pos[v] + 1),                  # back to a kept structure
            pins.with_point(v, "drag", g.pos[v] + 1).without_point(first),   # a pin removed
            pins.with_point(v, "drag", g.pos[v] - 2),                  # the pin back, new values
            pins.with_point(v, "pin", g.pos[v] + 1)]                   # the drag's answer, kept, as a pin
    for c in sets:
        ed.set_constraints(c)
        ed.solve_in_place()
        assert ed.stats.state == "exact"
        fresh = pieces.prepare(Problem(g), c)                          # new caches, new factors
        ref = fresh.solve(fresh.targets(c)).d
        assert np.max(np.abs(ed.d - ref)) <= 1e-9 * max(1.0, np.abs(ref).max())
    cache = pieces.cache_of(ed.problem())
    assert int(g.component[v]) in {pc for pc, _ in cache.factors}
    assert len(cache.columns[1]) >= len(pins.points) + 2               # the columns were kept
