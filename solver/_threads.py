"""Keep BLAS single-threaded inside the solver, and put it back afterwards.

SuperLU and the §6 passes call BLAS on many small blocks, which OpenBLAS
threads badly on a busy machine (docs/design.md, "BLAS threads").  Every heavy
solver entry point runs inside `single_threaded_blas()`.

BLAS thread pools belong to the process, not to a thread, so the limit is
shared: the first caller to enter (in any thread) saves the libraries'
thread counts and sets them to 1, the last to leave restores what it saved.
Nested and overlapping uses from several threads therefore leave the counts
as they were before the first entered (issue 18: a worker's solve that ended
after the main thread's left BLAS at 1 thread for the rest of the process).

The limit is set through threadpoolctl; without it, through OpenBLAS's own
`openblas_set_num_threads` on every OpenBLAS library the process has loaded
(found in /proc/self/maps).  When neither is possible, `limiter()` says why
and the first use warns once (RuntimeWarning) instead of doing nothing
silently.

>>> with single_threaded_blas():
...     inside = blas_threads()
>>> set(inside.values()) <= {1}
True
"""
from __future__ import annotations

import ctypes
import threading
import warnings
from contextlib import contextmanager

try:
    from threadpoolctl import ThreadpoolController
except ImportError:  # pragma: no cover - threadpoolctl is a declared dependency
    ThreadpoolController = None

_lock = threading.Lock()
_depth = 0
_saved = None            # what the first entrant found, restored by the last to leave
_warned = False


class _Threadpoolctl:
    """Thread counts of BLAS libraries through threadpoolctl."""
    why = None

    def __init__(self):
        self._c = ThreadpoolController()

    def counts(self) -> dict:
        return {m.filepath: m.num_threads for m in self._c.select(user_api="blas").lib_controllers}

    def set(self, counts: dict) -> None:
        for m in self._c.select(user_api="blas").lib_controllers:
            if m.filepath in counts:
                m.set_num_threads(counts[m.filepath])


class _OpenBLAS:
    """Thread counts of the loaded OpenBLAS libraries through their own C API."""

    def __init__(self):
        self.libs, self.why = {}, None
        try:
            with open("/proc/self/maps") as fh:
                paths = {ln.split()[-1] for ln in fh if "openblas" in ln.lower() and "/" in ln}
        except OSError as e:
            paths, self.why = set(), f"cannot list the loaded libraries ({e.strerror})"
        for path in sorted(paths):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for prefix in ("scipy_", ""):
                get = getattr(lib, f"{prefix}openblas_get_num_threads", None)
                put = getattr(lib, f"{prefix}openblas_set_num_threads", None)
                if get is None:
                    get = getattr(lib, f"{prefix}openblas_get_num_threads64_", None)
                    put = getattr(lib, f"{prefix}openblas_set_num_threads64_", None)
                if get is not None and put is not None:
                    put.argtypes = [ctypes.c_int]
                    self.libs[path] = (get, put)
                    break
        if not self.libs and self.why is None:
            self.why = ("threadpoolctl is not installed and no OpenBLAS library is loaded "
                        "(another BLAS: install threadpoolctl to limit its threads)")

    def counts(self) -> dict:
        return {p: int(get()) for p, (get, _) in self.libs.items()}

    def set(self, counts: dict) -> None:
        for p, n in counts.items():
            if p in self.libs:
                self.libs[p][1](int(n))


_limiter = None


def limiter():
    """The object that reads and sets BLAS thread counts; `.why` is None when it
    can, else the reason it cannot."""
    global _limiter
    if _limiter is None:
        _limiter = _Threadpoolctl() if ThreadpoolController is not None else _OpenBLAS()
    return _limiter


def blas_threads() -> dict:
    """library path -> its current BLAS thread count (empty if they cannot be read)."""
    lim = limiter()
    return {} if lim.why else lim.counts()


@contextmanager
def single_threaded_blas():
    """BLAS at one thread inside; on leaving, the counts found on first entry are
    restored once no thread is inside any more."""
    global _depth, _saved, _warned
    lim = limiter()
    if lim.why:
        if not _warned:
            _warned = True
            warnings.warn(f"BLAS threads are not limited: {lim.why}", RuntimeWarning, stacklevel=3)
        yield
        return
    with _lock:
        if _depth == 0:
            _saved = lim.counts()
            lim.set({p: 1 for p in _saved})
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                lim.set(_saved)
                _saved = None
