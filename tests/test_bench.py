"""The benchmark's own rows are solved correctly (timings are reported, not asserted)."""
from solver.bench import bench_size, machine


def test_bench_row_solves_its_constraints():
    row = bench_size(30, 15, repeats=1)
    assert row["vertices"] == 450
    assert row["residual"] < 1e-9
    assert machine()["cores"] >= 1
