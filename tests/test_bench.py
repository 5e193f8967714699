"""The benchmark's own rows are solved correctly (timings are reported, not asserted)."""
from solver.dev.bench import bench_size, machine


def test_bench_row_solves_its_constraints():
    row = bench_size(30, 15, repeats=1)
    assert row["vertices"] == 450
    assert row["residual"] < 1e-9
    assert machine()["cores"] >= 1


def test_realistic_edit_row_reports_preview_exact_and_deviation(monkeypatch):
    import solver.dev.bench as B
    monkeypatch.setattr(B, "DIRECT_LIMIT", 500)          # the large-graph path on a small crowd
    import solver.editor as E
    monkeypatch.setattr(E, "DIRECT_LIMIT", 500)
    row = B.bench_edit(60, 20, 8, repeats=1)
    assert row["vertices"] == 1200 and row["constraints"] == 17      # 8 x 2 pins + 1 drag
    assert row["residual"] <= E.RTOL and row["constraint_residual"] < 1e-9
    assert 0 <= row["deviation_pct"] < 5 and row["exact_ms"] > 0
    assert "iterative" in row["solver"]
