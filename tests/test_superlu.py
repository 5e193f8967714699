"""solver/superlu.py: factors made in threads that end stay valid and are freed.

scipy 1.17's SuperLU keeps a factor's memory in its making thread's tracker:
dropped in another thread, it is never freed (the module's docstring).  Through
solver.superlu.splu both must hold: factors made in short threads solve
correctly from the main thread after their threads ended, and making and
dropping them many times does not grow the process."""
import resource
import threading

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu as scipy_splu

from solver import superlu


def _matrix(n=1000):
    A = sp.random(n, n, density=0.002, random_state=0, format="csc")
    return (A + A.T + 10 * sp.eye(n)).tocsc()


def _rss_mb():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _grow_mb(make, A, rounds):
    """RSS growth over `rounds` of: make a factor in a thread that ends, solve with
    it in this thread, drop it; and whether every solve was right."""
    b, right = np.ones(A.shape[0]), True
    for k in range(rounds + 3):
        if k == 3:
            start = _rss_mb()                  # after the first rounds' warm-up
        box = []
        t = threading.Thread(target=lambda: box.append(make(A)))
        t.start()
        t.join()
        right &= bool(np.allclose(A @ box[0].solve(b), b))
        del box
    return _rss_mb() - start, right


def test_scipy_itself_leaks_factors_made_in_threads_that_end():
    # the measurement can see the bug: scipy's own splu grows by about 2 MB a factor
    # (if a scipy release fixes it, this test says so and the module can go)
    grow, _ = _grow_mb(scipy_splu, _matrix(), 30)
    assert grow > 40, f"scipy's splu grew {grow:.0f} MB: fixed upstream?"


def test_owned_factors_made_in_threads_that_end_solve_right_and_are_freed():
    grow, right = _grow_mb(superlu.splu, _matrix(), 30)
    assert right
    assert grow < 15, f"grew {grow:.0f} MB over 30 factors"


def test_owned_factors_from_several_threads_at_once_solve_right():
    A = _matrix(800)
    out, errors = [], []

    def work(k):
        try:
            lu = superlu.splu(A + k * sp.eye(A.shape[0], format="csc"))
            out.append((k, lu))
        except Exception as e:                 # pragma: no cover - reported below
            errors.append(e)
    threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert not errors and len(out) == 6
    b = np.arange(A.shape[0], dtype=float)
    for k, lu in out:
        x = lu.solve(b)
        assert np.linalg.norm((A + k * sp.eye(A.shape[0])) @ x - b) < 1e-10 * np.linalg.norm(b)
        assert lu.shape == A.shape and lu.nnz > A.shape[0]


def test_errors_of_the_factorization_reach_the_caller():
    import pytest
    S = sp.csc_matrix((3, 3))
    with pytest.raises(RuntimeError, match="singular"):
        superlu.splu(S)


def test_a_process_that_made_factors_exits_cleanly():
    # a thread that made a SuperLU factor and is alive at exit makes the
    # interpreter's last stdout flush fail (exit 120); the owners end at exit
    import subprocess
    import sys
    code = ("from solver import superlu; import numpy as np, scipy.sparse as sp\n"
            "lu = superlu.splu(sp.csc_matrix(np.diag([1.0, 2.0])))\n"
            "print(lu.solve(np.ones(2)).tolist())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[1.0, 0.5]" and "Exception ignored" not in out.stderr

