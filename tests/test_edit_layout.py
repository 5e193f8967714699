"""solver/edit/layout.py: which pieces are solved, translated or left alone, and
the rows Re(gamma^H d) = h of a constraint set."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from edit_common import constrained, three_pieces  # noqa: E402
from solver.edit.layout import Layout, Targets  # noqa: E402


def test_pieces_are_solved_translated_or_left_alone():
    g = three_pieces()
    assert g.n_components == 3
    c = constrained(g)
    lay = Layout(g, c)
    p0, p3, p6 = (int(g.component[g.vertex(a, 0)]) for a in (0, 3, 6))
    assert lay.solve[p0] and not lay.solve[p3] and not lay.solve[p6]
    assert lay.translate == {p3: g.vertex(3, 2)}
    assert lay.K.tolist() == sorted([g.vertex(0, 0), g.vertex(1, g.T - 1)])


def test_rows_are_points_first_then_general_and_h_measures_the_displacement():
    g = three_pieces()
    c = constrained(g)
    lay = Layout(g, c)
    t = Targets(g, lay, c)
    assert lay.n_points == 4 and len(lay.cols) == 5 and len(t.h) == 5
    assert lay.labels[0].startswith("pin of individual 0") and lay.labels[4].startswith("line constraint")
    d = np.zeros(g.V, complex)
    for v, target in t.fixed.items():
        d[v] = target - g.pos[v]
    # point rows: Re(gamma^H d) = h exactly for the wanted displacement
    for (vv, cc), h in zip(lay.cols[:4], t.h[:4]):
        assert abs(float((np.conj(cc) @ d[vv]).real) - h) < 1e-12
    # the line row: 0.3 m across (scaled by the direction's normal)
    assert abs(abs(t.h[4]) - 0.3 / np.hypot(1, 0.2)) < 1e-12


def test_translated_pieces_move_rigidly_and_springs_follow_the_first_put_point():
    g = three_pieces()
    c = constrained(g)
    lay = Layout(g, c)
    t = Targets(g, lay, c)
    d = t.finish(g, lay, np.zeros(g.V, complex))
    piece = g.component == g.component[g.vertex(3, 2)]
    assert np.allclose(d[piece], 0.5 - 1j) and np.all(d[~piece] == 0)
    spring = np.zeros(g.V, bool)
    spring[g.vertex(4, 0)] = True                       # a spring in agent 3's piece
    tau = t.prior_translation(g, spring)
    assert np.allclose(tau[piece], 0.5 - 1j) and np.all(tau[~piece] == 0)
