"""A process that made SuperLU factors through solver.superlu exits cleanly.

scipy 1.17.1: a thread alive at the interpreter's finalization whose tracker
still holds a live factor makes the process exit with status 120 ("Exception
ignored in stdout: TypeError: an integer is required"): `stviz view` quit
with 120 after any large-graph solve.  solver.superlu ends its owner threads
at exit.  Measured: the exit status and stderr of a child process."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

CHILD = """
import sys, threading
import numpy as np, scipy.sparse as sp
from solver.superlu import splu
keep = []
mode = sys.argv[1]
A = sp.csc_matrix(sp.random(60, 60, density=0.1, random_state=1) + 60 * sp.eye(60))
if mode == "worker":                       # made in a worker thread, kept by the main one
    t = threading.Thread(target=lambda: keep.append(splu(A)))
    t.start(); t.join()
else:
    keep.append(splu(A))
    if mode == "dropped":
        keep.clear()
x = keep[0].solve(np.ones(60)) if keep else None
print("ok", None if x is None else round(float(abs(A @ x - 1).max()), 12))
"""


@pytest.mark.parametrize("mode", ["main", "worker", "dropped"])
def test_exit_status_is_zero_with_live_factors(mode):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", CHILD, mode], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr[-500:]
    assert "Exception ignored" not in out.stderr
    assert out.stdout.startswith("ok")
