"""stviz.bench_view.drag_step_timing on a tiny crowd: the numbers describe the
graph it dragged on (V, T, N), each step's parts add up within its total, a
drag session does not refactor per move, and the GL renderer is named.  (No
speed is asserted: speed is `stviz bench`'s to show.)"""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from solver.dev.synth import marching_group
from solver.graph import MotionGraph
from stviz.bench_view import _gl_renderer, drag_step_timing

pytestmark = pytest.mark.usefixtures("rendering")


def test_a_tiny_drag_bench_reports_its_graph_and_consistent_parts():
    m = marching_group(5, 61, fps=10, path="s", spacing=2.0)
    r = drag_step_timing(repeats=4, size=(320, 240), motion=m, sample_every=10)
    g = MotionGraph(m, sample_every=10)
    assert (r["V"], r["T"], r["N"]) == (g.V, g.T, g.N) and r["size"] == "320x240"
    for k in ("total", "total_p90", "cpu", "solve", "update", "render", "first_move", "release",
              "still_render"):
        assert r[k] >= 0, k
    assert r["total_p90"] >= r["total"]
    assert r["solve"] + r["update"] + r["render"] <= r["total"] * 3 + 1e-6   # medians of parts
    assert r["refactored_per_move"] is False
    assert r["exact_after_release"] is None                 # a small graph: solved on release
    assert isinstance(r["gl_renderer"], str) and r["gl_renderer"]


def test_the_renderer_string_is_read_from_the_capabilities():
    rw = SimpleNamespace(ReportCapabilities=lambda: "OpenGL vendor string:  X\n"
                                                    "OpenGL renderer string:  llvmpipe (LLVM)\n")
    assert _gl_renderer(rw) == "llvmpipe (LLVM)"
    assert _gl_renderer(SimpleNamespace(ReportCapabilities=lambda: "")) == "unknown"
