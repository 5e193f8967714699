"""subspace.unique_rows is np.unique(axis=0, return_inverse=True) through one
int64 key: the same rows, order and inverse (negative entries, wide columns,
empty input), and the subspace built with it is the one np.unique builds."""
import numpy as np
import pytest

from solver import MotionGraph
from solver import subspace
from solver.dev.realdata import real_structured


def numpy_unique(a):
    u, inv = np.unique(a, axis=0, return_inverse=True)
    return u, np.asarray(inv).ravel()


@pytest.mark.parametrize("shape,lo,hi", [((500, 4), -3, 4), ((2000, 2), -10**6, 10**6), ((300, 3), 0, 2),
                                         ((1, 4), 5, 6), ((0, 3), 0, 1), ((400, 2), -2**40, 2**40)])
def test_unique_rows_is_numpy_unique(shape, lo, hi):
    a = np.random.default_rng(1).integers(lo, hi, shape)
    u, inv = subspace.unique_rows(a)
    w, winv = numpy_unique(a)
    assert np.array_equal(u, w) and np.array_equal(inv, winv)
    assert np.array_equal(u[inv], a)


def test_subspaces_equal_with_numpy_unique(monkeypatch):
    g = MotionGraph(real_structured(1))
    a = subspace.Subspace(g, 3.0, 3.0)
    t = subspace.TrajectorySubspace(g, 6.0)
    monkeypatch.setattr(subspace, "unique_rows", numpy_unique)
    b = subspace.Subspace(g, 3.0, 3.0)
    s = subspace.TrajectorySubspace(g, 6.0)
    for x, y in ((a.Ps, b.Ps), (a.Pt, b.Pt), (t.Ps, s.Ps)):
        assert x.shape == y.shape and abs(x - y).max() == 0
    assert np.array_equal(a.col_piece, b.col_piece) and np.array_equal(t.col_piece, s.col_piece)
