"""SuperLU factors that are made and freed on threads that never exit.

scipy 1.17's SuperLU wrapper keeps the memory of a factorization in a
tracker that belongs to the thread that made it (thread-local).  Two things
follow (measured on this machine, scipy 1.17.1; scipy PR #25759 describes the
first):

- when the thread that made a factor exits, its tracker frees that memory
  while the factor still uses it: a later solve reads freed memory, and the
  interpreter dies of heap corruption.  The editor's background exact solve
  and the window's worker run in threads that end, and the factors they make
  (a new constraint set's, the preview's Woodbury base) are kept and used by
  the main thread: that was the crash of tests/test_edit_background.py
  (about 1 run in 3 with the Woodbury path on);
- a factor freed on another thread than its maker's is not freed at all
  (the freeing thread's tracker does not know it): a 2000-unknown factor
  made in a short thread and dropped in the main one leaked 26 MB each time.

So every factorization here runs on one of OWNERS daemon threads that live as
long as the process, and when a factor is dropped its SuperLU object goes back
to the thread that made it to be freed there.  `splu(A, **kw)` takes scipy's
arguments and returns an `OwnedLU`, used as scipy's SuperLU (solve, shape,
nnz, L, U, perm_r, perm_c).  A solve allocates and frees its own work space in
the calling thread, which the trackers handle.

>>> import numpy as np, scipy.sparse as sp
>>> lu = splu(sp.csc_matrix(np.diag([2.0, 4.0])))
>>> lu.solve(np.array([2.0, 4.0])).tolist()
[1.0, 1.0]
"""
from __future__ import annotations

import atexit
import ctypes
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
# At exit the owner threads end (atexit, before the interpreter's finalization):
# a daemon thread still alive at finalization with a live factor in its
# tracker makes the process exit with status 120 ("Exception ignored in
# stdout: TypeError: an integer is required"; measured with plain scipy too:
# `stviz view` quitting after any large-graph solve).  A factor dropped after
# that is left alive (one reference more, never given back): the process ends.
_exiting = False


@atexit.register
def _exit():
    global _exiting
    _exiting = True
    with _start:
        owners = list(_owners)
    for o in owners:
        o.queue.put(None)                         # ends its loop
    for o in owners:
        o.thread.join(5.0)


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
            if item is None:                      # the process exits (_exit)
                return
            if isinstance(item, tuple):
                _serve(*item)
            del item                              # a dropped factor is freed here


def _serve(fn, args, kw, reply):
    """One request on an owner thread (a function, so nothing of it outlives it)."""
    try:
        reply.put((True, fn(*args, **kw)))
    except BaseException as e:                    # noqa: BLE001 - handed to the caller
        reply.put((False, e))


def _owner() -> _Owner:
    with _start:
        if not _owners:
            _owners.extend(_Owner(k) for k in range(OWNERS))
        idle = [o for o in _owners if o.busy == 0]
        return idle[0] if idle else _owners[next(_turn) % len(_owners)]


class OwnedLU:
    """scipy's SuperLU, made on an owner thread and handed back to it when dropped."""

    __slots__ = ("_lu", "_owner", "__weakref__")

    def __init__(self, lu, owner):
        self._lu, self._owner = lu, owner

    def solve(self, rhs, trans="N"):
        return self._lu.solve(rhs, trans)

    @property
    def shape(self):
        return self._lu.shape

    @property
    def nnz(self):
        return self._lu.nnz

    @property
    def L(self):
        return self._lu.L

    @property
    def U(self):
        return self._lu.U

    @property
    def perm_r(self):
        return self._lu.perm_r

    @property
    def perm_c(self):
        return self._lu.perm_c

    def __del__(self):
        lu, self._lu = getattr(self, "_lu", None), None
        if lu is not None and _exiting:
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(lu))   # never freed (see _exiting)
        elif lu is not None and self._owner is not None:
            try:
                self._owner.queue.put(lu)         # freed on the thread that made it
            except Exception:                     # pragma: no cover - interpreter shutdown
                pass


def splu(A, *args, **kwargs) -> OwnedLU:
    """scipy.sparse.linalg.splu(A, ...) made on an owner thread (see the module)."""
    o = _owner()
    if threading.current_thread() is o.thread:    # pragma: no cover - not called from there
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
