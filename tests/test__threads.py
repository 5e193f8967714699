"""solver._threads: single_threaded_blas limits every loaded BLAS to one thread
inside and restores the counts found on first entry (after an error too, and
for uses that end out of order); the limiter reads and sets counts; without
anything to limit it says why, once."""
import warnings
from contextlib import ExitStack

import numpy as np
import pytest

from solver import _threads
from solver._threads import _Limiter, _openblas_api, blas_threads, limiter, single_threaded_blas


@pytest.fixture
def counts():
    lim = limiter()
    if lim.why:
        pytest.skip(lim.why)
    before = lim.counts()
    lim.set({p: 2 for p in before})                 # a known, non-trivial start
    yield {p: 2 for p in before}
    lim.set(before)


def test_one_thread_inside_and_the_counts_restored_after(counts):
    with single_threaded_blas():
        assert set(blas_threads().values()) == {1}
        np.linalg.solve(np.eye(50) * 2, np.ones(50))
    assert blas_threads() == counts


def test_an_error_inside_restores_the_counts(counts):
    with pytest.raises(ZeroDivisionError):
        with single_threaded_blas():
            1 / 0
    assert blas_threads() == counts


def test_uses_ending_out_of_order_restore_on_the_last_exit(counts):
    a, b = ExitStack(), ExitStack()
    a.enter_context(single_threaded_blas())
    b.enter_context(single_threaded_blas())
    a.close()                                       # the first to enter leaves first
    assert set(blas_threads().values()) == {1}      # b still inside: still limited
    b.close()
    assert blas_threads() == counts


def test_the_limiter_sets_and_reads_each_library(counts):
    lim = limiter()
    assert limiter() is lim
    path = next(iter(counts))
    lim.set({path: 1})
    got = lim.counts()
    assert got[path] == 1 and all(n == 2 for p, n in got.items() if p != path)


def test_without_threadpoolctl_openblas_is_found_in_the_process_maps():
    lim = _Limiter(None)
    if lim.why:
        assert "threadpoolctl is not installed" in lim.why or "cannot list" in lim.why
    else:
        assert lim.openblas and all("openblas" in p.lower() for p in lim.openblas)


def test_a_path_that_is_no_openblas_gives_no_api(tmp_path):
    assert _openblas_api(str(tmp_path / "missing.so")) is None
    import ctypes.util
    libm = ctypes.util.find_library("m")
    if libm:
        assert _openblas_api(libm) is None


def test_nothing_to_limit_warns_once_and_still_runs(monkeypatch):
    class Nothing:
        why = "no BLAS library whose threads can be set is loaded"
    monkeypatch.setattr(_threads, "_limiter", Nothing())
    monkeypatch.setattr(_threads, "_warned", False)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        for _ in range(3):
            with single_threaded_blas():
                pass
    msgs = [str(x.message) for x in w if x.category is RuntimeWarning]
    assert msgs == ["BLAS threads are not limited: no BLAS library whose threads can be set is loaded"]
    assert blas_threads() == {}
