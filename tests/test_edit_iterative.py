"""solver/edit/iterative.py: the large-graph strategy (subspace preview, two-level
PCG), measured on a small graph (prepare is called directly: no size limit)."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from edit_common import check_strategy, constrained, three_pieces  # noqa: E402
from solver.edit import Problem, direct, iterative  # noqa: E402


def test_the_iterative_strategy_keeps_its_contract():
    prep, _ = check_strategy(iterative, 1e-6)
    assert prep.mode == "iterative"


def test_exact_solve_reaches_rtol_and_the_direct_answer_and_the_preview_is_close():
    g = three_pieces()
    c = constrained(g)
    p = Problem(g)
    it = iterative.prepare(p, c)
    exact = it.solve(it.targets(c))
    assert exact.info["residual"] <= iterative.RTOL and all(n > 0 for n in exact.info["iterations"])
    ref = direct.prepare(p, c)
    d_ref = ref.solve(ref.targets(c)).d
    assert np.max(np.abs(exact.d - d_ref)) < 1e-6
    preview = it.solve(it.targets(c), preview=True)
    for v, t in c.targets().items():                      # points exact in the preview too
        assert abs(g.pos[v] + preview.d[v] - t) < 1e-9
    assert np.max(np.abs(preview.d - d_ref)) < 0.1 * np.max(np.abs(d_ref))
    assert "residual" not in preview.info


def test_a_warm_start_from_the_preview_gives_the_same_answer():
    g = three_pieces()
    c = constrained(g)
    it = iterative.prepare(Problem(g), c)
    t = it.targets(c)
    pv = it.solve(t, preview=True)
    cold, warm = it.solve(t), it.solve(t, warm=(pv.d1, pv.d))
    assert np.max(np.abs(cold.d - warm.d)) < 1e-6
