"""solver/edit/pieces.py: the Schur strategy cluster by cluster, measured against
the whole-graph solves (direct.py's Schur complement and elimination.py), and
what it solves: back-substitutions on a piece, never on the whole graph, and
none for a cluster whose rows and values did not change."""
import sys
from pathlib import Path

import numpy as np
import pytest

from solver._threads import single_threaded_blas

sys.path.insert(0, str(Path(__file__).parent))
from edit_common import check_strategy, constrained, three_pieces  # noqa: E402
from solver import MotionGraph  # noqa: E402
from solver.dev.compare import real_edit  # noqa: E402
from solver.dev.realdata import real_structured  # noqa: E402
from solver.dev.synth import marching_group  # noqa: E402
from solver.edit import Constraints, Problem, direct, elimination, pieces  # noqa: E402
from solver.edit import constraints as C  # noqa: E402
from solver.linsolve import Factored  # noqa: E402


def test_the_piecewise_strategy_keeps_the_strategy_contract():
    prep, _ = check_strategy(pieces, 1e-9)
    assert prep.mode == "schur" and isinstance(prep, pieces.PiecewisePrepared)


def _both(p, c):
    a = pieces.prepare(p, c)
    b = direct.DirectPrepared(p, c, a.layout)
    return a.solve(a.targets(c)), b.solve(b.targets(c))


def four_pieces():
    """Sixteen individuals in four groups of two rows (triangles: step 2 acts)."""
    m = marching_group(16, 241, seed=4, spacing=1.5)
    return MotionGraph(m, groups=[k // 4 for k in range(16)])


@pytest.mark.parametrize("scale", [True, False])
def test_it_is_the_whole_graph_schur_answer_with_lines_springs_and_translations(scale):
    g = four_pieces()
    c = constrained(g)             # two points + a line, a one-point piece, an untouched piece
    # a piece held by one point and a velocity row keeps its anchor springs
    c = c.with_point(g.vertex(8, 3), "pin", g.pos[g.vertex(8, 3)] + 0.2)
    c = c.with_general(C.velocity(g, 9, 5, (0.4, -0.1)))
    c = c.with_point(g.vertex(12, 2), "drag", g.pos[g.vertex(12, 2)] + (0.5 - 1j))    # translates
    p = Problem(g, scale_compensation=scale)
    a, b = _both(p, c)
    prep = pieces.prepare(p, c)
    assert any(cl.spring.any() for _, cl, _ in prep.clusters)          # the springs case is here
    np.testing.assert_allclose(a.d, b.d, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.d1, b.d1, rtol=0, atol=1e-9)
    assert len(prep.clusters) == 2                     # agents 0-3 and 8-11; 4-7 untouched
    still, moved = g.component == g.component[g.vertex(4, 0)], g.component == g.component[g.vertex(12, 0)]
    assert np.all(a.d[still] == 0) and np.allclose(a.d[moved], 0.5 - 1j, rtol=0, atol=1e-12)
    if scale:
        np.testing.assert_allclose(a.rotations, b.rotations, rtol=0, atol=1e-9)
        assert np.max(np.abs(a.d - a.d1)) > 1e-3                       # step 2 did something
    else:
        assert a.d is a.d1 or np.array_equal(a.d, a.d1)


def test_a_general_row_across_two_pieces_makes_one_cluster_and_holds():
    g = four_pieces()
    c = Constraints().with_point(g.vertex(0, 0), "pin", g.pos[g.vertex(0, 0)])
    c = c.with_point(g.vertex(1, 5), "drag", g.pos[g.vertex(1, 5)] + 1.0)
    c = c.with_point(g.vertex(4, 0), "pin", g.pos[g.vertex(4, 0)])
    c = c.with_point(g.vertex(5, 8), "pin", g.pos[g.vertex(5, 8)])
    rel = C.relative(g, 2, 6, 7, (0.5, 2.0))                 # individuals of two pieces
    c = c.with_general(rel)
    p = Problem(g)
    prep = pieces.prepare(p, c)
    sizes = sorted(len(cl.pieces) for _, cl, _ in prep.clusters)
    assert sizes == [2]                                       # joined by the row
    a, b = _both(p, c)
    np.testing.assert_allclose(a.d, b.d, rtol=0, atol=1e-9)
    z = g.pos + a.d
    assert abs(complex(rel.coeffs[0] @ z[rel.vertices]).real - rel.rhs[0]) < 1e-9


@pytest.fixture(autouse=True)
def one_thread():
    with single_threaded_blas():          # as the editor solves (2 shared cores)
        yield


@pytest.fixture(scope="module")
def real2():
    g = MotionGraph(real_structured(2))
    c, handle = real_edit(g)
    return g, c


def _drag_on_a_pinned_piece(g, c0):
    """The bench's pins, with the drag moved to a free vertex of a pinned piece
    (30 planes from a pin), and the vertex."""
    pin = next(iter(c0.points))
    cand = [v for v in np.nonzero(g.component == g.component[pin])[0]
            if v not in c0.points and abs(int(g.vsample[v]) - int(g.vsample[pin])) > 30]
    v = int(cand[len(cand) // 2])
    c = Constraints()
    for u, (kind, t) in c0.points.items():
        if kind == "pin":
            c = c.with_point(u, "pin", t)
    return c.with_point(v, "drag", g.pos[v] + (3 + 2j)), v


def test_on_real_structure_a_move_solves_one_piece_and_no_whole_graph(real2, monkeypatch):
    g, c0 = real2
    c, v = _drag_on_a_pinned_piece(g, c0)
    p = Problem(g)
    prep = pieces.prepare(p, c)
    sol = prep.solve(prep.targets(c))
    ref = elimination.prepare(p, c)
    np.testing.assert_allclose(sol.d, ref.solve(ref.targets(c)).d, rtol=0, atol=1e-6)
    sizes = []
    real_solve = Factored.solve
    monkeypatch.setattr(Factored, "solve", lambda self, b, x0=None: sizes.append(self.n) or real_solve(self, b))
    piece = int(np.sum(g.component == g.component[v]))
    for k in range(1, 4):                                      # drag moves
        moved = c.with_point(v, "drag", g.pos[v] + (3 + 2j) + 0.2 * k)
        sizes.clear()
        d = prep.solve(prep.targets(moved)).d
        assert sizes and all(n == piece for n in sizes) and piece < g.V       # no full back-substitution
        assert len(sizes) <= len(p.steps())                   # at most one per step on its piece
        e = ref.solve(ref.targets(moved)).d                   # (the same structure: no refactoring)
        np.testing.assert_allclose(d, e, rtol=0, atol=1e-6)
    # the same values again: nothing solved at all
    sizes.clear()
    prep.solve(prep.targets(moved))
    assert sizes == []


def test_a_new_set_solves_only_its_new_columns_and_its_own_cluster(real2, monkeypatch):
    g, c0 = real2
    c, v = _drag_on_a_pinned_piece(g, c0)
    p = Problem(g)
    prep = pieces.prepare(p, c)
    prep.solve(prep.targets(c))
    # another drag vertex on the same piece: the pins' columns and the other clusters are kept
    w = int(next(u for u in np.nonzero(g.component == g.component[v])[0]
                 if u not in c.points and u != v and abs(int(g.vsample[u]) - int(g.vsample[v])) > 5))
    moved = c.without_point(v).with_point(w, "drag", g.pos[w] + 1j)
    sizes = []
    real_solve = Factored.solve
    monkeypatch.setattr(Factored, "solve", lambda self, b, x0=None: sizes.append(np.shape(b)) or real_solve(self, b))
    prep2 = pieces.prepare(p, moved)
    piece = int(np.sum(g.component == g.component[w]))
    assert sizes == [(piece, 1)]                               # step 1's new column (step 2's: below)
    sizes.clear()
    d = prep2.solve(prep2.targets(moved)).d
    # only the moved cluster's piece: step 2's new column in the same back-substitution as its b2
    assert sizes == [(piece, 2)]
    e = elimination.prepare(p, moved)
    np.testing.assert_allclose(d, e.solve(e.targets(moved)).d, rtol=0, atol=1e-6)


def test_the_direct_strategy_goes_piecewise_beyond_its_limit(monkeypatch):
    g = four_pieces()
    c = constrained(g)
    p = Problem(g)
    assert type(direct.prepare(p, c)) is direct.DirectPrepared          # small: the whole graph
    monkeypatch.setattr(direct, "KEEP_COLUMNS_ABOVE", g.V - 1)
    assert type(direct.prepare(p, c)) is pieces.PiecewisePrepared


def test_time_band_order_is_used_only_for_small_planes():
    g = three_pieces()
    vs = np.nonzero(g.component == 0)[0]
    perm = pieces.time_band(g, vs)
    assert sorted(perm.tolist()) == list(range(len(vs)))
    assert np.all(np.diff(g.vsample[vs][perm]) >= 0)           # plane after plane
    old = pieces.BAND_PLANE
    try:
        pieces.BAND_PLANE = 1
        assert pieces.time_band(g, vs) is None                 # three per plane: too wide
    finally:
        pieces.BAND_PLANE = old


def test_what_a_problem_keeps_stays_within_its_budget(monkeypatch):
    g = four_pieces()
    p = Problem(g)
    monkeypatch.setattr(pieces, "KEEP_ENTRIES", 3 * 36)      # three piece-columns (36 vertices a piece)
    c = Constraints()
    for a in (0, 4, 8, 12):                                  # one pinned vertex pair on each piece
        c = c.with_point(g.vertex(a, 0), "pin", g.pos[g.vertex(a, 0)])
        c = c.with_point(g.vertex(a + 1, 8), "drag", g.pos[g.vertex(a + 1, 8)] + 0.5)
    prep = pieces.prepare(p, c)
    d = prep.solve(prep.targets(c)).d
    cache = pieces.cache_of(p)
    for s in (1, 2):
        kept = [len(x) for x in cache.columns[s].values()]
        assert 0 < sum(kept) <= 3 * 36 and len(kept) == 3            # of the 8 + 8 anchors solved
    assert len(prep.clusters) == 4 and len(cache.clusters) == 1       # each is over the budget alone
    assert np.array_equal(prep.solve(prep.targets(c)).d, d)           # the Prepared keeps its own
    ref = direct.DirectPrepared(p, c, prep.layout)
    np.testing.assert_allclose(d, ref.solve(ref.targets(c)).d, rtol=0, atol=1e-9)   # and still right


def test_a_problem_let_go_takes_its_piece_cache_with_it():
    import gc
    import weakref
    g = four_pieces()
    p = Problem(g)
    c = constrained(g)
    prep = pieces.prepare(p, c)
    prep.solve(prep.targets(c))
    cache = weakref.ref(pieces.cache_of(p))
    assert cache() is not None and cache().factors
    del p, prep
    gc.collect()
    assert cache() is None                     # factors of an old graph do not pile up


def test_threads_preparing_and_solving_on_one_problem_agree_with_one_thread():
    import threading
    g = four_pieces()
    sets = []
    for k in range(4):
        c = Constraints()
        for a in (0, 4, 8):
            c = c.with_point(g.vertex(a, 0), "pin", g.pos[g.vertex(a, 0)])
            c = c.with_point(g.vertex(a + 1 + k % 3, 8 - k), "drag", g.pos[g.vertex(a + 1 + k % 3, 8 - k)] + 0.3 * k + 0.5j)
        sets.append(c)
    shared = Problem(g)
    out = {}

    def run(k):
        prep = pieces.prepare(shared, sets[k])
        out[k] = prep.solve(prep.targets(sets[k])).d
    jobs = [threading.Thread(target=run, args=(k,)) for k in range(4)]
    for j in jobs:
        j.start()
    for j in jobs:
        j.join()
    alone = Problem(g)
    for k, c in enumerate(sets):
        ref = direct.DirectPrepared(alone, c, pieces.prepare(alone, c).layout)
        np.testing.assert_allclose(out[k], ref.solve(ref.targets(c)).d, rtol=0, atol=1e-9)
    assert len(pieces.cache_of(shared).factors) == 3 * 2          # each piece factored once a step


def test_no_constraint_or_only_translations_solve_nothing(monkeypatch):
    g = four_pieces()
    p = Problem(g)
    sizes = []
    real = Factored.solve
    monkeypatch.setattr(Factored, "solve", lambda self, b, x0=None: sizes.append(self.n) or real(self, b))
    empty = pieces.prepare(p, Constraints())
    sol = empty.solve(empty.targets(Constraints()))
    assert not empty.clusters and np.all(sol.d == 0) and np.all(sol.d1 == 0)
    np.testing.assert_allclose(sol.rotations, pieces.cache_of(p).rest, rtol=0, atol=0)
    one = Constraints().with_point(g.vertex(5, 3), "drag", g.pos[g.vertex(5, 3)] + (2 - 1j))
    prep = pieces.prepare(p, one)
    d = prep.solve(prep.targets(one)).d
    piece = g.component == g.component[g.vertex(5, 3)]
    assert np.allclose(d[piece], 2 - 1j, rtol=0, atol=1e-12) and np.all(d[~piece] == 0)
    assert sizes == []                                      # nothing factored, nothing solved
