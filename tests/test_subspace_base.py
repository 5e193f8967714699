"""The preview's reduced system through a per-graph factor (solver.subspace_base.ReducedBase)
and a low-rank update per constraint set (Woodbury, issue 17): a new constraint
set factors nothing of the subspace's size, and the preview, the PCG coarse
level built on it and the exact answer are those of A~'s own factor.  Measured
on a synthetic crowd and on a real-structured one (bundled data repeated in
time), each forced onto the large-graph path by a small DIRECT_LIMIT."""
import numpy as np
import pytest

import solver.editor as E
import solver.subspace as S
import solver.subspace_base as W
from solver import MotionGraph
from solver.dev.compare import SHIFT, real_edit
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.edit import Constraints, Problem, elimination, iterative


@pytest.fixture(autouse=True)
def _woodbury_on(monkeypatch):
    """The Woodbury path is off by default (solver/subspace_base.py says why);
    these tests measure it, single-threaded, at its measured setting."""
    monkeypatch.setattr(W, "WOODBURY_MAX_RANK", W.WOODBURY_RANK_WHEN_ON)


def _synthetic_edit(g, n_pinned=8):
    """Pins on `n_pinned` individuals at the first and last planes, a drag mid-way."""
    n = g.N
    c = Constraints()
    for a in np.unique(np.linspace(0, n - 1, n_pinned).round().astype(int)):
        for s in (0, g.T - 1):
            v = g.vertex(int(a), s)
            c = c.with_point(v, "pin", g.pos[v])
    v = g.vertex(n // 2 + 1, g.T // 2)
    return c.with_point(v, "drag", g.pos[v] + SHIFT)


@pytest.fixture(scope="module")
def synthetic():
    g = MotionGraph(marching_group(80, 40 * 30, fps=30.0, path="s", jitter=0.05))   # 3 200 vertices
    c = _synthetic_edit(g)
    p = Problem(g)
    ref = elimination.prepare(p, c)
    return g, p, c, ref.solve(ref.targets(c))


@pytest.fixture(scope="module")
def real2():
    """11.5k vertices, people coming and going (one copy, 9k vertices, is where the
    two-grid PCG itself stalls at 4e-4, with either factor)."""
    g = MotionGraph(real_structured(2))
    c, _ = real_edit(g)
    p = Problem(g)
    ref = elimination.prepare(p, c)
    return g, p, c, ref.solve(ref.targets(c))


def _both(p, c, monkeypatch):
    """The iterative Prepared through the per-graph factor, and through A~'s own."""
    with_base = iterative.prepare(p, c)
    monkeypatch.setattr(W, "WOODBURY_MAX_RANK", -1)
    own = iterative.prepare(p, c)
    monkeypatch.undo()
    return with_base, own


@pytest.mark.parametrize("case", ["synthetic", "real2"])
def test_the_woodbury_solve_is_the_per_set_factors(case, request, monkeypatch):
    g, p, c, ref = request.getfixturevalue(case)
    wood, own = _both(p, c, monkeypatch)
    for s in wood.steps:
        assert isinstance(wood.steps[s]["red"].lu, W.Woodbury)
        assert not isinstance(own.steps[s]["red"].lu, W.Woodbury)
        # the reduced solve and the coarse correction agree on a random vector
        rng = np.random.default_rng(s)
        r = (rng.standard_normal(g.V) + 1j * rng.standard_normal(g.V)) * wood.free
        a, b = wood.steps[s]["red"].coarse(r), own.steps[s]["red"].coarse(r)
        assert np.linalg.norm(a - b) <= 1e-4 * np.linalg.norm(b)     # (measured: 2.7e-5 on real2)
    t = wood.targets(c)
    pw, po = wood.solve(t, preview=True), own.solve(t, preview=True)
    assert np.max(np.abs(pw.d - po.d)) <= 1e-4 * abs(SHIFT)
    for v, z in c.targets().items():                         # the points exact in the preview
        assert abs(g.pos[v] + pw.d[v] - z) < 1e-9
    # the preview is a bounded approximation of the exact answer
    dev = np.abs(pw.d - ref.d) / abs(SHIFT)
    rms = float(np.sqrt(np.mean(dev ** 2)))
    assert 0 < rms <= (0.02 if case == "synthetic" else 0.10), rms
    # the exact solve, warm-started from that preview, is the direct answer
    ex = wood.solve(t, warm=(pw.d1, pw.d))
    assert ex.info["converged"] and ex.info["residual"] <= iterative.RTOL
    assert np.max(np.abs(ex.d - ref.d)) < 1e-6


def test_a_new_constraint_set_factors_nothing_of_the_subspace_size(synthetic, monkeypatch):
    g, p, c, ref = synthetic
    iterative.prepare_graph(p)                   # the per-graph factors, as on opening
    sizes = []
    real_factor = S._factor

    def counting(M, nd=False):
        sizes.append(M.shape[0])
        return real_factor(M, nd)
    monkeypatch.setattr(S, "_factor", counting)
    k = p.subspace()[0].k
    for extra in range(2):                      # two new sets: the drag on another vertex
        v = g.vertex(g.N // 2 - 1 - extra, g.T // 3)
        prep = iterative.prepare(p, c.with_point(v, "drag", g.pos[v] + 1))
        assert all(isinstance(st["red"].lu, W.Woodbury) for st in prep.steps.values())
    # one factor per set, the local responses' patch solve (Phi): none of the subspace's size
    assert len(sizes) == 2 and k not in sizes, (sizes, k)
    bases = p.__dict__["_reduced_bases"]
    assert len(bases) == 2                      # one per step, kept on the problem


def test_a_large_update_falls_back_to_the_per_set_factor(synthetic, monkeypatch):
    g, p, c, ref = synthetic
    monkeypatch.setattr(W, "WOODBURY_MAX_FRACTION", 1e-3)
    prep = iterative.prepare(p, c)
    assert not any(isinstance(st["red"].lu, W.Woodbury) for st in prep.steps.values())
    t = prep.targets(c)
    ex = prep.solve(t)
    assert ex.info["converged"] and np.max(np.abs(ex.d - ref.d)) < 1e-6


def test_the_editor_on_the_large_path_gives_the_direct_answer(synthetic, monkeypatch):
    g, p, c, ref = synthetic
    monkeypatch.setattr(E, "DIRECT_LIMIT", 1000)
    ed = E.Editor(g)
    ed.set_constraints(c)
    ed.solve(preview=True)
    assert ed.stats.mode == "iterative" and ed.stats.state == "preview"
    ed.solve()
    assert ed.stats.state == "exact" and ed.stats.residual <= E.RTOL
    assert np.max(np.abs(ed.d - ref.d)) < 1e-6
