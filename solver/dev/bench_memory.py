"""Memory and time of opening a large real-structured scene (issue 17 item 4).

A real-structured crowd (solver.dev.realdata: the bundled ETH/UCY scenes
repeated in time, rotated) of about `vertices` graph vertices is built from
its runs, opened as the editor opens it (Motion -> MotionGraph -> the Editor's
Problem) and given the bench's edit: pins at both ends of the 20
longest-present individuals, then one drag in the middle of the longest-present
one that is not pinned, solved as a preview and then exactly.  Each step
records its wall time and the process's resident memory (VmRSS) and peak
(VmHWM, /proc/self/status; on Linux), so the first step that passes a
budget is named.

Run it in a fresh process for an honest peak (`measure(subprocess=True)`,
the default): the peak of a process that has done other work is that work's.

One exception is made, and said in the result: `Editor.solve` returns the
edited planes as a dense (T, N, 2) array (`MotionGraph.to_array`), frames x
individuals again -- at 1M real-structured vertices about T x N x 16 bytes
(reported as ``dense_return_mb``).  The bench replaces that one return value
by None on its graph (``dense_return_skipped``), so that the rest of the path
is measured; the editor's positions, `positions` (V,) complex, are what every
consumer on the main path reads.
"""
from __future__ import annotations

import json
import os
import subprocess as _subprocess
import sys
import time

import numpy as np

#: Vertices per copy of the real-structured scene at the default sampling (one
#: plane per 2 frames, 2.5 fps; measured 66 453 for 11 copies).
VERTICES_PER_COPY = 6_040


def _status_mb(key: str) -> float | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def copies_for(vertices: int, sample_every: int | None = None) -> int:
    """Copies of the real scenes that give about `vertices` vertices."""
    per = VERTICES_PER_COPY * (2 / sample_every if sample_every else 1)
    return max(1, int(round(vertices / per)))


def run(vertices: int = 1_000_000, copies: int | None = None, sample_every: int | None = None,
        n_pinned: int = 20, exact: bool = True, progress=None) -> dict:
    """Open a real-structured scene and edit it in this process; returns a dict of
    steps [(name, seconds, rss_mb, peak_mb)], the scene's size and its arrays'
    bytes (Motion runs, graph), peak_mb and open_s (graph + Problem + the
    subspace the editor's strategy builds first, as `stviz bench` opens; making
    the Motion is its own step)."""
    from ..editor import Editor
    from ..graph import MotionGraph
    from .realdata import real_structured

    copies = copies_for(vertices, sample_every) if copies is None else int(copies)
    steps = []

    def step(name, t0):
        row = (name, time.perf_counter() - t0, _status_mb("VmRSS"), _status_mb("VmHWM"))
        steps.append(row)
        if progress:
            progress(row)
        return time.perf_counter()

    t = t_open = time.perf_counter()
    m = real_structured(copies)
    t = step("motion (runs)", t)
    g = MotionGraph(m, sample_every=sample_every)
    t = step("graph", t)
    ed = Editor(g)
    ed.problem()
    t = step("problem (energies)", t)
    from .bench import _open_subspace
    from ..edit import banded, iterative
    from ..editor import strategy_of
    if strategy_of(ed.problem(), 2 * n_pinned + 1) in (iterative, banded):
        _open_subspace(ed)                  # (the direct strategies need no subspace)
    t = step("first preparation (subspace)", t)
    open_s = time.perf_counter() - t_open - steps[0][1]
    dense_mb = g.T * g.N * 16 / 2 ** 20
    g.to_array = lambda z: None                 # see the module: Editor.solve's dense return
    count = np.diff(g.agent_ptr)
    longest = np.argsort(-count, kind="stable")
    pins = longest[:n_pinned]
    for n in pins:
        vs = g.vertices_of(int(n))
        for v in sorted({int(vs[0]), int(vs[-1])}):
            ed.pin(g.ids[n], int(g.vsample[v]))
    t = step(f"pins ({n_pinned} individuals, both ends)", t)
    n = int(longest[n_pinned])
    vs = g.vertices_of(n)
    v = int(vs[len(vs) // 2])
    z = g.pos[v] + (5.0 + 3.0j)
    ed.drag(g.ids[n], int(g.vsample[v]), (z.real, z.imag))
    ed.solve(preview=True)
    t = step("drag: first solve (preview)", t)
    if exact:
        ed.solve()
        t = step("exact solve", t)
    st = ed.stats
    get = getattr(st, "get", None) or (lambda k: getattr(st, k, None))
    out = {"copies": copies, "sample_every": g.sample_every, "frames": m.n_frames,
           "individuals": m.n_agents, "samples": m.n_samples, "planes": g.T, "vertices": g.V,
           "motion_mb": m.nbytes / 2 ** 20,
           "graph_mb": sum(a.nbytes for a in (g.vsample, g.vagent, g.pos, g.plane_ptr, g.agent_ptr,
                                                g.agent_vertices, g._akey, g.motion_edges,
                                                g.formation_edges, g.triangles, g.component,
                                                g.succ, g.pred)) / 2 ** 20,
           "dense_return_mb": dense_mb, "dense_return_skipped": True,
           "open_s": open_s, "steps": steps, "peak_mb": max(s[3] or 0 for s in steps),
           "state": get("state"), "residual": get("residual"),
           "iterations": get("iterations"), "constraint_residual": ed.constraint_residual()}
    return out


def measure(vertices: int = 1_000_000, copies: int | None = None, sample_every: int | None = None,
            exact: bool = True, subprocess: bool = True, timeout: float = 3600) -> dict:
    """`run` in a fresh Python process (subprocess=True: the peak is the scene's
    alone), returned as a dict; `stviz bench --large` shows it."""
    if not subprocess:
        return run(vertices, copies, sample_every, exact=exact)
    code = ("import json, sys; from solver.dev.bench_memory import run; "
            f"r = run({vertices!r}, {copies!r}, {sample_every!r}, exact={exact!r}); "
            "sys.stdout.write('\\nBENCH_MEMORY ' + json.dumps(r, default=float))")
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    p = _subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                        timeout=timeout)
    for line in p.stdout.splitlines():
        if line.startswith("BENCH_MEMORY "):
            return json.loads(line[len("BENCH_MEMORY "):])
    raise RuntimeError(f"bench_memory: the measuring process failed (exit {p.returncode}): "
                       f"{p.stderr.strip().splitlines()[-1] if p.stderr.strip() else 'no output'}")


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=1_000_000)
    ap.add_argument("--copies", type=int)
    ap.add_argument("--sample-every", type=int)
    ap.add_argument("--no-exact", action="store_true")
    a = ap.parse_args(argv)
    r = run(a.vertices, a.copies, a.sample_every, exact=not a.no_exact,
            progress=lambda row: print(f"{row[0]:<40s} {row[1]:8.2f} s  rss {row[2]:8.0f} MB  "
                                       f"peak {row[3]:8.0f} MB", flush=True))
    print(json.dumps({k: v for k, v in r.items() if k != "steps"}, default=float, indent=1))


if __name__ == "__main__":
    main()
