"""Keep BLAS single-threaded inside the solver.

SuperLU and the §6 passes call BLAS on many small blocks.  OpenBLAS threads
such calls, and on a busy 2-core machine that was measured to slow a 1500-
vertex factorization from 0.06 s to 18 s, and a 60x60 solve from 0.05 ms to
7 ms.  Every heavy solver entry point runs inside `single_threaded_blas()`
(threadpoolctl, a small pure-Python dependency; about 0.06 ms per use).
"""
from __future__ import annotations

from contextlib import contextmanager

try:
    from threadpoolctl import ThreadpoolController
except ImportError:  # pragma: no cover - threadpoolctl is a declared dependency
    ThreadpoolController = None

_controller = None


@contextmanager
def single_threaded_blas():
    global _controller
    if ThreadpoolController is None:
        yield
        return
    if _controller is None:
        _controller = ThreadpoolController()
    with _controller.limit(limits=1, user_api="blas"):
        yield
