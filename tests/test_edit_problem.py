"""solver/edit/problem.py: the energies of Eq. 4 and Eq. 9, once per graph."""
import threading

import numpy as np
import pytest

from solver import MotionGraph, StvizError
from solver.edit.problem import Problem
from solver.dev.synth import marching_group


@pytest.fixture(scope="module")
def problem():
    return Problem(MotionGraph(marching_group(6, 61, seed=2)))


def test_the_quadratic_forms_are_hermitian_psd(problem):
    for L in (problem.L1, problem.L2):
        assert abs(L - L.conj().T).max() < 1e-12
        x = np.random.default_rng(0).standard_normal((problem.V, 3)) @ [1, 1j, 0]
        assert float(np.vdot(x, L @ x).real) >= -1e-9


def test_similarity_motions_of_the_whole_graph_cost_no_step_one_energy(problem):
    g = problem.graph
    d = (np.exp(0.4j) * 1.3 - 1) * g.pos + (2 - 1j)         # rotate, scale, translate
    assert problem.energy(d, 1) < 1e-9 * max(1.0, float(np.vdot(d, d).real))
    assert problem.energy(np.zeros(g.V, complex), 2) == 0.0


def test_step_two_measures_edges_against_the_fits(problem):
    """E2 of a rotation of the whole graph: against r = 1 (no fits) its edges are
    off, against the fits of that very rotation they cost nothing (Eq. 8, 10)."""
    g = problem.graph
    d = (np.exp(0.3j) - 1) * g.pos
    r = problem.fit.rotations(d, displacement=True)
    assert problem.energy(d, 2) > 1e-3
    assert problem.energy(d, 2, rotations=r) < 1e-9


def test_the_per_graph_factor_is_built_once_even_from_two_threads(problem):
    out = []
    jobs = [threading.Thread(target=lambda: out.append(problem.base())) for _ in range(3)]
    for j in jobs:
        j.start()
    for j in jobs:
        j.join()
    assert len(out) == 3 and all(o is out[0] for o in out) and set(out[0]) == {1, 2}


def test_bad_inputs_are_named():
    g = MotionGraph(marching_group(3, 31, seed=1))
    with pytest.raises(StvizError, match="temporal_c must have"):
        Problem(g, temporal_c=np.zeros(2))
    with pytest.raises(StvizError, match="step must be 1 or 2"):
        Problem(g).energy(np.zeros(g.V, complex), 3)
