"""solver/edit/banded.py: the banded strategy (subspace preview, exact by elimination)."""
import numpy as np
import pytest

from solver import MotionGraph
from solver.dev.realdata import real_structured
from solver.dev.synth import marching_group
from solver.edit import Constraints, Problem, banded, elimination


def test_estimated_fill_is_the_time_band_sum_over_plane_sizes():
    m = marching_group(5, 91)
    P = np.array(m.positions)
    P[:30, :2] = np.nan                            # plane 0 holds 3, the others 5
    g = MotionGraph(m.with_(positions=P))
    n = banded.plane_sizes(g)
    assert n.tolist() == [3, 5, 5, 5]
    assert banded.estimated_fill(g) == 3 * 8 + 5 * 10 + 5 * 10 + 5 * 5


def test_a_real_crowd_is_narrow_and_a_full_formation_is_not():
    real = MotionGraph(real_structured(2))
    full = MotionGraph(marching_group(100, 61 * 30, fps=30))
    per_vertex = lambda g: banded.estimated_fill(g) / g.V
    assert 3 * per_vertex(real) < per_vertex(full)          # small planes: a thin band


def test_banded_exact_equals_elimination_and_the_preview_keeps_point_constraints():
    g = MotionGraph(marching_group(6, 241, fps=30, path="s", jitter=0.05, seed=2))
    p = Problem(g)
    c = Constraints().with_point(0, "pin", g.pos[0]).with_point(40, "drag", g.pos[40] + 1 + 0.5j)
    prep = banded.prepare(p, c)
    ref = elimination.prepare(p, c).solve(elimination.prepare(p, c).targets(c))
    sol = prep.solve(prep.targets(c))
    assert prep.mode == "banded" and sol.info["converged"]
    np.testing.assert_allclose(sol.d, ref.d, rtol=0, atol=1e-9)
    pv = prep.solve(prep.targets(c), preview=True)
    assert abs(pv.d[40] - (1 + 0.5j)) < 1e-9 and abs(pv.d[0]) < 1e-9   # exact at the handles
    assert np.sqrt(np.mean(np.abs(pv.d - sol.d) ** 2)) < 0.1 * abs(1 + 0.5j)
