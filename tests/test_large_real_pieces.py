"""Issue 17 on real structure, through the Editor: a narrow graph beyond
DIRECT_LIMIT (forced small here: the bundled students003 / zara01 repeated in
time, 11.5k vertices) is solved piece by piece (solver/edit/pieces.py).  Each
drag move is the exact answer, costs no back-substitution on the whole graph,
and matches the direct (elimination) solve; so does the answer after release,
in the editor and in the window's worker."""
import numpy as np
import pytest

import solver.editor as E
from solver import MotionGraph
from solver.dev.compare import SHIFT, real_edit
from solver.dev.realdata import real_structured
from solver.edit import Constraints, Problem, direct, elimination, pieces
from solver.edit import constraints as C
from solver._threads import single_threaded_blas
from solver.linsolve import Factored


@pytest.fixture(autouse=True)
def one_thread():
    with single_threaded_blas():          # as the editor solves (2 shared cores)
        yield


@pytest.fixture(scope="module")
def real2():
    g = MotionGraph(real_structured(2))
    c0, _ = real_edit(g)
    pin = next(iter(c0.points))
    piece = np.nonzero(g.component == g.component[pin])[0]
    v = int(next(u for u in piece[len(piece) // 2:] if u not in c0.points))
    c = Constraints()
    for u, (kind, t) in c0.points.items():
        if kind == "pin":
            c = c.with_point(u, "pin", t)
    return g, c, v


@pytest.fixture(scope="module")
def ref_problem(real2):
    """One Problem for the direct references (a Problem never changes)."""
    return Problem(real2[0])


@pytest.fixture
def forced(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 5000)
    monkeypatch.setattr(E, "BANDED_ABOVE", 5000)
    monkeypatch.setattr(direct, "KEEP_COLUMNS_ABOVE", 5000)


def _count_solves(monkeypatch):
    sizes = []
    real = Factored.solve
    monkeypatch.setattr(Factored, "solve", lambda self, b, x0=None: sizes.append(self.n) or real(self, b))
    return sizes


def test_every_drag_move_is_exact_with_no_full_back_substitution(real2, ref_problem, forced, monkeypatch):
    g, pins, v = real2
    ed = E.Editor(g)
    ed.set_constraints(pins.with_point(v, "drag", g.pos[v]))
    ed.solve_in_place(preview=True)                       # the gesture starts: a new set
    assert isinstance(ed._prepared, pieces.PiecewisePrepared)
    ref_p = ref_problem
    sizes = _count_solves(monkeypatch)
    for k in range(1, 5):                                 # the drag, to SHIFT in four moves
        c = pins.with_point(v, "drag", g.pos[v] + SHIFT * k / 4)
        ed.set_constraints(c)
        sizes.clear()
        ed.solve_in_place(preview=True)
        st = ed.stats
        assert st.state == "exact" and st.mode == "schur" and st.converged and not st.refactored
        assert sizes.count(g.V) == 0 and 0 < len(sizes) <= 2          # on the moved piece only
    monkeypatch.undo()
    ref = elimination.prepare(ref_p, c)
    d_ref = ref.solve(ref.targets(c)).d
    dev = np.abs(ed.d - d_ref) / abs(SHIFT)
    assert np.max(np.abs(ed.d - d_ref)) < 1e-6                       # the preview is the answer
    assert float(np.sqrt(np.mean(dev ** 2))) <= 0.02 and dev.max() <= 0.10
    assert ed.constraint_residual() < 1e-9
    assert np.max(np.abs(ed.d[g.component == g.component[v]])) > 1.0    # and it did move the piece


def test_after_release_the_exact_answer_in_the_editor_and_the_worker(real2, ref_problem, forced):
    from stviz.app.background import _PrepareAndSolve
    g, pins, v = real2
    ed = E.Editor(g)
    c = pins.with_point(v, "drag", g.pos[v] + SHIFT)
    ed.set_constraints(c)
    ed.solve_in_place(preview=True)
    ed.set_constraints(pins)                              # release the drag
    ed.solve_in_place()
    assert ed.stats.state == "exact" and ed.stats.mode == "schur"
    p = ref_problem
    ref = elimination.prepare(p, pins)
    d_ref = ref.solve(ref.targets(pins)).d
    assert np.max(np.abs(ed.d - d_ref)) < 1e-6 and np.max(np.abs(ed.d)) < 1e-6      # pins at rest
    sol = _PrepareAndSolve(ed, c).run()                   # the window's worker, the same strategy
    ref2 = elimination.prepare(p, c)
    assert sol.prepared.mode == "schur" and sol.converged
    assert np.max(np.abs(sol.d - ref2.solve(ref2.targets(c)).d)) < 1e-6
    assert ed.adopt(sol) is False                         # not the constraints shown now


def test_a_row_across_two_pieces_joins_them_in_one_cluster(real2, ref_problem, forced):
    g, pins, v = real2
    other = [p for p in range(g.n_components) if p != g.component[v] and np.sum(g.component == p) > 100]
    u = int(np.nonzero(g.component == other[0])[0][5])
    w = int(np.nonzero(g.component == g.component[v])[0][7])
    # z_w - z_u held at its original plus (1, -0.5) m: a row on two pieces
    rhs = complex(g.pos[w] - g.pos[u]) + (1.0 - 0.5j)
    rel = C.linear(g, [(g.ids[g.vagent[w]], int(g.vsample[w]), 1.0), (g.ids[g.vagent[u]], int(g.vsample[u]), -1.0)],
                   rhs, "two pieces")
    c = pins.with_point(v, "drag", g.pos[v] + SHIFT).with_general(rel)
    ed = E.Editor(g)
    ed.set_constraints(c)
    ed.solve_in_place(preview=True)
    prep = ed._prepared
    assert isinstance(prep, pieces.PiecewisePrepared)
    assert max(len(cl.pieces) for _, cl, _ in prep.clusters) == 2      # the row joins two pieces
    ref = elimination.prepare(ref_problem, c)
    np.testing.assert_allclose(ed.d, ref.solve(ref.targets(c)).d, rtol=0, atol=1e-6)
    assert ed.constraint_residual() < 1e-8


def test_the_bench_row_on_a_forced_narrow_graph_reports_exact_moves(forced, monkeypatch):
    import solver.dev.bench as B
    monkeypatch.setattr(B, "DIRECT_LIMIT", 5000)
    row = B.bench_real_edit(2, repeats=1)
    assert row["solver"].endswith("(schur)") and row["state"] == "exact" and row["converged"]
    assert row["exact_ms"] == 0.0 and row["deviation_pct"] < 1e-9 and row["constraint_residual"] < 1e-9
