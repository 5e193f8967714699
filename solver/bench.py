"""Timings of the editing solve on graphs of the paper's Table 1 sizes.

Used by `stviz bench`; numbers, not assertions.
"""
from __future__ import annotations

import os
import platform
import time

import numpy as np

from .editor import DIRECT_LIMIT, Editor
from .graph import MotionGraph
from .synth import marching_group

# (individuals, sampled planes): Table 1's 450, 1500, 6600 vertices, downtown, and a large case
SIZES = [(30, 15), (50, 30), (50, 132), (348, 30), (1000, 100)]
TARGETS = {(30, 15): (11.0, None), (50, 30): (34.0, None), (50, 132): (190.0, 16.0)}


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import scipy
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "system": platform.platform()}


def _median(f, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def bench_size(n_agents: int, n_samples: int, repeats: int = 5, progress=None) -> dict:
    """One row: open (energies + per-graph factorization), new constraint set
    (capacitance assembly + factorization + both steps), drag update (both
    steps, factorizations reused).  Times in milliseconds."""
    t = time.perf_counter()
    g = MotionGraph(marching_group(n_agents, n_samples * 30, fps=30.0, path="s", jitter=0.05))
    t_graph = time.perf_counter() - t
    ed = Editor(g)
    last = n_samples - 1
    mid = n_agents // 2
    ed.pin(0, 0)
    ed.pin(n_agents - 1, 0)
    v = g.vertex(mid, last)
    base = g.pos[v]
    ed.drag(mid, last, (base.real + 5.0, base.imag + 3.0))
    t = time.perf_counter()
    ed.solve()
    t_open = time.perf_counter() - t - ed.stats["step1_s"] - ed.stats["step2_s"]
    # a new constraint set: alternate which vertex is pinned mid-way
    k = [0]

    def new_set():
        k[0] += 1
        if ed.kind.get(g.vertex(n_agents - 1, last // 2)) == "pin":
            ed.release(n_agents - 1, last // 2)
        else:
            ed.pin(n_agents - 1, last // 2)
        ed.solve()
        assert ed.stats["refactored"]

    reps = repeats if g.V < 40000 else 1
    t_new = _median(new_set, reps)

    def drag():
        k[0] += 1
        ed.drag(mid, last, (base.real + 5.0 + 0.1 * k[0], base.imag + 3.0))
        ed.solve()
        assert not ed.stats["refactored"]

    t_drag = _median(drag, max(reps, 3) if g.V < 40000 else 1)
    tgt = TARGETS.get((n_agents, n_samples), (None, None))
    row = {"graph": f"{n_agents}x{n_samples}", "vertices": g.V, "build_graph_ms": 1e3 * t_graph,
           "open_ms": 1e3 * t_open, "new_constraints_ms": 1e3 * t_new, "drag_ms": 1e3 * t_drag,
           "target_new_ms": tgt[0], "target_drag_ms": tgt[1],
           "residual": ed.constraint_residual(),
           "solver": ("CG" if g.V > DIRECT_LIMIT else "SuperLU") + f" ({ed._mode})"}
    if progress:
        progress(row)
    return row


def bench_solver(sizes=SIZES, repeats: int = 5, progress=None) -> list[dict]:
    return [bench_size(n, t, repeats, progress) for n, t in sizes]
