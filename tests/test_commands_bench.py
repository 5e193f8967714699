"""stviz.commands.bench (`stviz bench`): the output is checked before any
timing; what the benchmarks return is printed as aligned tables and written
as JSON unchanged; --repeats out of range is one line (exit 2).  The
benchmarks themselves are replaced by stand-ins here (their numbers are
solver.dev.bench's, tested in test_bench.py): this tests the command."""
from __future__ import annotations

import json

import pytest

import solver.dev.bench as B
from stviz.cli import main
from stviz.commands.bench import _fmt, table

MACHINE = {"cpu": "test cpu", "cores": 2, "python": "3", "numpy": "1", "scipy": "1"}
SOLVER = [{"graph": "5x10", "vertices": 50, "open_ms": 1.25, "new_constraints_ms": 0.5,
           "target_new_ms": 10.0, "drag_ms": 0.1, "target_drag_ms": 5.0, "solver": "direct"}]
EDITS = [{"size": "5x10", "graph": "marching", "vertices": 50, "constraints": 3, "open_ms": 2.0,
          "new_set_ms": 1.0, "drag_ms": 0.2, "exact_ms": None, "deviation_pct": 0.0,
          "iterations": [3, 4], "rss_mb": 10.0, "solver": "direct", "targets": {"open_ms": 100.0}}]


@pytest.fixture
def stand_ins(monkeypatch):
    calls = []
    monkeypatch.setattr(B, "machine", lambda: MACHINE)
    monkeypatch.setattr(B, "bench_solver", lambda sizes, repeats, progress=None:
                        calls.append(("solver", len(sizes), repeats)) or SOLVER)
    monkeypatch.setattr(B, "bench_edits", lambda **kw: calls.append(("edits", kw["quick"])) or EDITS)
    return calls


def test_the_results_are_printed_and_written_as_json(stand_ins, tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["bench", "--quick", "--no-view", "--no-postprocess", "--repeats", "2", "-o", str(out)]) == 0
    assert stand_ins == [("solver", 3, 2), ("edits", True)]
    data = json.loads(out.read_text())
    assert data == {"machine": MACHINE, "solver": SOLVER, "edits": EDITS}
    said = capsys.readouterr().out
    assert said.startswith("machine: test cpu, 2 cores") and f"wrote {out}" in said
    assert "1.2" in said and "3/4" in said                 # open_ms, the PCG iterations


def test_the_output_is_refused_before_any_timing(stand_ins, tmp_path, capsys):
    for bad in (tmp_path / "no" / "b.json", tmp_path):
        assert main(["bench", "--quick", "--no-view", "--no-postprocess", "-o", str(bad)]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert stand_ins == [] and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("n", ["0", "-3", "many", "10001"])
def test_repeats_out_of_range_is_one_line(n, capsys):
    assert main(["bench", "--repeats", n]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("stviz: error: --repeats must be")


def test_table_aligns_its_columns_and_formats_values():
    rows = [{"a": 1.234, "b": None, "c": "long text"}, {"a": 10.0, "b": 7, "c": "x"}]
    t = table(rows, [("A", "a"), ("B", "b"), ("C", lambda r: r["c"].upper())])
    lines = t.splitlines()
    assert len(lines) == 4 and len({len(line) for line in lines}) == 1
    assert lines[2].split() == ["1.2", "-", "LONG", "TEXT"] and lines[3].split() == ["10.0", "7", "X"]
    assert _fmt(None) == "-" and _fmt(2.25, 2) == "2.25" and _fmt(3) == "3"
