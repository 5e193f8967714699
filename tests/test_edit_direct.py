"""solver/edit/direct.py: prepare(problem, constraints) -> Prepared, measured (see
tests/edit_common.check_strategy: constraints hold, pieces untouched or
translated, step 1 is the constrained minimum, new targets on the prepared
structure equal a fresh prepare, solves never change the Prepared)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from edit_common import check_strategy  # noqa: E402
from solver.edit import direct  # noqa: E402


def test_the_direct_strategy_keeps_its_contract():
    prep, _ = check_strategy(direct, 1e-9)
    assert prep.mode == "schur"

