"""solver/edit/smoother.py: the banded trajectory smoother solves exactly what
the sparse LU of the same trajectory blocks (linsolve.Factored, the smoother
before) solves, on real-structured and synthetic graphs with constraints and
springs; its band is the trajectory part of L; a singular block is
regularized as Factored regularizes it; and the exact iterative solve with it
still matches the direct one."""
import numpy as np
import pytest
import scipy.sparse as sp

from solver import Editor, MotionGraph
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.edit import Constraints, Problem, direct, iterative
from solver.edit.smoother import TrajectorySmoother, band_matvec, trajectory_band
from solver.linsolve import Factored


def blocks(g, L, free, sw):
    """The trajectory blocks of L_FF + diag(sw), identity where not free (the old smoother's B)."""
    C = L.tocoo()
    keep = (g.vagent[C.row] == g.vagent[C.col]) & free[C.row] & free[C.col]
    return sp.csc_matrix((C.data[keep], (C.row[keep], C.col[keep])), shape=L.shape) \
        + sp.diags(np.where(free, sw, 1.0))


@pytest.mark.parametrize("which", ["real", "synthetic"])
def test_smoother_solves_the_trajectory_blocks(which):
    g = MotionGraph(real_structured(2) if which == "real"
                    else marching_group(20, 30 * 12, fps=30.0, path="s", jitter=0.05))
    p = Problem(g)
    rng = np.random.default_rng(2)
    free = rng.random(g.V) > 0.05
    sw = np.where(rng.random(g.V) > 0.99, 3.0, 0.0)
    r = rng.standard_normal(g.V) + 1j * rng.standard_normal(g.V)
    for L in (p.L1, p.L2):
        B = blocks(g, L, free, sw)
        S = TrajectorySmoother(p, L, free, sw)
        x = S._direct(r)
        assert np.linalg.norm(B @ x - r) <= 1e-9 * np.linalg.norm(r)
        if not S.regularized:
            assert np.allclose(x, Factored(B, ordering="mmd")._direct(r), rtol=0, atol=1e-8 * np.abs(x).max())
        # the band is the trajectory part of L, in individual-major order
        order, band, bw = trajectory_band(p, L)
        z = rng.standard_normal(g.V) + 0j
        T = blocks(g, L, np.ones(g.V, bool), np.zeros(g.V)) - sp.identity(g.V) * 0
        assert np.allclose(band_matvec(band, bw, z[order]), (T @ z)[order])


def test_a_lone_individual_is_regularized_like_factored():
    # two individuals far apart, each alone in its planes: only temporal terms
    from solver import Motion
    t = np.arange(40) / 4.0
    P = np.stack([np.stack([t, 0 * t], 1), np.stack([t, 0 * t + 1e4], 1)], axis=1)
    P[20:, 1] = np.nan
    P[:20, 0] = np.nan
    g = MotionGraph(Motion(P, ["a", "b"], 4.0), sample_every=1)
    p = Problem(g)
    free = np.ones(g.V, bool)
    S = TrajectorySmoother(p, p.L1, free, np.zeros(g.V))
    F = Factored(blocks(g, p.L1, free, np.zeros(g.V)), ordering="mmd")
    assert S.regularized == F.regularized
    r = np.random.default_rng(1).standard_normal(g.V) + 0j
    assert np.all(np.isfinite(S._direct(r)))


def _edit(g):
    life = np.bincount(g.vagent, minlength=g.N)
    vs = g.vertices_of(int(np.argmax(life)))
    return (Constraints().with_point(int(vs[0]), "pin", g.pos[vs[0]])
            .with_point(int(vs[-1]), "pin", g.pos[vs[-1]])
            .with_point(int(vs[len(vs) // 2]), "drag", g.pos[vs[len(vs) // 2]] + 2 + 1j))


def test_exact_iterative_solve_still_matches_direct():
    g = MotionGraph(marching_group(30, 30 * 20, fps=30.0, path="s", jitter=0.05))
    p = Problem(g)
    c = _edit(g)
    it = iterative.prepare(p, c)
    sol = it.solve(it.targets(c))
    ref = direct.prepare(p, c)
    want = ref.solve(ref.targets(c))
    assert sol.info["converged"] and sol.info["residual"] <= iterative.RTOL
    assert np.abs(sol.d - want.d).max() <= 1e-6


def test_pcg_runs_as_with_the_sparse_lu_smoother(monkeypatch):
    # real structure (where the two-grid PCG converges slowly, issue 17): the
    # same iterations and residual as with the old smoother, capped
    g = MotionGraph(real_structured(2))
    p = Problem(g)
    c = _edit(g)
    monkeypatch.setattr(iterative, "MAXITER", 25)
    new = iterative.prepare(p, c).solve(iterative.prepare(p, c).targets(c))
    monkeypatch.setattr(iterative, "TrajectorySmoother",
                        lambda prob, L, free, sw: Factored(blocks(prob.graph, L, free, sw), ordering="mmd"))
    prep = iterative.prepare(p, c)
    old = prep.solve(prep.targets(c))
    assert new.info["iterations"] == old.info["iterations"]
    assert abs(new.info["residual"] - old.info["residual"]) <= 1e-6 * old.info["residual"]
    assert np.abs(new.d - old.d).max() <= 1e-6 * max(1.0, np.abs(old.d).max())
