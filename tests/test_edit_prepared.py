"""solver/edit/prepared.py: the shared two-step solve of a Prepared."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from edit_common import constrained, three_pieces  # noqa: E402
from solver import StvizError  # noqa: E402
from solver.edit import Problem, direct  # noqa: E402
from solver.edit.prepared import layout_for  # noqa: E402


def test_targets_of_another_structure_are_refused():
    g = three_pieces()
    c = constrained(g)
    prep = direct.prepare(Problem(g), c)
    with pytest.raises(StvizError, match="structure differs"):
        prep.targets(c.without_point(g.vertex(0, 0)))


def test_step_two_starts_from_step_one_and_without_it_d_is_d1():
    g = three_pieces()
    c = constrained(g)
    both = direct.prepare(Problem(g), c)
    one = direct.prepare(Problem(g, scale_compensation=False), c)
    s2, s1 = both.solve(both.targets(c)), one.solve(one.targets(c))
    assert np.array_equal(s2.d1, s1.d1) and np.array_equal(s1.d, s1.d1)
    assert s2.rotations is not None and s1.rotations is None
    assert np.max(np.abs(s2.d - s2.d1)) > 1e-6             # step 2 changed something


def test_layout_for_checks_the_rows_before_any_factoring():
    g = three_pieces()
    c = constrained(g)
    z = g.pos[g.vertex(2, 4)]
    from solver.edit import constraints as C
    bad = c.with_general(C.line(g, 2, 4, (z.real, z.imag + 1.3), (1.0, 0.2)))   # parallel, 1 m on
    with pytest.raises(StvizError, match="conflict"):
        layout_for(Problem(g), bad)
