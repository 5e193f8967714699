"""The path-memory row of `stviz bench` (issue 17 item 4): solver.dev.bench's
path_memory measures every step of open -> edit -> every frame -> measures ->
resample -> writers on a long real-structured scene, and the command prints
the row and writes it to the JSON."""
import json

import pytest

import solver.dev.bench as B
from stviz.cli import main
from test_commands_bench import EDITS, SOLVER


def test_path_memory_names_each_step_and_its_peak():
    r = B.path_memory(2)
    names = [s["step"] for s in r["steps"]]
    assert names[:3] == ["make the scene, write it (.csv)", "open (.csv)", "graph + energies"]
    assert {"write .csv", "write .txt", "write .sqlite", "resample (§6 splines)"} <= set(names)
    peaks = [s["peak_mb"] for s in r["steps"]]
    if peaks[0] is not None:                          # VmHWM (Linux): never falls
        assert peaks == sorted(peaks) and r["peak_mb"] == peaks[-1]
    assert r["dense_mb"] == pytest.approx(r["frames"] * r["individuals"] * 16 / 2 ** 20)
    assert r["samples"] < r["frames"] * r["individuals"] / 5     # people come and go
    assert r["state"] == "exact" and r["vertices"] > 0


def test_the_command_prints_the_row_and_writes_it(monkeypatch, tmp_path, capsys):
    row = {"copies": 40, "frames": 21865, "individuals": 11640, "samples": 459160, "vertices": 230000,
           "dense_mb": 3883.5, "motion_mb": 7.2, "peak_mb": 900.0, "state": "exact",
           "steps": [{"step": "open (.csv)", "s": 1.5, "peak_mb": 300.0},
                     {"step": "write .sqlite", "s": 2.0, "peak_mb": 900.0}]}
    asked = []
    monkeypatch.setattr(B, "machine", lambda: {"cpu": "c", "cores": 2, "python": "3", "numpy": "1",
                                               "scipy": "1"})
    monkeypatch.setattr(B, "bench_solver", lambda sizes, repeats, progress=None: SOLVER)
    monkeypatch.setattr(B, "bench_edits", lambda **kw: EDITS)
    monkeypatch.setattr(B, "bench_path_memory", lambda large=False: asked.append(large) or row)
    out = tmp_path / "b.json"
    assert main(["bench", "--no-view", "--no-postprocess", "--large", "-o", str(out)]) == 0
    assert asked == [True]
    assert json.loads(out.read_text())["path_memory"] == row
    said = capsys.readouterr().out
    assert "a dense (F, N, 2) copy would be 3884 MB" in said and "write .sqlite" in said
