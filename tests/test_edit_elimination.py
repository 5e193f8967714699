"""solver/edit/elimination.py: prepare(problem, constraints) -> Prepared, measured (see
tests/edit_common.check_strategy: constraints hold, pieces untouched or
translated, step 1 is the constrained minimum, new targets on the prepared
structure equal a fresh prepare, solves never change the Prepared)."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from edit_common import check_strategy, constrained, three_pieces  # noqa: E402
from solver.edit import Problem, direct, elimination  # noqa: E402


def test_the_elimination_strategy_keeps_its_contract():
    prep, _ = check_strategy(elimination, 1e-9)
    assert prep.mode == "eliminate"


def test_direct_and_elimination_agree():
    g = three_pieces()
    c = constrained(g)
    p = Problem(g)
    a, b = (m.prepare(p, c) for m in (direct, elimination))
    assert np.max(np.abs(a.solve(a.targets(c)).d - b.solve(b.targets(c)).d)) < 1e-9
