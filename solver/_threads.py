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


def _openblas_api(path):
    """(get, set) thread-count functions of the OpenBLAS library at `path`, or None.
    The setter is `openblas_set_num_threads_local` where the library has it: with
    OpenBLAS 0.3.30 (scipy's wheels) the plain setter called from a thread other
    than the main one is ignored once the main thread has set a count (measured),
    so a worker could neither limit nor restore; the `_local` one takes effect
    from any thread and, with the pthreads server, for the whole process."""
    try:
        lib = ctypes.CDLL(path)
    except OSError:
        return None
    get = put = None
    for name in ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
                 "openblas_get_num_threads64_", "openblas_get_num_threads"):
        get = getattr(lib, name, None) or get
    for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                 "openblas_set_num_threads64_", "openblas_set_num_threads",
                 "openblas_set_num_threads_local"):
        put = getattr(lib, name, None) or put
    if get is None or put is None:
        return None
    get.restype = ctypes.c_int
    put.argtypes = [ctypes.c_int]
    return get, put


class _Limiter:
    """Reads and sets the thread counts of the process's BLAS libraries: OpenBLAS
    through its C API (see `_openblas_api`), any other through threadpoolctl.
    Libraries are found through threadpoolctl, or without it in /proc/self/maps
    (OpenBLAS only).  `why` is None when it can limit something, else the reason."""

    def __init__(self, controller_class):
        self.openblas, self.others, self.why = {}, None, None
        if controller_class is not None:
            ctl = controller_class()
            paths = [m.filepath for m in ctl.lib_controllers if m.internal_api == "openblas"]
            self.others = ctl.select(user_api="blas")
        else:
            try:
                with open("/proc/self/maps") as fh:
                    paths = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and "/" in ln})
            except OSError as e:
                paths, self.why = [], f"cannot list the loaded libraries ({e.strerror})"
        for path in paths:
            api = _openblas_api(path)
            if api is not None:
                self.openblas[path] = api
        n_others = 0 if self.others is None else \
            len([m for m in self.others.lib_controllers if m.filepath not in self.openblas])
        if not self.openblas and not n_others and self.why is None:
            self.why = ("no BLAS library whose threads can be set is loaded" if controller_class
                        else "threadpoolctl is not installed and no OpenBLAS library is loaded "
                             "(install threadpoolctl to limit another BLAS)")

    def _other_libs(self):
        if self.others is None:
            return []
        return [m for m in self.others.lib_controllers if m.filepath not in self.openblas]

    def counts(self) -> dict:
        out = {p: int(get()) for p, (get, _) in self.openblas.items()}
        out.update({m.filepath: m.num_threads for m in self._other_libs()})
        return out

    def set(self, counts: dict) -> None:
        for p, n in counts.items():
            if p in self.openblas:
                self.openblas[p][1](int(n))
        for m in self._other_libs():
            if m.filepath in counts:
                m.set_num_threads(counts[m.filepath])


_limiter = None


def limiter():
    """The object that reads and sets BLAS thread counts; `.why` is None when it
    can, else the reason it cannot."""
    global _limiter
    if _limiter is None:
        _limiter = _Limiter(ThreadpoolController)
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
