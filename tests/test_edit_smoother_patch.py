"""solver/edit/smoother.py: a constraint set's trajectory smoother is the per-graph
band factor with only its own individuals' blocks factored anew (issue 17: the
whole factor and its check cost 0.5 s per step and set at 1M vertices); that
factor is the whole band's factor, on synthetic and real-structured graphs."""
import numpy as np
import pytest

from solver import MotionGraph
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.edit import Problem
from solver.edit import smoother as SM


@pytest.mark.parametrize("which", ["real", "synthetic"])
def test_the_patched_factor_is_the_whole_factor(which, monkeypatch):
    g = MotionGraph(real_structured(2) if which == "real"
                    else marching_group(30, 30 * 20, fps=30.0, path="s", jitter=0.05))
    p = Problem(g)
    rng = np.random.default_rng(5)
    free = np.ones(g.V, bool)
    free[rng.choice(g.V, 12, replace=False)] = False           # a few constrained vertices
    sw = np.zeros(g.V)
    sw[rng.choice(g.V, 3, replace=False)] = 2.5                  # and springs
    r = rng.standard_normal(g.V) + 1j * rng.standard_normal(g.V)
    for L in (p.L1, p.L2):
        assert SM.trajectory_factor(p, L) is not None           # this graph's band factors
        patched = SM.TrajectorySmoother(p, L, free, sw)
        assert patched.cb is not SM.trajectory_factor(p, L)[0]  # a copy: the per-graph one unchanged
        monkeypatch.setattr(SM, "PATCH_MAX_BLOCKS", -1)         # the whole band, as before
        whole = SM.TrajectorySmoother(p, L, free, sw)
        monkeypatch.undo()
        assert np.max(np.abs(patched.cb - whole.cb)) <= 1e-12 * np.max(np.abs(whole.cb))
        assert np.linalg.norm(patched._direct(r) - whole._direct(r)) <= 1e-10 * np.linalg.norm(whole._direct(r))
    # the per-graph factor is made once per step
    f = SM.trajectory_factor(p, p.L1)
    assert SM.trajectory_factor(p, p.L1) is f


def test_a_set_touching_many_individuals_factors_the_whole_band(monkeypatch):
    g = MotionGraph(marching_group(12, 30 * 10, fps=30.0, path="s", jitter=0.05))
    p = Problem(g)
    free = np.ones(g.V, bool)
    free[g.plane(0)] = False                                     # every individual touched
    monkeypatch.setattr(SM, "PATCH_MAX_BLOCKS", 5)
    calls = []
    real = SM.TrajectorySmoother._patched

    def spy(self, *a):
        out = real(self, *a)
        calls.append(out is None)
        return out
    monkeypatch.setattr(SM.TrajectorySmoother, "_patched", spy)
    S = SM.TrajectorySmoother(p, p.L1, free, np.zeros(g.V))
    assert calls == [True]                                        # fell back to the whole band
    x = S._direct(np.ones(g.V, complex))
    assert np.all(np.isfinite(x)) and np.allclose(x[~free], 1.0)
