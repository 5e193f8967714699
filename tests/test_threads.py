"""solver/_threads.py: BLAS at one thread inside a solve, and as before after it,
in every thread (issue 18).  Thread counts are read independently through
threadpoolctl's threadpool_info."""
import threading

import numpy as np
import pytest
from threadpoolctl import ThreadpoolController, threadpool_info

import solver._threads as T
from solver import Editor, MotionGraph
from solver.dev.synth import marching_group


def counts():
    return sorted(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")


@pytest.fixture
def two_threads():
    """BLAS at a known 2 threads (restored afterwards)."""
    import scipy.linalg  # noqa: F401 - load scipy's BLAS too
    with ThreadpoolController().limit(limits=2, user_api="blas"):
        assert counts() and set(counts()) == {2}
        yield


@pytest.mark.parametrize("first_out", ["worker", "main"])
def test_overlapping_uses_in_two_threads_restore_the_counts(two_threads, first_out):
    entered, leave, left = threading.Event(), threading.Event(), threading.Event()
    seen = {}

    def worker():
        with T.single_threaded_blas():
            seen["worker"] = counts()
            entered.set()
            leave.wait(10)
        left.set()
    job = threading.Thread(target=worker)
    job.start()
    assert entered.wait(10)
    with T.single_threaded_blas():
        seen["main"] = counts()
        if first_out == "worker":
            leave.set()
            assert left.wait(10)
            seen["main, worker gone"] = counts()     # still limited: main is inside
    if first_out == "main":
        seen["worker, main gone"] = counts()
        leave.set()
    job.join()
    assert all(set(c) == {1} for c in seen.values()), seen
    assert set(counts()) == {2}


def test_nested_uses_restore_on_the_outermost_exit(two_threads):
    with T.single_threaded_blas():
        with T.single_threaded_blas():
            assert set(counts()) == {1}
        assert set(counts()) == {1}
    assert set(counts()) == {2}


def test_a_solve_and_a_background_exact_solve_leave_blas_as_it_was(two_threads, monkeypatch):
    import solver.editor as E
    monkeypatch.setattr(E, "DIRECT_LIMIT", 100)
    g = MotionGraph(marching_group(20, 601, fps=30, seed=4))
    ed = Editor(g)
    ed.pin(0, 0)
    ed.drag(3, g.T - 1, (25.0, 2.0))
    ed.solve(preview=True)
    box = {}
    job = threading.Thread(target=lambda: box.setdefault("sol", ed.exact_solution()))
    job.start()
    for k in range(5):
        ed.drag(3, g.T - 1, (25.0 + k, 2.0))
        ed.solve(preview=True)
    job.join()
    assert "sol" in box and set(counts()) == {2}


def test_without_threadpoolctl_the_loaded_openblas_is_still_limited(two_threads, monkeypatch):
    monkeypatch.setattr(T, "ThreadpoolController", None)
    monkeypatch.setattr(T, "_limiter", None)
    assert T.limiter().why is None, T.limiter().why
    with T.single_threaded_blas():
        inside = counts()
    assert set(inside) == {1} and set(counts()) == {2}


def test_when_nothing_can_be_limited_it_says_why(monkeypatch):
    class Cannot:
        why = "no BLAS library found (a test)"
    monkeypatch.setattr(T, "_limiter", Cannot())
    monkeypatch.setattr(T, "_warned", False)
    with pytest.warns(RuntimeWarning, match="BLAS threads are not limited: no BLAS library found"):
        with T.single_threaded_blas():
            pass
    assert T.blas_threads() == {}


def test_the_limit_does_not_change_results(two_threads):
    g = MotionGraph(marching_group(6, 61, fps=30, seed=2))
    ed = Editor(g)
    ed.pin(0, 0)
    ed.drag(2, g.T - 1, (9.0, 1.0))
    a = ed.solve()
    with T.single_threaded_blas():
        b = ed.solve()
    np.testing.assert_array_equal(a, b)
