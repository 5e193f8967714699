"""solver.dev.bench: the rows `stviz bench` prints, on tiny sizes: each row's
columns are there, the solves it times met their constraints, and the edit row
counts its constraints.  (Numbers only: no timed assertions.)"""
import numpy as np

from solver.dev.bench import (EDIT_TARGETS, SIZES, TARGETS, bench_edit, bench_size, bench_solver,
                              machine)


def test_bench_size_row_on_a_small_graph():
    seen = []
    row = bench_size(6, 4, repeats=1, progress=seen.append)
    assert seen == [row]
    assert row["graph"] == "6x4" and row["vertices"] == 24
    assert row["residual"] < 1e-6                      # the timed solve met its pins and drag
    assert row["target_new_ms"] is None and row["target_drag_ms"] is None
    assert row["solver"].startswith("SuperLU")
    for k in ("build_graph_ms", "open_ms", "new_constraints_ms", "drag_ms"):
        assert np.isfinite(row[k]) and row[k] >= 0


def test_bench_solver_runs_the_sizes_given():
    rows = bench_solver([(4, 3), (5, 2)], repeats=1)
    assert [r["graph"] for r in rows] == ["4x3", "5x2"] and [r["vertices"] for r in rows] == [12, 10]
    assert set(TARGETS) <= set(SIZES)


def test_bench_edit_row_counts_its_constraints():
    row = bench_edit(8, 6, 2, planes="first two", repeats=1, label="tiny")
    assert row["graph"] == "tiny" and row["size"] == "8x6" and row["vertices"] == 48
    assert row["constraints"] == 2 * 2 + 1             # two individuals at two planes, one drag
    assert row["constraint_residual"] < 1e-6
    assert row["exact_ms"] is None and row["deviation_pct"] is None    # direct: no preview
    assert row["targets"] == {} and (50, 132) in EDIT_TARGETS


def test_machine_names_what_it_ran_on():
    m = machine()
    assert set(m) == {"cpu", "cores", "python", "numpy", "scipy", "system"}
    assert m["numpy"] == np.__version__
