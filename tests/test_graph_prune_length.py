"""MotionGraph(prune_length=L) (issue 20 item 6: the window's pruning slider):
no formation edge longer than L metres is left, except the ones added by hand;
L <= 0 or NaN is refused, naming it; the adjustments say it (saved with a scene)."""
import numpy as np
import pytest

from solver import MotionGraph
from solver.dev.synth import marching_group
from solver.errors import StvizError


def test_edges_longer_than_the_length_are_pruned_and_added_ones_kept():
    m = marching_group(9, 91, seed=2, spacing=1.5)
    full = MotionGraph(m)
    length = np.abs(full.pos[full.formation_edges[:, 0]] - full.pos[full.formation_edges[:, 1]])
    L = float(np.median(length))
    g = MotionGraph(m, prune_length=L)
    e = g.formation_edges
    assert len(e) == int((length <= L).sum()) > 0
    assert np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]]).max() <= L
    far = [(int(a), int(b)) for a, b in full.formation_edges
           if abs(full.pos[a] - full.pos[b]) > L][0]
    a, b = far
    g.add_edge(g.ids[g.vagent[a]], g.ids[g.vagent[b]], int(g.vsample[a]))
    assert len(g.formation_edges) == len(e) + 1          # a hand-added edge survives the pruning
    assert g.adjustments()["prune_length"] == L


@pytest.mark.parametrize("bad", [0, -1.0, float("nan")])
def test_a_bad_length_is_refused(bad):
    with pytest.raises(StvizError, match="prune_length"):
        MotionGraph(marching_group(4, 31, seed=1), prune_length=bad)
