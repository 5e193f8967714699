"""solver/editor.py: the Editor facade over solver/edit/ - no undo history, a
re-sync of unchanged constraints reuses the prepared solve, memory O(changes)."""
import tracemalloc

import numpy as np

import solver.editor as E
from solver import Editor, MotionGraph
from solver.edit.results import SolveStats
from solver.dev.synth import marching_group


def resync(ed, g, items):
    """What stviz.session does on every change: clear, put every constraint back."""
    ed.clear(history=False)
    for v, t in items:
        ed.pin(g.ids[g.vagent[v]], int(g.vsample[v]), at=(t.real, t.imag))


def test_re_putting_400_pins_keeps_no_history_and_reuses_the_factor():
    g = MotionGraph(marching_group(40, 301, seed=1))
    items = [(int(v), g.pos[v]) for v in range(0, g.V, max(1, g.V // 400))][:400]
    ed = Editor(g)
    resync(ed, g, items)
    ed.solve()
    assert ed.stats.refactored and ed.stats.mode == "eliminate"
    tracemalloc.start()
    base = tracemalloc.take_snapshot()
    for k in range(5):
        resync(ed, g, items)
        ed.solve()
        assert not ed.stats.refactored
    grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(base, "filename"))
    tracemalloc.stop()
    assert grown < 2_000_000, f"{grown} bytes kept by 5 re-syncs of 400 pins"
    assert not hasattr(ed, "_history") and len(ed.constraints) == len(items)


def test_stats_are_a_solve_stats_and_the_strategy_follows_the_limits(monkeypatch):
    g = MotionGraph(marching_group(6, 121, seed=3))
    ed = Editor(g)
    ed.pin(0, 0)
    ed.solve()
    assert isinstance(ed.stats, SolveStats) and ed.stats["mode"] == "schur"
    monkeypatch.setattr(E, "DIRECT_LIMIT", 10)
    ed.drag(1, g.T - 1, (14.0, 0.0))
    ed.solve(preview=True)
    assert ed.stats.mode == "iterative" and ed.stats.state == "preview"
    ed.solve()
    assert ed.stats.state == "exact" and ed.stats.residual <= E.RTOL


def test_a_failed_solve_shows_the_original_and_the_next_one_works():
    g = MotionGraph(marching_group(6, 121, seed=3))
    ed = Editor(g)
    ed.drag(0, 1, (3.0, 3.0))
    ed.solve()
    ed.constrain_line(0, 1, (0.0, 0.0), (1.0, 0.0))       # a drag and a line on one vertex
    try:
        ed.solve()
    except Exception as e:                                  # noqa: BLE001
        assert "conflict" in str(e)
    else:
        raise AssertionError("the conflict was not reported")
    assert np.all(ed.d == 0)
    ed.clear()
    ed.pin(0, 1, at=(3.0, 3.0))
    ed.solve()
    assert ed.constraint_residual() < 1e-12
