"""Background jobs: the one place in stviz that starts threads.

`Ahead` prepares, in a worker thread, what the person will ask next (the
graph's solver parts at opening, a drag's gesture at a press); its answers
are never adopted.

`ExactSolve` runs a session's exact solve in a worker thread.  It starts from
a snapshot (`Session.exact_job()`: the constraints value and, when their
structure is not prepared yet, the preparation too, done in the worker), which
the worker reads and nothing else, so the main thread may pin, drag, release
and preview meanwhile; `poll()` adopts the answer in the main thread, and the
session refuses it when the constraints changed since the snapshot
(solver.editor.Editor.adopt).  BLAS thread limits are taken and given back
inside the job's own run (solver._threads).

The worker reports its progress (`progress`: the PCG step, iteration and
relative residual) through the solver's callback, and `cancel()` stops it at
its next iteration (the callback answers True: the solve raises Cancelled).

The interpreter lock (issue 17).  VTK's event loop (`iren.Start()`) holds the
lock while it waits for X events, so a worker thread gets it only while the
window runs Python: measured, 3 PCG steps/s inside the loop against 43
outside.  The window therefore hands the lock over: its poll timer blocks in
`yield_to_worker()` (waiting on the job's completion, which releases the lock)
for most of each tick while a job runs, and the worker runs at nearly full
speed.  A worker process would not share the lock, but it would need its own
copy of the graph's energies and preparations (hundreds of MB and seconds to
build at 100k vertices) and could not hand back a Prepared the next drag
reuses; the thread shares them.

>>> from stviz.app.session import Session                 # doctest: +SKIP
>>> job = ExactSolve(session); job.start(); ...; job.poll()  # doctest: +SKIP
'adopted'
"""
from __future__ import annotations

import collections
import select
import threading
import time

from solver.errors import Cancelled


WAKE_SLICE_S = 0.01        # yield_to_worker looks at the job's completion this often


def _yield(done: threading.Event, seconds: float, wake_fd) -> bool:
    """Wait on `done` (without the interpreter lock) for up to `seconds`, ending
    early on input on `wake_fd`; True when it is set."""
    if wake_fd is None:
        return done.wait(seconds)
    end = time.perf_counter() + seconds
    while True:
        left = end - time.perf_counter()
        if done.is_set() or left <= 0:
            return done.is_set()
        try:
            ready, _, _ = select.select([wake_fd], [], [], min(left, WAKE_SLICE_S))
        except (OSError, ValueError):
            return done.wait(max(left, 0.0))
        if ready:
            return done.is_set()


class _Run:
    """One started job: its thread, what it gave, its progress, its cancel flag."""

    def __init__(self):
        self.thread = None
        self.done = threading.Event()
        self.box: dict = {}
        self.cancelled = False
        self.constraints = None        # the Constraints value it solves
        self.step = 1
        self.last_it = 0
        self.iteration = None          # the PCG iteration of the current step
        self.residual = None           # its relative residual
        self.started = time.perf_counter()

    def callback(self, iteration: int, residual: float) -> bool:
        """The solver's progress callback (in the worker): True stops the solve."""
        if iteration < self.last_it:           # pcg started again: the next step (§4.2)
            self.step += 1
        self.last_it = iteration
        self.iteration, self.residual = iteration, residual
        return self.cancelled


class ExactSolve:
    """The background exact solve of `session` (one at a time: starting another
    supersedes the running one, which is cancelled and whose answer is dropped)."""

    def __init__(self, session):
        self.session = session
        self._run = None            # the _Run of the current job
        self.seconds = None         # how long the last finished job took, wall clock
        self.error = None           # why the last job failed
        self.started = None         # time.perf_counter() when the last job started

    @property
    def running(self) -> bool:
        """A job has been started and its outcome not yet taken by poll()."""
        return self._run is not None

    @property
    def progress(self) -> dict | None:
        """While a job runs: {'step', 'iteration', 'residual', 'seconds'}
        (iteration and residual None while it prepares, before its first PCG
        iteration); None when none runs."""
        run = self._run
        if run is None:
            return None
        return {"step": run.step, "iteration": run.iteration, "residual": run.residual,
                "seconds": time.perf_counter() - run.started}

    def start(self) -> None:
        """Snapshot the session's exact solve (here, in the caller's thread) and run
        it in a daemon worker thread; a job still running is cancelled."""
        self.cancel()
        job = self.session.exact_job()
        run = _Run()

        def work():
            try:
                run.box["sol"] = job.run(callback=run.callback)
            except Cancelled:
                run.box["cancelled"] = True
            except Exception as e:          # reported by poll(), not lost in the thread
                run.box["error"] = e
            finally:
                run.done.set()

        run.constraints = getattr(job, "constraints", None)
        run.thread = threading.Thread(target=work, name="stviz-exact-solve", daemon=True)
        self.started = run.started
        self._run = run
        run.thread.start()

    def cancel(self) -> None:
        """Stop the running job at its next iteration and forget it: its answer
        is dropped."""
        run, self._run = self._run, None
        if run is not None:
            run.cancelled = True

    @property
    def current(self) -> bool:
        """A job runs and it solves the session's constraints as they are now
        (False: none runs, or the constraints changed since it started)."""
        run = self._run
        return run is not None and run.constraints is not None \
            and run.constraints is self.session.constraint_value

    def yield_to_worker(self, seconds: float, wake_fd: int | None = None) -> bool:
        """Let a running job have the interpreter lock for up to `seconds` (the
        caller waits on the job's completion, which releases the lock); True when
        the job finished meanwhile.  wake_fd: a file descriptor (the window's X
        connection) whose input ends the wait early, so an event is handled at
        once.  Returns at once when none runs."""
        run = self._run
        if run is None:
            return False
        return _yield(run.done, seconds, wake_fd)

    def poll(self):
        """None while running or when nothing runs; else the outcome, once:
        'adopted' (the session shows the exact answer), 'stale' (the constraints
        changed meanwhile: refused) or 'failed' (`error` says why)."""
        run = self._run
        if run is None or not run.done.is_set():
            return None
        self._run = None
        self.seconds = time.perf_counter() - run.started
        self.error = run.box.get("error")
        if self.error is not None:
            return "failed"
        if "sol" not in run.box:
            return "stale"
        return "adopted" if self.session.adopt(run.box["sol"]) else "stale"

    def wait(self, timeout: float = 600.0):
        """Wait up to `timeout` seconds for the running job, then poll()."""
        run = self._run
        if run is None:
            return None
        run.done.wait(timeout)
        return self.poll()


class Ahead:
    """Work done ahead of what the person will ask, in a worker thread, one job
    at a time (issue 17): the graph's per-graph solver parts at opening
    (Session.graph_ahead), a drag's gesture when a vertex is pressed
    (Session.drag_ahead).  Such a job only fills the caches the next solve
    reads; its answer is never adopted (nothing here calls Session.adopt).

    `want(what, make, label)` asks for a job: `make()` (in the caller's thread,
    when the job starts: it reads the session as it is then) gives it, or None
    when there is nothing to prepare.  A job asked for while one runs waits,
    replacing any other that waits (the newest wish wins); the same (what,
    key) as the job done last or running is not asked again.  `start_next()`
    starts the waiting job unless `hold` (the window holds it while the exact
    solve runs: the person waits for that one).  A job that runs is not
    stopped (the preparations have no point to stop at); its parts are built
    under the solver's locks, so a solve in another thread that needs them
    waits for them instead of building them twice."""

    def __init__(self):
        self._run = None            # (what, label, key, thread, done, box, started)
        self._wanted = None         # (what, make, label, key)
        self._last = None           # (what, key) of the last job started
        self.history = collections.deque(maxlen=64)   # the last finished jobs (poll()'s, no result)

    def want(self, what: str, make, label: str | None = None, key=None) -> bool:
        """Ask for a job (see the class); False when the same is running or was the
        last done (nothing asked)."""
        if key is not None and self._last == (what, key):
            return False
        self._wanted = (what, make, label or what, key)
        return True

    @property
    def waiting(self) -> str | None:
        """What the waiting job is (None: none waits)."""
        return None if self._wanted is None else self._wanted[0]

    def forget(self) -> None:
        """Forget the last job done, so that the same may be asked again (the
        caches it filled are gone: a new graph)."""
        self._last = None

    @property
    def running(self) -> bool:
        """A job has been started and its end not yet taken by poll()."""
        return self._run is not None

    @property
    def progress(self) -> dict | None:
        """{'what', 'label', 'seconds'} of the running job; None when none runs."""
        r = self._run
        if r is None:
            return None
        return {"what": r["what"], "label": r["label"], "seconds": time.perf_counter() - r["started"]}

    def start_next(self, hold: bool = False) -> str | None:
        """Start the waiting job when none runs and not `hold`: what it is, or None
        (nothing started: held, busy, none waits, or make() gave no job)."""
        if hold or self._run is not None or self._wanted is None:
            return None
        what, make, label, key = self._wanted
        self._wanted = None
        self._last = (what, key)
        job = make()
        if job is None:
            return None
        r = {"what": what, "label": label, "done": threading.Event(), "box": {},
             "started": time.perf_counter()}

        def work():
            try:
                r["box"]["result"] = job.run()
            except Exception as e:          # reported by poll(), not lost in the thread
                r["box"]["error"] = e
            finally:
                r["done"].set()

        r["thread"] = threading.Thread(target=work, name=f"stviz-ahead-{what}", daemon=True)
        self._run = r
        r["thread"].start()
        return what

    def yield_to_worker(self, seconds: float, wake_fd: int | None = None) -> bool:
        """As ExactSolve.yield_to_worker, for the running job."""
        r = self._run
        return False if r is None else _yield(r["done"], seconds, wake_fd)

    def poll(self) -> dict | None:
        """The finished job, once ({'what', 'label', 'seconds', 'result', 'error'});
        None while it runs or when none runs.  The result is only reported."""
        r = self._run
        if r is None or not r["done"].is_set():
            return None
        self._run = None
        out = {"what": r["what"], "label": r["label"], "seconds": time.perf_counter() - r["started"],
               "result": r["box"].get("result"), "error": r["box"].get("error")}
        self.history.append({k: v for k, v in out.items() if k != "result"})
        return out

    def wait(self, timeout: float = 600.0) -> dict | None:
        """Wait up to `timeout` seconds for the running job, then poll()."""
        r = self._run
        if r is None:
            return None
        r["done"].wait(timeout)
        return self.poll()


def serve_thread(main, name: str = "stviz-serve") -> threading.Thread:
    """A daemon thread running `main()`: stviz.serve's server loop when it is
    served from a thread of this process (a notebook's kernel, the tests)."""
    t = threading.Thread(target=main, name=name, daemon=True)
    t.start()
    return t


class Yielding:
    """`work()` in a daemon thread that gives way to the caller's thread (the
    served page's loop, whose gestures must never wait for it): `pause()` stops
    it at its next function call, where it waits without the interpreter lock,
    `resume()` lets it go on, `cancel()` ends it there (Cancelled, in the
    worker).  `done` once it ended; then `result`, or `error` (an exception,
    None when it finished).  A Python-level profile hook in the worker checks
    the gate at every call: the work runs somewhat slower (about 10-30 %).
    A pause lasts at most PAUSE_MAX_S per call (then one more call runs), so a
    worker paused inside a lock the caller then waits for delays it, never
    deadlocks it."""

    PAUSE_MAX_S = 5.0

    def __init__(self, work, name: str = "stviz-yielding"):
        import sys
        self._go = threading.Event()
        self._go.set()
        self._cancelled = False
        self.done = False
        self.result = None
        self.error = None

        def gate(frame, event, arg):
            if not self._go.is_set():
                self._go.wait(self.PAUSE_MAX_S)
            if self._cancelled:
                raise Cancelled("cancelled")

        def run():
            sys.setprofile(gate)
            try:
                self.result = work()
            except BaseException as e:          # Cancelled, or the work's own failure
                self.error = e
            finally:
                sys.setprofile(None)
                self.done = True
        self.thread = threading.Thread(target=run, name=name, daemon=True)
        self.thread.start()

    def pause(self):
        self._go.clear()

    def resume(self):
        self._go.set()

    @property
    def paused(self) -> bool:
        return not self._go.is_set()

    def cancel(self):
        self._cancelled = True
        self._go.set()

    def join(self, timeout=None):
        self.thread.join(timeout)
