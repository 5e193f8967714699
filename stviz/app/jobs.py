"""Background jobs: the one place in stviz that starts threads.

`ExactSolve` runs a session's exact solve in a worker thread.  It starts from
a snapshot (`Session.exact_job()`: the constraints value, their prepared solve
and targets), which the worker reads and nothing else, so the main thread may
pin, drag, release and preview meanwhile; `poll()` adopts the answer in the
main thread, and the session refuses it when the constraints changed since
the snapshot (solver.editor.Editor.adopt).  BLAS thread limits are taken and
given back inside the job's own run (solver._threads).

>>> from stviz.app.session import Session                 # doctest: +SKIP
>>> job = ExactSolve(session); job.start(); ...; job.poll()  # doctest: +SKIP
'adopted'
"""
from __future__ import annotations

import threading
import time


class ExactSolve:
    """The background exact solve of `session` (one at a time: starting another
    supersedes the running one, whose answer is then dropped)."""

    def __init__(self, session):
        self.session = session
        self._run = None            # (thread, box, started) of the current job
        self.seconds = None         # how long the last finished job took, wall clock
        self.error = None           # why the last job failed
        self.started = None         # time.perf_counter() when the last job started

    @property
    def running(self) -> bool:
        """A job has been started and its outcome not yet taken by poll()."""
        return self._run is not None

    def start(self) -> None:
        """Snapshot the session's exact solve (here, in the caller's thread) and run
        it in a daemon worker thread."""
        job = self.session.exact_job()
        box: dict = {}

        def work():
            try:
                box["sol"] = job.run()
            except Exception as e:          # reported by poll(), not lost in the thread
                box["error"] = e

        thread = threading.Thread(target=work, name="stviz-exact-solve", daemon=True)
        self.started = time.perf_counter()
        self._run = (thread, box, self.started)
        thread.start()

    def cancel(self) -> None:
        """Forget the running job: its answer, when it comes, is dropped (a thread
        cannot be stopped; it ends on its own)."""
        self._run = None

    def poll(self):
        """None while running or when nothing runs; else the outcome, once:
        'adopted' (the session shows the exact answer), 'stale' (the constraints
        changed meanwhile: refused) or 'failed' (`error` says why)."""
        run = self._run
        if run is None or run[0].is_alive():
            return None
        self._run = None
        thread, box, started = run
        self.seconds = time.perf_counter() - started
        self.error = box.get("error")
        if self.error is not None:
            return "failed"
        return "adopted" if self.session.adopt(box["sol"]) else "stale"

    def wait(self, timeout: float = 600.0):
        """Wait up to `timeout` seconds for the running job, then poll()."""
        run = self._run
        if run is None:
            return None
        run[0].join(timeout)
        return self.poll()


def serve_thread(main, name: str = "stviz-serve") -> threading.Thread:
    """A daemon thread running `main()`: stviz.serve's server loop when it is
    served from a thread of this process (a notebook's kernel, the tests)."""
    t = threading.Thread(target=main, name=name, daemon=True)
    t.start()
    return t
