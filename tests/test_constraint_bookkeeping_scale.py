"""Constraint bookkeeping whose cost does not grow with the constraints it has no
need to look at (issue 17: pinning a plane of 1 000 individuals built a
2 000 x 2 000 Gram matrix to check the pins' independence, 24 s; translated
pieces cost a pass over the graph each).  Measured: the dependency check
sees only rows that can depend on each other and names the same rows with
the same words as the whole Gram matrix does; translated pieces and spring
priors come out as a reference loop gives them; the PCG's progress callback
reports each iteration and cancels."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import solver.editor as E
from solver import MotionGraph, StvizError
from solver.dev.synth import marching_group
from solver.edit import Constraints, Problem, iterative
from solver.edit import constraints as C
from solver.edit import diagnose
from solver.edit.diagnose import check_independent, raise_conflict, unit_cols
from solver.edit.layout import Layout, Targets
from solver.edit.prepared import layout_for
from solver.errors import Cancelled
from solver.linsolve import pcg

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="module")
def graph():
    return MotionGraph(marching_group(40, 61, seed=5))


def _pinned_plane(g, s=0):
    c = Constraints()
    for v in g.vid[s][g.vid[s] >= 0]:
        c = c.with_point(int(v), "pin", g.pos[int(v)])
    return c


@pytest.fixture
def gram_sizes(monkeypatch):
    """The sizes of the Gram matrices check_independent decomposes."""
    sizes = []
    real = np.linalg.eigvalsh

    def spy(a, *k, **kw):
        sizes.append(np.shape(a)[0])
        return real(a, *k, **kw)
    monkeypatch.setattr(diagnose.np.linalg, "eigvalsh", spy)
    return sizes


def _check(g, c):
    lay = Layout(g, c)
    t = Targets(g, lay, c)
    z = g.pos
    check_independent(lay.cols, lay.labels, lay.n_points, t.h,
                      float(np.hypot(np.ptp(z.real), np.ptp(z.imag))))
    return lay, t


def test_pins_alone_need_no_gram_matrix(graph, gram_sizes):
    g = graph
    c = _pinned_plane(g, 0)
    c2 = c
    for v in g.vid[-1][g.vid[-1] >= 0]:
        c2 = c2.with_point(int(v), "drag", g.pos[int(v)] + 0.5)
    _check(g, c2)
    assert len(c2.points) == 80
    assert gram_sizes == []


def test_a_line_far_from_the_pins_is_checked_alone(graph, gram_sizes):
    g = graph
    c = _pinned_plane(g, 0).with_general(C.line(g, 3, 2, (0, 0), (1, 0.3)))
    _check(g, c)
    assert gram_sizes == [1]


def _full_message(lay, t):
    """What the whole Gram matrix says of the rows (the check before issue 17)."""
    G = unit_cols(lay.cols, lay.cols and int(max(vv.max() for vv, _ in lay.cols)) + 1)
    with pytest.raises(StvizError) as e:
        raise_conflict(G, lay.labels, lay.n_points, t.h)
    return str(e.value)


@pytest.mark.parametrize("case", ["line off a pin", "line through a pin", "relative of two pins",
                                  "relative, other offset", "velocity between pins"])
def test_rows_that_touch_pins_are_named_as_the_whole_matrix_names_them(graph, gram_sizes, case):
    g = graph
    c = _pinned_plane(g, 0)
    a, b = int(g.vid[0, 7]), int(g.vid[0, 8])
    za = g.pos[a]
    if case == "line off a pin":
        c = c.with_general(C.line(g, 7, 0, (za.real, za.imag + 0.4), (1, 0)))
    elif case == "line through a pin":
        c = c.with_general(C.line(g, 7, 0, (za.real, za.imag), (1, 0.5)))
    elif case == "relative of two pins":
        c = c.with_general(C.relative(g, 7, 8, 0))
    elif case == "relative, other offset":
        c = c.with_general(C.relative(g, 7, 8, 0, offset=(3.0, -1.0)))
    else:
        c = c.with_point(int(g.vid[1, 7]), "pin", g.pos[int(g.vid[1, 7])])
        c = c.with_general(C.velocity(g, 7, 0, (5.0, 0.0)))
    lay = Layout(g, c)
    t = Targets(g, lay, c)
    with pytest.raises(StvizError) as e:
        check_independent(lay.cols, lay.labels, lay.n_points, t.h, 1e3)
    assert max(gram_sizes) <= 6 < len(lay.cols)     # only the rows around the general one
    assert str(e.value) == _full_message(lay, t)
    assert "individual 7" in str(e.value)


def test_many_translated_pieces_move_rigidly_by_their_pin():
    m = marching_group(30, 301, seed=7, spacing=3.0)
    g = MotionGraph(m, groups=list(range(30)))          # one piece per individual
    assert g.n_components == 30
    rng = np.random.default_rng(0)
    c = Constraints()
    for a in range(0, 30, 2):                           # every other piece held at one point
        v = g.vertex(a, int(rng.integers(g.T)))
        c = c.with_point(v, "drag", g.pos[v] + complex(*rng.normal(size=2)))
    lay = Layout(g, c)
    t = Targets(g, lay, c)
    d = t.finish(g, lay, np.zeros(g.V, complex))
    assert len(lay.translate) == 15
    for p in range(g.n_components):
        on = g.component == p
        if p in lay.translate:
            v = lay.translate[p]
            assert np.allclose(d[on], t.fixed[v] - g.pos[v], atol=0, rtol=0)
        else:
            assert not d[on].any()


def test_spring_priors_follow_the_first_put_point_of_each_piece():
    m = marching_group(12, 301, seed=8, spacing=3.0)
    g = MotionGraph(m, groups=[0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3])
    c = Constraints()
    first = {}
    for a in (4, 1, 7, 3):                       # pieces 1, 0, 2, 1 (piece 1 twice: first is agent 4)
        v = g.vertex(a, 5)
        c = c.with_point(v, "drag", g.pos[v] + 0.3 * (a + 1j))
        first.setdefault(int(g.component[v]), v)
    spring = np.zeros(g.V, bool)
    spring[[g.vertex(0, 0), g.vertex(3, 0), g.vertex(9, 0)]] = True    # pieces 0, 1, 3
    lay = Layout(g, c)
    tau = Targets(g, lay, c).prior_translation(g, spring)
    for p in range(g.n_components):
        on = g.component == p
        if p in (0, 1):
            v = first[p]
            assert np.all(tau[on] == c.points[v][1] - g.pos[v])
        else:
            assert not tau[on].any()                 # piece 2: no spring; piece 3: no point


def test_pcg_reports_every_iteration_and_cancels():
    rng = np.random.default_rng(1)
    n = 200
    A = rng.standard_normal((n, n))
    A = A @ A.T + n * np.eye(n)
    b = rng.standard_normal(n) + 0j
    seen = []
    x, it, res = pcg(lambda v: A @ v, b, lambda r: r, rtol=1e-10,
                     callback=lambda i, r: seen.append((i, r)) and False)
    assert [i for i, _ in seen] == list(range(0, it + 1))        # the start, then every iteration
    assert seen[-1][1] <= 1e-10 and all(a[1] >= 0 for a in seen)
    calls = []
    with pytest.raises(Cancelled):
        pcg(lambda v: A @ v, b, lambda r: r, rtol=1e-10, callback=lambda i, r: calls.append(i) or i == 3)
    assert calls == [0, 1, 2, 3]


def test_the_callback_reaches_the_exact_iterative_solve(monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 100)
    g = MotionGraph(marching_group(8, 301, fps=30, seed=3))
    c = Constraints().with_point(int(g.vid[0, 0]), "pin", g.pos[int(g.vid[0, 0])]) \
        .with_point(int(g.vid[-1, 3]), "drag", g.pos[int(g.vid[-1, 3])] + 2j)
    p = Problem(g)
    prep = iterative.prepare(p, c, layout_for(p, c))
    seen = []
    sol = prep.solve(prep.targets(c), callback=lambda i, r: seen.append((i, r)) and False)
    its = [i for i, _ in seen]
    assert its[-1] == sum(sol.info["iterations"]) > 0            # one count across both steps
    assert its == sorted(its) and len(seen) == sum(sol.info["iterations"]) + len(sol.info["iterations"])
    assert seen[-1][1] <= iterative.RTOL
    with pytest.raises(Cancelled):
        prep.solve(prep.targets(c), callback=lambda i, r: True)
