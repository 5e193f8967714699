"""solver/edit/results.py: SolveStats (a dataclass read also as the old dict) and
the background exact solve as data (ExactJob, ExactSolution)."""
import numpy as np
import pytest

from solver import Editor, MotionGraph
from solver.edit.results import SolveStats
from solver.dev.synth import marching_group


def test_solve_stats_read_as_a_mapping_with_absent_fields_absent():
    s = SolveStats(state="preview", mode="iterative", refactored=True)
    assert s["state"] == "preview" and s.get("state", "exact") == "preview"
    assert "residual" not in s and s.get("residual") is None
    with pytest.raises(KeyError):
        s["residual"]
    assert SolveStats().get("state", "exact") == "exact"    # before any solve
    assert dict(s.items()) == {"state": "preview", "mode": "iterative", "refactored": True}


def test_an_exact_job_is_the_exact_solve_of_its_snapshot():
    g = MotionGraph(marching_group(6, 121, seed=3))
    ed = Editor(g)
    ed.pin(0, 0)
    ed.drag(2, g.T - 1, (12.0, 1.0))
    ed.solve()
    job = ed.exact_job()
    sol = job.run()
    assert sol.constraints is job.constraints and np.array_equal(sol.d, ed.d)
    assert ed.adopt(sol) and ed.stats["state"] == "exact"
