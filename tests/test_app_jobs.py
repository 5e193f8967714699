"""stviz.app.jobs: the background exact solve of a session, and the only place in
stviz that starts threads.  Measured: the answer is adopted when nothing
changed, refused when the session's constraints changed while it ran (random
session gestures interleaved, large-graph path forced), a failing job is
reported, a cancelled one is dropped."""
from __future__ import annotations

import ast
import threading
from pathlib import Path

import numpy as np
import pytest

import solver.editor as E
from solver.edit.iterative import IterativePrepared
from solver.dev.synth import marching_group
from stviz.app.jobs import ExactSolve
from stviz.app.session import Session

ROOT = Path(__file__).resolve().parents[1] / "stviz"


@pytest.fixture
def large(monkeypatch):
    """A session on the large-graph path (the preview is not the exact answer)."""
    monkeypatch.setattr(E, "DIRECT_LIMIT", 100)
    ses = Session.for_motion(marching_group(12, 301, fps=30, path="s", jitter=0.05, seed=3))
    g = ses.graph
    ses.set_constraints([("pin", int(g.vid[0, 0]), None)])
    return ses


def test_an_unchanged_session_adopts_the_exact_answer(large):
    g = large.graph
    v = int(g.vid[-1, 4])
    large.end_drag({v: g.pos[v] + 1.5j}, background=True)
    assert large.state == "preview"
    preview = large.positions.copy()
    job = ExactSolve(large)
    assert job.poll() is None and not job.running
    job.start()
    assert job.running
    assert job.wait() == "adopted" and not job.running
    assert large.state == "exact" and job.seconds >= 0 and job.error is None
    assert not np.allclose(large.positions, preview)
    assert abs(large.positions[v] - (g.pos[v] + 1.5j)) < 1e-6      # the drag is held exactly
    assert job.poll() is None                                       # an outcome is given once


@pytest.mark.parametrize("seed", range(4))
def test_gestures_while_it_runs_never_raise_and_a_stale_answer_is_refused(large, monkeypatch, seed):
    """The worker is held inside its solve while the main thread pins, drags,
    releases, undoes and previews through the session; the answer is refused
    and what is shown stays the session's own preview."""
    go, inside = threading.Event(), threading.Event()
    real = IterativePrepared.solve

    def held(self, *a, **k):
        if threading.current_thread() is not threading.main_thread():
            inside.set()
            go.wait(30)
        return real(self, *a, **k)
    monkeypatch.setattr(IterativePrepared, "solve", held)
    rng = np.random.default_rng(seed)
    g = large.graph
    v = int(g.vid[-1, 2])
    large.end_drag({v: g.pos[v] + 1j}, background=True)
    job = ExactSolve(large)
    job.start()
    assert inside.wait(30)
    for _ in range(6):
        u = int(rng.integers(g.V))
        op = rng.choice(["pin", "drag", "release", "undo"])
        if op == "undo":
            large.undo()
        elif op == "drag":
            large.drag_to({u: g.pos[u] + 0.3}, preview=True)
            large.end_drag({u: g.pos[u] + 0.3}, background=True)
        else:
            large.set_constraints([(op, u, None)])
    shown = large.positions.copy()
    go.set()
    outcome = job.wait()
    assert outcome in ("stale", "adopted")
    if outcome == "stale":
        assert np.array_equal(large.positions, shown)
    else:                       # the edits came back to exactly what it solved (an undo)
        assert large.state == "exact"


def test_a_failing_job_is_reported_not_lost(large, monkeypatch):
    def broken(self, *a, **k):
        raise RuntimeError("factor broke")
    monkeypatch.setattr(IterativePrepared, "solve", broken)
    job = ExactSolve(large)
    job.start()
    state = large.state
    assert job.wait() == "failed" and "factor broke" in str(job.error)
    assert large.state == state                                     # nothing adopted


def test_a_cancelled_job_is_dropped(large):
    g = large.graph
    v = int(g.vid[-1, 4])
    large.end_drag({v: g.pos[v] + 1j}, background=True)
    job = ExactSolve(large)
    job.start()
    job.cancel()
    assert not job.running and job.poll() is None and job.wait() is None
    assert large.state == "preview"


def test_a_second_start_supersedes_the_first(large):
    g = large.graph
    v = int(g.vid[-1, 4])
    large.end_drag({v: g.pos[v] + 1j}, background=True)
    job = ExactSolve(large)
    job.start()
    large.end_drag({v: g.pos[v] + 2j}, background=True)
    job.start()
    assert job.wait() == "adopted"
    assert abs(large.positions[v] - (g.pos[v] + 2j)) < 1e-6


# -- the one owner of threads -----------------------------------------------------------------
def _thread_uses(path: Path) -> list[str]:
    """Imports of threading / concurrent.futures / _thread and their names, and
    any 'Thread(' or 'Executor(' call, in one module."""
    tree = ast.parse(path.read_text("utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.split(".")[0] in ("threading", "concurrent", "_thread", "multiprocessing")]
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.split(".")[0] in ("threading", "concurrent", "_thread", "multiprocessing"):
            out.append(node.module)
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name in ("Thread", "ThreadPoolExecutor", "ProcessPoolExecutor", "start_new_thread"):
                out.append(name)
    return out


def test_only_jobs_starts_threads():
    users = {str(p.relative_to(ROOT)): _thread_uses(p) for p in sorted(ROOT.rglob("*.py"))}
    users = {p: u for p, u in users.items() if u}
    # stviz/app/jobs.py owns the window's threads; stviz/review/parallel.py the review's
    # worker processes (issue 22: `stviz review --jobs`), nothing else starts either
    assert list(users) == ["app/jobs.py", "review/parallel.py"], users


def test_the_thread_check_sees_a_thread(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("from concurrent.futures import ThreadPoolExecutor as P\nP().submit(print)\n")
    assert _thread_uses(p) == ["concurrent.futures"]
    p.write_text("import threading as t\nt.Thread(target=print).start()\n")
    assert set(_thread_uses(p)) == {"threading", "Thread"}
