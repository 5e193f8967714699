"""solver/edit/gesture.py: the drag preview of a large cluster, on real structure
(the bundled students003 / zara01 repeated in time; the large path and the
preview forced onto its 9 698-vertex piece by lowered limits).  Measured: its
deviation from the exact answer, the back-substitutions per move (none after
the gesture's first), the state the editor reports, and the exact answer after
release against elimination."""
import numpy as np
import pytest

import solver.editor as E
from solver import MotionGraph
from solver._threads import single_threaded_blas
from solver.dev.compare import SHIFT, real_edit
from solver.dev.realdata import real_structured
from solver.edit import Constraints, Problem, direct, elimination, pieces
from solver.edit import constraints as C
from solver.linsolve import Factored


@pytest.fixture(autouse=True)
def one_thread():
    with single_threaded_blas():
        yield


@pytest.fixture(scope="module")
def real2():
    g = MotionGraph(real_structured(2))
    c0, _ = real_edit(g)
    pin = next(iter(c0.points))
    piece = np.nonzero(g.component == g.component[pin])[0]
    v = int(next(u for u in piece[len(piece) // 2:] if u not in c0.points))
    pins = Constraints()
    for u, (kind, t) in c0.points.items():
        if kind == "pin":
            pins = pins.with_point(u, "pin", t)
    return g, pins, v, Problem(g)


@pytest.fixture
def forced(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 5000)
    monkeypatch.setattr(E, "BANDED_ABOVE", 5000)
    monkeypatch.setattr(direct, "KEEP_COLUMNS_ABOVE", 5000)
    monkeypatch.setattr(pieces, "PREVIEW_ABOVE", 5000)


def _exact(p, c):
    ref = elimination.prepare(p, c)
    return ref.solve(ref.targets(c)).d


def _dev(d, ref):
    dev = np.abs(d - ref) / abs(SHIFT)
    return float(np.sqrt(np.mean(dev ** 2))), float(dev.max())


def _drag(g, pins, v, frac):
    return pins.with_point(v, "drag", g.pos[v] + SHIFT * frac)


def test_a_drag_previews_with_no_back_substitution_per_move_and_is_close(real2, forced, monkeypatch):
    g, pins, v, p = real2
    ed = E.Editor(g)
    sizes = []
    real = Factored.solve
    monkeypatch.setattr(Factored, "solve", lambda self, b, x0=None: sizes.append(
        (self.n, 1 if np.ndim(b) == 1 else np.shape(b)[1])) or real(self, b))
    ed.set_constraints(pins)
    ed.solve_in_place()                                   # the pins (their columns kept)
    sizes.clear()
    ed.set_constraints(_drag(g, pins, v, 0))
    ed.solve_in_place(preview=True)                       # the gesture starts: exact
    assert ed.stats.state == "exact" and ed.stats.converged
    piece = int(np.sum(g.component == g.component[v]))
    # the new set: step 1 the handle's column (step 1's right-hand side is zero);
    # step 2 one back-substitution of the handle's column, b2 and the gesture's 5 responses
    assert sizes == [(piece, 1), (piece, 7)], sizes
    per_move = []
    for k in range(1, 6):
        ed.set_constraints(_drag(g, pins, v, k / 5))
        sizes.clear()
        ed.solve_in_place(preview=True)
        per_move.append(list(sizes))
        assert ed.stats.state == "preview" and ed.stats.mode == "schur" and not ed.stats.refactored
    # no back-substitution on any move, the first included
    assert per_move == [[], [], [], [], []] and piece < g.V
    monkeypatch.undo()
    for u, t in ed.constraints.targets().items():         # the points hold in the preview
        assert abs(g.pos[u] + ed.d[u] - t) < 1e-9
    rms, worst = _dev(ed.d, _exact(p, ed.constraints))
    assert 0 < rms <= 0.02 and worst <= 0.10, (rms, worst)            # issue 17's 2 % (10 %)


def test_the_preview_error_is_of_third_order_in_the_displacement(real2, forced):
    g, pins, v, p = real2
    ed = E.Editor(g)
    ed.set_constraints(_drag(g, pins, v, 0))
    ed.solve_in_place(preview=True)
    out = []
    for frac in (0.25, 1.0):
        c = _drag(g, pins, v, frac)
        ed.set_constraints(c)
        ed.solve_in_place(preview=True)
        assert ed.stats.state == "preview"
        out.append(np.max(np.abs(ed.d - _exact(p, c))))
    assert out[0] < out[1] / 16                           # 4x the drag: far more than 4x the error


def test_release_gives_the_exact_answer_and_the_next_gesture_starts_from_it(real2, forced):
    g, pins, v, p = real2
    ed = E.Editor(g)
    ed.set_constraints(_drag(g, pins, v, 0))
    ed.solve_in_place(preview=True)
    c = _drag(g, pins, v, 1.0)
    ed.set_constraints(c)
    ed.solve_in_place(preview=True)
    assert ed.stats.state == "preview"
    sol = ed.exact_job().run()                            # the window's worker after release
    assert sol.converged and ed.adopt(sol)
    assert ed.stats.state == "exact" and np.max(np.abs(ed.d - _exact(p, c))) < 1e-6
    ed.solve_in_place()                                   # a direct exact solve says the same
    assert ed.stats.state == "exact" and np.max(np.abs(ed.d - _exact(p, c))) < 1e-6
    c2 = _drag(g, pins, v, 1.1)                           # the next move previews from there
    ed.set_constraints(c2)
    ed.solve_in_place(preview=True)
    assert ed.stats.state == "preview"
    assert _dev(ed.d, _exact(p, c2))[1] < 0.005           # 0.58 m from the new base: very close


def test_where_the_preview_does_not_apply_every_move_is_exact(real2, forced, monkeypatch):
    g, pins, v, p = real2
    # two points moved at once (a selection dragged), a general row on the piece,
    # and a cluster below the preview's size
    w = int(next(u for u in np.nonzero(g.component == g.component[v])[0][::-1] if u not in pins.points))
    two = _drag(g, pins, v, 0).with_point(w, "drag", g.pos[w])
    moved_two = _drag(g, pins, v, 0.5).with_point(w, "drag", g.pos[w] + 0.5 * SHIFT)
    z = g.pos[w]
    line = C.line(g, g.ids[g.vagent[w]], int(g.vsample[w]), (z.real, z.imag), (1.0, 0.3))
    cases = [(two, moved_two), (_drag(g, pins, v, 0).with_general(line), _drag(g, pins, v, 0.5).with_general(line))]
    for start, moved in cases:
        ed = E.Editor(g)
        ed.set_constraints(start)
        ed.solve_in_place(preview=True)
        ed.set_constraints(moved)
        ed.solve_in_place(preview=True)
        assert ed.stats.state == "exact" and np.max(np.abs(ed.d - _exact(p, moved))) < 1e-6
    monkeypatch.setattr(pieces, "PREVIEW_ABOVE", 30000)
    ed = E.Editor(g)
    ed.set_constraints(_drag(g, pins, v, 0))
    ed.solve_in_place(preview=True)
    ed.set_constraints(_drag(g, pins, v, 1.0))
    ed.solve_in_place(preview=True)
    assert ed.stats.state == "exact"


def test_the_bench_row_measures_the_preview_over_the_whole_gesture(forced, monkeypatch):
    import solver.dev.bench as B
    monkeypatch.setattr(B, "DIRECT_LIMIT", 5000)
    row = B.bench_real_edit(2, repeats=1)
    assert row["state"] == "exact" and row["converged"] and row["solver"].endswith("(schur)")
    # the preview is made from the gesture's start (the vertex where it was), so
    # the bench's deviation is a real one, within issue 17's 2 % (10 %)
    assert 0 < row["deviation_pct"] <= 2.0 and row["deviation_max_pct"] <= 10.0
    assert row["exact_ms"] > 0 and row["first_move_ms"] > 0
