"""stviz.view.trace: every traced event is one JSON line with the documented
keys (event, wall_event <= wall_rendered, ms, state; a drag's step timings);
seen() reports what the window shows; trace_ready() gives window pixels at
which the named vertices are picked; the trace file (stviz.view.open_trace)
is appended to only when it is a previous trace."""
from __future__ import annotations

import io
import json
import time

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import StvizError  # noqa: E402
from stviz.spacetime import SpaceTimeBuilder  # noqa: E402
from stviz.view import EditorView, open_trace  # noqa: E402
from stviz.view.trace import Trace  # noqa: E402

from test_view import SIZE, UI  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")

KEYS = {"event", "wall_event", "wall_rendered", "ms", "state"}


class TracedUI(UI):
    def __init__(self):
        super().__init__()
        self.out = io.StringIO()
        self.view._trace = self.out

    def records(self):
        return [json.loads(line) for line in self.out.getvalue().splitlines()]


@pytest.fixture
def ui():
    u = TracedUI()
    yield u
    u.close()


def test_the_view_is_a_trace(ui):
    assert isinstance(ui.view, Trace)


def test_each_event_is_one_json_line_with_the_documented_keys(ui):
    t0 = time.perf_counter() - 0.25
    before = time.time()
    ui.view._traced("probe", t0, extra=[1, 2])
    (rec,) = ui.records()
    assert set(rec) == KEYS | {"extra"} and rec["event"] == "probe" and rec["extra"] == [1, 2]
    assert rec["ms"] >= 250 and rec["state"] == ui.session.state
    assert rec["wall_rendered"] - rec["wall_event"] == pytest.approx(rec["ms"] / 1000, abs=1e-3)
    assert before - 0.25 - 1e-3 <= rec["wall_event"] <= rec["wall_rendered"] <= time.time()


def test_a_drag_traces_press_drags_and_release_with_step_timings(ui):
    v = ui.isolated_vertices()[0]
    ui.drag(v, 24, 10, steps=3)
    recs = ui.records()
    assert [r["event"] for r in recs] == ["press", "drag", "drag", "drag", "release"]
    for r in recs:
        assert KEYS <= set(r)
    for r in recs[1:4]:
        assert {"solve", "update", "render"} <= set(r)
    assert "solve" not in recs[0] and "solve" not in recs[-1]


def test_a_key_line_carries_what_the_window_shows(ui):
    ui.key("g")
    (rec,) = ui.records()
    assert rec["event"] == "key g" and rec["seen"] == ui.view.seen()
    seen = rec["seen"]
    assert seen["clips"] == ["motion"] and seen["constraints"] == 0 and seen["closed"] is False
    assert seen["slider"] is True and seen["message"] == ui.view.message.replace("\n", "\n")
    ui.session.set_constraints([("pin", 0, None), ("pin", 1, None)])
    assert ui.view.seen()["constraints"] == 2


def test_no_trace_writes_nothing():
    u = UI()
    try:
        assert u.view._trace is None
        u.view._traced("probe", time.perf_counter())          # nowhere to write: no error
        u.key("g")
    finally:
        u.close()


def test_ready_gives_pixels_where_the_named_vertices_are_picked(ui):
    held = [0, ui.graph.V - 1]
    ui.session.set_constraints([("pin", v, None) for v in held])
    ui.view.trace_ready()
    (rec,) = ui.records()
    assert rec["event"] == "ready" and rec["window"] == list(SIZE) and rec["held"] == held
    assert len(rec["probe"]) >= 4
    h = SIZE[1]
    for v, (x, y) in rec["probe"].items():
        assert 0 <= x < SIZE[0] and 0 <= y < h
        assert ui.view.pick(x, h - 1 - y) == int(v)                # origin top left


def test_the_trace_file_is_appended_to_only_when_it_is_a_trace(tmp_path):
    other = tmp_path / "notes.txt"
    other.write_text("my notes\n")
    with pytest.raises(StvizError, match="not a trace file of stviz"):
        open_trace(other)
    assert other.read_text() == "my notes\n"
    path = tmp_path / "t.jsonl"
    for n in (1, 2):
        fh = open_trace(path)
        u = UI()
        try:
            u.view._trace = fh
            u.view._traced("probe", time.perf_counter(), n=n)
        finally:
            u.close()
            fh.close()
    recs = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["n"] for r in recs] == [1, 2]
