"""SuperLU factors that are made and freed on threads that never exit.

scipy 1.17's SuperLU wrapper keeps the memory of a factorization in a tracker
that belongs to the thread that made it (a dict in the thread's state).  A
factor freed on another thread than its maker's is not freed at all: the
freeing thread's tracker does not know it.  The editor's background exact
solve and the window's worker make factors in threads that end, and the main
thread drops them later: a 1000-unknown factor made in a short thread and
dropped in the main one leaked about 2 MB each time (tests/test_superlu.py),
a 2000-unknown one 26 MB.  (scipy PR #25759 describes a worse case for a
later scipy: the making thread's end freeing the factor under its user.)

So every factorization here runs on one of OWNERS daemon threads that live
until the interpreter exits, and a dropped factor's SuperLU object goes back
to the thread that made it to be freed there.  `splu(A, **kw)` takes scipy's
arguments and returns an `OwnedLU`, used as scipy's SuperLU (solve, shape,
nnz, L, U, perm_r, perm_c).  A solve allocates and frees its own work space
in the calling thread, which the trackers handle.  The owners end at exit,
before the interpreter does: a thread that made a factor and is alive then
makes the interpreter's last flush of stdout fail (exit status 120).

>>> import numpy as np, scipy.sparse as sp
>>> lu = splu(sp.csc_matrix(np.diag([2.0, 4.0])))
>>> lu.solve(np.array([2.0, 4.0])).tolist()
[1.0, 1.0]
"""
from __future__ import annotations

import atexit
import itertools
import queue
import threading

from scipy.sparse.linalg import splu as _scipy_splu

#: factoring threads (a factorization releases the interpreter lock, so two
#: can run at once: the main thread's and a background solve's)
OWNERS = 2

_owners: list = []
_start = threading.Lock()
_turn = itertools.count()
_closed = False
_STOP = "stop"


class _Owner:
    """A daemon thread that makes factors and frees them: its queue holds
    (function, args, kwargs, reply) requests and SuperLU objects to drop."""

    def __init__(self, k: int):
        self.queue = queue.SimpleQueue()       # put() is safe from __del__ (re-entrant)
        self.busy = 0
        self.thread = threading.Thread(target=self._run, name=f"stviz-superlu-{k}", daemon=True)
        self.thread.start()

    def _run(self):
        while True:
            item = self.queue.get()
            if isinstance(item, tuple):
                _serve(*item)
            elif isinstance(item, str) and item == _STOP:
                return
            del item                              # a dropped factor is freed here


def _serve(fn, args, kw, reply):
    """One request on an owner thread (a function, so nothing of it outlives it)."""
    try:
        reply.put((True, fn(*args, **kw)))
    except BaseException as e:                    # noqa: BLE001 - handed to the caller
        reply.put((False, e))


@atexit.register
def _stop_owners():
    """The owners end before the interpreter does: a thread that made a SuperLU
    factor and is still alive at exit makes the interpreter's last flush of
    stdout fail (exit status 120, 'TypeError: an integer is required'; scipy
    1.17.1, measured with a bare thread).  Factors made after this, by other
    exit handlers, are made in their caller's thread."""
    global _closed
    with _start:
        _closed = True
        owners = list(_owners)
    for o in owners:
        o.queue.put(_STOP)
    for o in owners:
        o.thread.join(timeout=5.0)


def _owner():
    """An owner thread to make a factor (started on first use), or None once the
    interpreter is exiting."""
    with _start:
        if _closed:
            return None
        if not _owners:
            _owners.extend(_Owner(k) for k in range(OWNERS))
        idle = [o for o in _owners if o.busy == 0]
        return idle[0] if idle else _owners[next(_turn) % len(_owners)]


class OwnedLU:
    """scipy's SuperLU, made on an owner thread and handed back to it when dropped."""

    __slots__ = ("_lu", "_owner", "__weakref__")

    def __init__(self, lu, owner):
        self._lu, self._owner = lu, owner

    def __getattr__(self, name):
        # scipy's SuperLU's own: solve, shape, nnz, L, U, perm_r, perm_c
        if name == "_lu":                         # (not set: a failed construction)
            raise AttributeError(name)
        return getattr(self._lu, name)

    def __del__(self):
        lu, self._lu = getattr(self, "_lu", None), None
        if lu is not None and self._owner is not None:
            try:
                self._owner.queue.put(lu)         # freed on the thread that made it
            except Exception:                     # pragma: no cover - interpreter shutdown
                pass


def splu(A, *args, **kwargs) -> OwnedLU:
    """scipy.sparse.linalg.splu(A, ...) made on an owner thread (see the module)."""
    o = _owner()
    if o is None or threading.current_thread() is o.thread:
        return OwnedLU(_scipy_splu(A, *args, **kwargs), o)
    reply = queue.SimpleQueue()
    with _start:
        o.busy += 1
    try:
        o.queue.put((_scipy_splu, (A,) + args, kwargs, reply))
        ok, value = reply.get()
    finally:
        with _start:
            o.busy -= 1
    if not ok:
        raise value
    return OwnedLU(value, o)
