"""solver/dev/compare.py: the large-path candidates' harness (the bench's edits)."""
import numpy as np

from solver import MotionGraph
from solver.dev import compare
from solver.dev.realdata import real_structured
from solver.edit import Problem, elimination


def test_the_real_edit_pins_the_longest_present_at_their_ends_and_drags_another():
    g = MotionGraph(real_structured(2))
    c, v = compare.real_edit(g, n_pinned=5)
    kinds = {w: k for w, (k, _) in c.points.items()}
    pins = [w for w, k in kinds.items() if k == "pin"]
    assert kinds[v] == "drag" and len(pins) == 10
    life = np.bincount(g.vagent, minlength=g.N)
    who = set(g.vagent[pins].tolist())
    assert len(who) == 5 and min(life[list(who)]) >= np.sort(life)[-5]
    assert g.vagent[v] not in who
    for a in who:                                  # each at its own first and last plane
        s = sorted(g.vsample[w] for w in pins if g.vagent[w] == a)
        mine = g.vsample[g.vagent == a]
        assert s == [mine.min(), mine.max()]


def test_a_candidate_row_measures_its_error_against_the_reference():
    g = MotionGraph(real_structured(1))
    c, v = compare.real_edit(g, n_pinned=3)
    p = Problem(g)
    e = elimination.prepare(p, c)
    ref = e.solve(e.targets(c)).d
    row = compare.run_candidate("elimination", elimination, p, c, ref)
    assert row["err_m"] < 1e-9 and row["converged"]
    assert row["prev_rms_pct"] < 1e-6                # a direct strategy's preview is exact
    shifted = ref.copy()
    shifted[v] += 0.1
    assert compare.run_candidate("elimination", elimination, p, c, shifted)["err_m"] >= 0.1 - 1e-9
