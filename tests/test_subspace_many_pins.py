"""The reduced system (solver.subspace.Reduced) with many point constraints, as
when a whole plane is pinned: beyond Y_MAX_COLUMNS it keeps no dense response
block (which took one back-substitution per constrained vertex: 25 s for the
2 000 pins of two planes of 1 000), and each preview move does one
back-substitution instead.  The answer is the same."""
import numpy as np
import pytest

import solver.editor as E
import solver.subspace as S
import solver.subspace_base as W
from solver import Editor, MotionGraph
from solver.dev.synth import marching_group

SHIFT = 2.0 - 1.5j


def _plane_edit(g, ed):
    """Pins on every vertex of two planes, and a drag of a vertex between them."""
    a, b = 3, g.T - 4
    for s in (a, b):
        for v in g.plane(s):
            ed.pin(int(g.ids[g.vagent[v]]), s)
    mid = g.plane(g.T // 2)
    v = int(mid[len(mid) // 2])
    z = g.pos[v] + SHIFT
    ed.drag(int(g.ids[g.vagent[v]]), int(g.vsample[v]), (z.real, z.imag))


class CountingLU:
    def __init__(self, lu):
        self.lu, self.calls, self.columns = lu, 0, 0
        self.shape = lu.shape

    def solve(self, b):
        self.calls += 1
        self.columns += 1 if np.ndim(b) == 1 else np.shape(b)[1]
        return self.lu.solve(b)


@pytest.fixture
def graph():
    return MotionGraph(marching_group(120, 30 * 30, fps=30.0, path="s", jitter=0.05))   # 3 600 vertices


def _preview(g, monkeypatch, y_max):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    monkeypatch.setattr(S, "Y_MAX_COLUMNS", y_max)
    monkeypatch.setattr(W, "WOODBURY_MAX_RANK", -1)         # both on A~'s own factor
    ed = Editor(g)
    _plane_edit(g, ed)
    ed.solve(preview=True)
    assert ed.stats["state"] == "preview"
    return ed


def test_many_pins_give_the_same_preview_without_the_dense_block(graph, monkeypatch):
    kept = _preview(graph, monkeypatch, 10 ** 6)             # the dense block, as before
    per_move = _preview(graph, monkeypatch, 0)              # one back-substitution per move
    assert kept.n_constraints == per_move.n_constraints >= 241
    assert np.max(np.abs(kept.d - per_move.d)) <= 1e-9 * abs(SHIFT)
    assert per_move.constraint_residual() < 1e-9            # the pins and the drag hold
    # and the preview is close to the exact answer on this plane-pinned edit
    exact = per_move.d.copy()
    per_move.solve()
    assert per_move.stats["state"] == "exact" and per_move.stats["residual"] <= E.RTOL
    dev = np.sqrt(np.mean(np.abs(exact - per_move.d) ** 2)) / abs(SHIFT)
    assert dev < 0.05


def test_a_plane_of_pins_costs_no_back_substitution_per_pin(graph, monkeypatch):
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    monkeypatch.setattr(S, "Y_MAX_COLUMNS", 64)             # this small crowd's planes hold 120
    made = []
    real_factor = S._factor

    def counting_factor(M, nd=False):
        lu = CountingLU(real_factor(M, nd))
        made.append(lu)
        return lu
    monkeypatch.setattr(S, "_factor", counting_factor)
    ed = Editor(graph)
    _plane_edit(graph, ed)
    ed.solve(preview=True)
    m = ed.n_constraints
    assert m > S.Y_MAX_COLUMNS                              # this edit is beyond the dense block
    before = [lu.columns for lu in made]
    z = graph.pos[ed.dragged()[0]] + 2 * SHIFT
    v = ed.dragged()[0]
    ed.drag(int(graph.ids[graph.vagent[v]]), int(graph.vsample[v]), (z.real, z.imag))
    ed.solve(preview=True)                                  # a drag move: same structure
    per_move = sum(lu.columns for lu in made[:len(before)]) - sum(before)
    assert len(made) == len(before)                         # nothing refactored
    assert 1 <= per_move <= 4                               # one per step (two steps), not one per pin
    assert all(lu.columns < m for lu in made)               # never m back-substitutions at once
