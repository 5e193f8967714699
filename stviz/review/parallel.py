"""Where a review's scenes run (issue 22): in this process one after another,
in N worker processes (``--jobs N``), or on a Dask distributed cluster
(``--scheduler ADDRESS``, or ``local:N`` for a LocalCluster on this machine).

Every way runs the same job, ``stviz.review.run.scene_job``: one scene drawn
into a temporary folder of the worker, its report row and the bytes of its
pictures handed back.  Only this process writes into the review's output
folder, so the report and metrics.json do not depend on where scenes ran,
and an interrupted review leaves only whole scenes behind.

Worker processes are started with the ``spawn`` method (VTK and threads do
not survive ``fork``), with the BLAS, OpenMP and llvmpipe thread counts set
in their environment before they import numpy: cores // N each, at least 1.

On a cluster, a scene's files are read by the worker from the paths this
process sees: they must be on a path every worker sees (a shared file
system).  Each job carries the SHA-256 of every file it reads and a worker
that sees a different file (or none) refuses the scene, naming the file.
A worker that dies mid-scene has the scheduler run the scene on another
worker; ``retries`` more runs follow an exception.
"""
from __future__ import annotations

import os
from contextlib import contextmanager

from solver.errors import StvizError

#: environment variables that size a worker's thread pools
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                    "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS",
                    "LP_NUM_THREADS")
#: times the scheduler reruns a scene whose job raised something other than StvizError
RETRIES = 1


def cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):      # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def threads_per_worker(n: int) -> int:
    return max(1, cores() // max(1, n))


@contextmanager
def worker_environment(threads: int):
    """os.environ with every thread-count variable at `threads` while workers are
    started (they inherit it; this process's libraries, already loaded, keep theirs)."""
    saved = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    os.environ.update({k: str(threads) for k in THREAD_VARIABLES})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _worker_start():
    """A worker ignores Ctrl-C from the terminal: the parent stops it (so a scene
    is never half handed back)."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a worker per core already: a scene's work is not spread over threads too
    from solver.scene import crowd_measures
    from . import run
    run.BESIDE = crowd_measures.THREADS = False


class Beside:
    """A scene's work beside its drawing (stviz.review.run.BESIDE): calls run in a
    background thread when `on` (at most two at once), else when their value is
    asked for: ``later = b.run(f, *a)`` then ``later()`` gives f's
    value (or raises its exception) either way."""

    def __init__(self, on):
        from concurrent.futures import ThreadPoolExecutor
        self.pool = ThreadPoolExecutor(2, thread_name_prefix="stviz-review") if on else None

    def run(self, f, *args):
        if self.pool is None:
            return lambda: f(*args)
        return self.pool.submit(f, *args).result

    def close(self):
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)


def run_serial(jobs, call, done):
    """jobs: [(k, args)]; call(*args) -> result; done(k, result, error) as each ends."""
    for k, args in jobs:
        try:
            result = call(*args)
        except StvizError as e:
            done(k, None, str(e))
            continue
        done(k, result, None)


def run_processes(jobs, call, done, n, started=None, again=True):
    """The jobs on `n` spawned worker processes; Ctrl-C (KeyboardInterrupt here)
    cancels what has not started, stops the workers and re-raises.  When a worker
    process dies (killed, out of memory) the pool breaks: the jobs it had not
    finished run once more in a new pool, then count as errors."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    with worker_environment(threads_per_worker(n)):
        pool = ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn"),
                                   initializer=_worker_start)
        try:
            futures = {}
            for k, args in jobs:
                futures[pool.submit(call, *args)] = k
            pending = set(futures)
            broken = []
            while pending:
                if started:
                    started(sum(1 for f in pending if f.running()))
                finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for f in sorted(finished, key=lambda f: futures[f]):
                    k = futures[f]
                    try:
                        result = f.result()
                    except StvizError as e:
                        done(k, None, str(e))
                    except BrokenProcessPool:
                        if again:
                            broken.append(k)
                        else:
                            done(k, None, "its worker process died (killed, or out of memory)")
                    else:
                        done(k, result, None)
        except BaseException:
            _stop(pool)
            raise
        pool.shutdown(wait=True)
    if broken:
        run_processes([j for j in jobs if j[0] in set(broken)], call, done, n, started, again=False)


def _stop(pool):
    """Cancel the pool's queued jobs and end its workers now."""
    procs = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(5)
        if p.is_alive():                    # pragma: no cover - terminate ignored
            p.kill()
            p.join(5)


def _client(address, n_default):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as e:
        raise StvizError(f"--scheduler needs Dask's distributed scheduler ({e}): "
                         f"pip install 'stviz[cluster]'") from None
    if address.startswith("local:") or address == "local":
        text = address.partition(":")[2] or str(n_default)
        try:
            n = int(text)
        except ValueError:
            n = 0
        if not 1 <= n <= 256:
            raise StvizError(f"--scheduler local:N needs a number of workers 1..256, got {text!r}")
        threads = threads_per_worker(n)
        with worker_environment(threads):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
        return Client(cluster), cluster
    try:
        return Client(address, timeout="20s"), None
    except (OSError, TimeoutError, ValueError) as e:
        raise StvizError(f"--scheduler {address}: cannot reach the Dask scheduler ({e})") from None


def run_cluster(jobs, call, done, address, n_default=2, started=None, client_hook=None):
    """The jobs on a Dask cluster: one task per scene, results gathered here."""
    client, cluster = _client(address, n_default)
    try:
        if client_hook:
            client_hook(client)
        from dask.distributed import as_completed
        futures = {}
        for k, args in jobs:
            f = client.submit(call, *args, key=f"stviz-scene-{k}-{os.getpid()}-{id(args)}",
                              pure=False, retries=RETRIES)
            futures[f] = k
        try:
            for f in as_completed(list(futures)):
                k = futures[f]
                try:
                    result = f.result()
                except StvizError as e:
                    done(k, None, str(e))
                except Exception as e:         # the scheduler gave up on it (workers died)
                    done(k, None, f"{type(e).__name__}: {e}")
                else:
                    done(k, result, None)
        except BaseException:
            client.cancel(list(futures), force=True)
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
