"""solver/edit/cluster.py: one cluster's Schur data.  Measured: Z held as its
distinct columns (a point's x and y rows share one) equals L_A^-1 Gamma solved
column by column; the step solve holds every constraint row; and a step's
extra columns are the plain back-substitutions L_A^-1 B."""
import numpy as np
import scipy.sparse as sp

from solver import MotionGraph
from solver.dev.synth import marching_group
from solver.edit import Constraints, Problem, pieces
from solver.edit import constraints as C


def _setup():
    g = MotionGraph(marching_group(6, 301, seed=2))
    p = Problem(g)
    mid = g.V // 2
    c = Constraints().with_point(0, "pin", g.pos[0]).with_point(mid, "drag", g.pos[mid] + 1 + 1j)
    c = c.with_point(g.V - 1, "pin", g.pos[g.V - 1])
    c = c.with_general(C.velocity(g, g.ids[2], 5, (0.4, -0.1)))
    prep = pieces.prepare(p, c)
    (key, cl, kpos), = prep.clusters
    return g, p, c, prep, cl


def test_z_as_distinct_columns_is_the_inverse_applied_to_gamma():
    g, p, c, prep, cl = _setup()
    cache = prep.cache
    for s in (1, 2):
        st, _ = cl.step(cache, s)
        Z = st.Zc @ st.Fm
        (piece,) = cl.pieces
        fac = cache.factor(piece, s)
        Gam = cl.GamH.conj().T.toarray()
        ref = fac.solve(Gam)
        assert np.abs(Z - ref).max() <= 1e-9 * np.abs(ref).max()
        # the x and y rows of one point share a column: two rows, one column
        singles = {int(vv[0]) for vv, _ in cl._allc if len(vv) == 1}
        assert st.Zc.shape[1] == len(singles) + sum(len(vv) != 1 for vv, _ in cl._allc)


def test_a_step_holds_the_rows_and_solves_extra_columns():
    g, p, c, prep, cl = _setup()
    cache = prep.cache
    t = prep.targets(c)
    d = prep.solve(t).d
    rows = np.array([np.real(np.vdot(cc, d[vv])) for vv, cc in prep.layout.cols])
    assert len(rows) == 8 and np.abs(rows - t.h).max() < 1e-9      # Re(gamma^H d) = h on every row
    rng = np.random.default_rng(0)
    B = rng.standard_normal((len(cl.verts), 3)) + 0j
    _, X = cl.step(cache, 2, B)
    (piece,) = cl.pieces
    L = cache.matrix(piece, 2)
    a, b = p.anchors
    anchor = np.zeros(len(cl.verts))
    anchor[cache.local[[a[piece], b[piece]]]] = 1
    M = L + sp.diags(cache.sA[2] * anchor)
    assert np.abs(M @ X - B).max() <= 1e-9 * np.abs(B).max()
