"""Timings of the editing solve: the paper's Table 1 sizes (three point
constraints) and realistic constraint sets (pins on many individuals at the
first and last planes plus a drag) up to 1000 x 100 - and 10 000 x 100 = 1M
vertices with `large=True` (`stviz bench --large`; several minutes).

Used by `stviz bench`; numbers, not assertions.
"""
from __future__ import annotations

import os
import platform
import time

import numpy as np

from ..edit import banded, iterative
from ..editor import DIRECT_LIMIT, Editor, strategy_of
from ..graph import MotionGraph
from .synth import marching_group

# (individuals, sampled planes): Table 1's 450, 1500, 6600 vertices, downtown, and a large case
SIZES = [(30, 15), (50, 30), (50, 132), (348, 30)]
TARGETS = {(30, 15): (11.0, None), (50, 30): (34.0, None), (50, 132): (190.0, 16.0)}
# Realistic constraint sets: (individuals, planes, pinned individuals, pinned planes, label);
# one drag of an individual near the middle of the formation (at the last plane
# for the paper-size row, at the middle plane for the crowds).
EDITS = [(50, 132, 10, "first two", "50x132, pins on 10 individuals at the first two planes + 1 drag"),
         (1000, 100, 20, "first and last", "1000x100, pins on 20 individuals at the first and last planes + 1 drag")]
LARGE_EDITS = [(10000, 100, 20, "first and last",
                "10000x100 (1M vertices), pins on 20 individuals at the first and last planes + 1 drag")]
# issue 11's targets (ms; the deviation in % of the handle's displacement)
EDIT_TARGETS = {(50, 132): {"new_set_ms": 190.0},
                (1000, 100): {"open_ms": 15000.0, "new_set_ms": 2000.0, "drag_ms": 33.0, "exact_ms": 3000.0,
                              "deviation_pct": 3.0},
                (10000, 100): {"drag_ms": 150.0, "exact_ms": 60000.0, "rss_mb": 4096.0}}
# The real-structured row (issue 17): 17 copies of students003 / zara01, ~98k vertices.
REAL_COPIES = 17
# The one-piece real-structured row (issue 17): the same 17 copies overlapping by
# 75 % of their length, so the crowd never empties: one connected piece of ~100k
# vertices (pieces.PREVIEW_ABOVE: the drag previews, gesture.py).
REAL_ONE_PIECE_OVERLAP = 0.75
REAL_TARGETS = {"open_ms": 10000.0, "new_set_ms": 1000.0, "drag_ms": 20.0, "exact_ms": 2000.0,
                "deviation_pct": 2.0}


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
           "solver": ("PCG" if g.V > DIRECT_LIMIT else "SuperLU") + f" ({ed._mode})"}
    if progress:
        progress(row)
    return row


def bench_solver(sizes=SIZES, repeats: int = 5, progress=None) -> list[dict]:
    return [bench_size(n, t, repeats, progress) for n, t in sizes]


def _rss_mb() -> float | None:
    """Peak resident memory of this process (VmHWM), MB; None where /proc is absent."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return None


def bench_edit(n_agents: int, n_samples: int, n_pinned: int, planes: str = "first and last",
               repeats: int = 5, label: str | None = None, progress=None) -> dict:
    """One realistic edit: pins on `n_pinned` individuals spread over the formation
    at the first two planes (planes="first two") or the first and last planes,
    and one drag.  Columns (ms unless said):
      motion: making the synthetic (or real-structured) Motion, which a user's
        open replaces by reading a file (not in open);
      open: graph, energies and (beyond DIRECT_LIMIT) the subspace;
      new set: the first solve of a new constraint set - exact on a direct graph,
        the preview (prepare + reduced solve) beyond;
      drag: one drag update (exact where direct, the preview beyond);
      exact: the exact solve after release (beyond DIRECT_LIMIT: two-level PCG
        warm-started from the preview, or the banded strategy's direct
        factorization; else the drag update is already exact);
      deviation: RMS of preview - exact over all vertices, % of the handle's
        displacement (and its maximum);
      residual, converged: what the exact solve reached;
      rss: peak resident memory of the process so far."""
    t0 = time.perf_counter()
    m = marching_group(n_agents, n_samples * 30, fps=30.0, path="s", jitter=0.05)
    t_motion = time.perf_counter() - t0
    t0 = time.perf_counter()
    g = MotionGraph(m)
    del m
    ed = Editor(g)
    ed._build_energies()
    large = g.V > DIRECT_LIMIT
    if large:
        _open_subspace(ed)
    t_open = time.perf_counter() - t0
    who = np.unique(np.linspace(0, n_agents - 1, n_pinned).round().astype(int))
    at = (0, 1) if planes == "first two" else (0, n_samples - 1)
    for a in who:
        for s in at:
            ed.pin(int(a), s)
    pinned = set(who.tolist())
    near = [int(a) for a in np.argsort(np.abs(np.arange(n_agents) - n_agents / 2), kind="stable")
            if a not in pinned][:2]
    sample = n_samples // 2 if large else n_samples - 1
    return _edit_row(g, ed, t_open, near, sample, label or f"{n_agents}x{n_samples}",
                     f"{n_agents}x{n_samples}", repeats, progress,
                     EDIT_TARGETS.get((n_agents, n_samples), {}), t_motion)


def _open_subspace(ed):
    """The per-graph parts the large path builds on opening (the subspace of
    the strategy the editor will pick)."""
    from ..edit import banded
    from .. import editor as E
    p = ed.problem()
    fill = banded.estimated_fill(p.graph)
    if E.strategy_for(p.V, 41, fill) is banded:
        p.subspace("trajectory" if banded.wants_trajectories(p.graph) else "bspline")
    else:
        iterative.prepare_graph(p)            # subspace, reduced factors, smoother bands


def real_edit_targets(g, n_pinned: int = 20):
    """The bench's edit on a real-structured graph: the `n_pinned` longest-present
    individuals, each pinned at its own first and last planes, and two other
    individuals present at the plane nearest the middle of the scene's time (the
    drag alternates between them): (pins [(individual id, plane)], [id, id], sample)."""
    life = np.bincount(g.vagent, minlength=g.N)
    who = np.argsort(-life, kind="stable")[:n_pinned]
    pins = []
    for a in who:
        s = g.vsample[g.vagent == a]
        pins += [(g.ids[a], int(s.min())), (g.ids[a], int(s.max()))]
    planes = np.unique(g.vsample)
    mid = (int(planes[0]) + int(planes[-1])) / 2
    pinned = set(who.tolist())
    for s in planes[np.argsort(np.abs(planes - mid), kind="stable")]:
        here = [int(a) for a in g.vagent[g.vsample == s] if a not in pinned]
        if len(here) >= 2:
            here.sort(key=lambda a: -life[a])
            return pins, [g.ids[a] for a in here[:2]], int(s)
    raise ValueError("no plane holds two unpinned individuals")


def bench_real_edit(copies: int = 17, n_pinned: int = 20, repeats: int = 5, progress=None,
                    overlap: float | None = None) -> dict:
    """The realistic edit on a real-structured crowd (solver.dev.realdata: the
    bundled students003 / zara01 repeated `copies` times in time, rotated):
    pins on the 20 longest-present individuals at their own first and last
    planes, a drag of another individual present mid-scene.  Columns as
    bench_edit's; open includes building the graph.  overlap: of each copy
    with the previous (None: realdata's default; REAL_ONE_PIECE_OVERLAP makes
    the 17 copies one connected piece)."""
    from .realdata import real_structured
    t0 = time.perf_counter()
    m = real_structured(copies) if overlap is None else real_structured(copies, overlap=overlap)
    t_motion = time.perf_counter() - t0
    t0 = time.perf_counter()
    g = MotionGraph(m)
    del m
    ed = Editor(g)
    ed._build_energies()
    if strategy_of(ed.problem(), 2 * n_pinned + 1) in (iterative, banded):
        _open_subspace(ed)                    # (the direct strategies need no subspace)
    t_open = time.perf_counter() - t0
    pins, near, sample = real_edit_targets(g, n_pinned)
    for a, s in pins:
        ed.pin(a, s)
    ov = "" if overlap is None else f", overlapping by {overlap:.0%}"
    big = int(np.bincount(g.component).max()) if g.V else 0
    return _edit_row(g, ed, t_open, near, sample, f"real-structured x{copies} (students003 + zara01 "
                     f"repeated in time{ov}; {g.n_components} pieces, largest {big} vertices), pins on "
                     f"{n_pinned} individuals at their first and last planes + 1 drag",
                     f"real x{copies}" + ("" if overlap is None else f" overlap {overlap:g}"),
                     repeats, progress, REAL_TARGETS, t_motion)


def _edit_row(g, ed, t_open, near, sample, label, size, repeats, progress, tgt, t_motion=None) -> dict:
    large = g.V > DIRECT_LIMIT
    shift = 5.0 + 3.0j
    k = [0]

    def drag_start():
        # a new constraint set: the drag moves to the other of two individuals
        k[0] += 1
        a_old, a_new = near[k[0] % 2], near[(k[0] + 1) % 2]
        if ed.kind.get(g.vertex(a_old, sample)) == "drag":
            ed.release(a_old, sample)
        # the gesture grabs the vertex where it is; the moves then take it `shift`
        # away (a drag preview made from the gesture's start is measured at its end)
        z = g.pos[g.vertex(a_new, sample)]
        ed.drag(a_new, sample, (z.real, z.imag))
        ed.solve_in_place(preview=True)
        assert ed.stats["refactored"]
        return a_new

    reps = repeats if not large else max(1, min(repeats, 3))
    t_new = _median(drag_start, reps)
    a = near[(k[0] + 1) % 2]
    z0 = g.pos[g.vertex(a, sample)] + shift

    def move():
        k[0] += 1
        # every move a target not seen before (the piecewise Schur strategy keeps
        # the answers of targets it has solved: a repeat would cost nothing)
        z = z0 + 0.05 * (k[0] % 7) + 1e-3j * k[0]
        ed.drag(a, sample, (z.real, z.imag))
        ed.solve_in_place(preview=True)
        assert not ed.stats["refactored"]

    t_first = _median(move, 1)       # the gesture's first move (a preview may prepare here)
    t_drag = _median(move, max(reps, 5))
    ed.drag(a, sample, (z0.real, z0.imag))
    ed.solve_in_place(preview=True)
    d_prev = ed.d.copy()
    already = ed.stats.state == "exact"           # a direct strategy: every move is exact
    t = time.perf_counter()
    ed.solve_in_place()
    t_exact = 0.0 if already else time.perf_counter() - t
    dev = np.abs(d_prev - ed.d) / abs(shift)
    row = {"graph": label, "size": size,
           "vertices": g.V, "constraints": ed.n_constraints,
           "motion_ms": None if t_motion is None else 1e3 * t_motion,
           "open_ms": 1e3 * t_open, "new_set_ms": 1e3 * t_new, "drag_ms": 1e3 * t_drag,
           "first_move_ms": 1e3 * t_first, "exact_ms": 1e3 * t_exact if large else None,
           "deviation_pct": 100 * float(np.sqrt(np.mean(dev ** 2))) if large else None,
           "deviation_max_pct": 100 * float(dev.max()) if large else None,
           "iterations": ed.stats.get("iterations"), "residual": ed.stats.get("residual"),
           "converged": ed.stats.get("converged"), "state": ed.stats.state,
           "constraint_residual": ed.constraint_residual(),
           "solver": {"iterative": "subspace preview + PCG", "banded": "subspace preview + SuperLU"}.get(
               ed._mode, "SuperLU") + f" ({ed._mode})",
           "rss_mb": _rss_mb(), "targets": tgt}
    if progress:
        progress(row)
    return row


def bench_edits(large: bool = False, repeats: int = 5, progress=None, quick: bool = False) -> list[dict]:
    """The realistic constraint sets (quick: only those within DIRECT_LIMIT), the
    real-structured one (REAL_COPIES copies; not quick) beside the synthetic."""
    todo = [e for e in EDITS if not quick or e[0] * e[1] <= DIRECT_LIMIT]
    rows = [bench_edit(n, t, p, planes, repeats, label, progress) for n, t, p, planes, label in todo]
    if not quick:
        rows.append(bench_real_edit(REAL_COPIES, 20, repeats, progress))
        rows.append(bench_real_edit(REAL_COPIES, 20, repeats, progress, overlap=REAL_ONE_PIECE_OVERLAP))
    if large:
        rows += [bench_edit(n, t, p, planes, repeats, label, progress) for n, t, p, planes, label in LARGE_EDITS]
    return rows


# -- memory of the whole path on a long real scene (issue 17 item 4) -----------------
#: copies of the real-structured scene in `stviz bench`'s path-memory row: 40 is
#: 22k frames x 12k individuals (a dense (F, N, 2) copy: 3.9 GB) for 459k
#: samples; --large: 166 copies, the 1M-vertex scene (24 GB dense)
PATH_COPIES, PATH_COPIES_LARGE = 40, 166


def path_memory(copies: int = PATH_COPIES, progress=None) -> dict:
    """Peak memory (VmHWM, MB) after each step of the whole path on a long
    real-structured scene, in this process: write it as CSV, open it, build the
    graph and energies, pin the 5 longest-present individuals at their ends and
    drag another one (exact solve), carry the edit to every frame, measure it
    (check_frames, speed jumps, close pairs, per-frame curves), resample it
    (§6's splines) and write it as CSV, PedPy text and JuPedSim SQLite.
    `dense_mb` is what one dense (F, N, 2) copy of the positions would take."""
    import tempfile
    from pathlib import Path

    from .. import metrics as M
    from ..io import read_motion, write_motion
    from ..post.postprocess import check_frames
    from ..post.resample import resample
    from .realdata import real_structured
    steps = []

    def step(name, t0):
        row = {"step": name, "s": time.perf_counter() - t0, "peak_mb": _rss_mb()}
        steps.append(row)
        if progress:
            progress(row)
        return time.perf_counter()

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        m = real_structured(copies)
        src = write_motion(m, Path(tmp) / "crowd.csv")
        size = {"frames": m.n_frames, "individuals": m.n_agents, "samples": m.n_samples,
                "dense_mb": m.n_frames * m.n_agents * 16 / 2 ** 20, "motion_mb": m.nbytes / 2 ** 20}
        del m
        t = step("make the scene, write it (.csv)", t)
        m = read_motion(src, fps=2.5)
        t = step("open (.csv)", t)
        g = MotionGraph(m)
        ed = Editor(g)
        ed.problem()
        t = step("graph + energies", t)
        pins, near, sample = real_edit_targets(g, 5)
        for a, s in pins:
            ed.pin(a, s)
        v = g.vertex(near[0], sample)
        ed.drag(near[0], sample, (g.pos[v].real + 3.0, g.pos[v].imag + 1.0))
        ed.solve_in_place()
        t = step("pins + drag, exact solve", t)
        out = g.displaced_motion(ed.positions)
        t = step("every frame (displaced motion)", t)
        check_frames(out, 0.3)
        M.speed_jump_at(out)
        M.plane_step_ratio(out, g.sample_frames)
        M.close_pairs(m, out, 0.3)
        M.per_frame(out)
        t = step("measures (review's)", t)
        resample(g, ed.positions)
        t = step("resample (§6 splines)", t)
        for suffix in (".csv", ".txt", ".sqlite"):
            write_motion(out, Path(tmp) / f"out{suffix}")
            t = step(f"write {suffix}", t)
    return {"copies": copies, **size, "vertices": g.V, "steps": steps,
            "peak_mb": max(r["peak_mb"] or 0 for r in steps), "state": ed.stats.state}


def bench_path_memory(large: bool = False, copies: int | None = None, timeout: float = 3600) -> dict:
    """`path_memory` in a fresh Python process (its peak is the path's alone):
    PATH_COPIES copies, PATH_COPIES_LARGE with `large`."""
    import json
    import subprocess
    import sys
    copies = (PATH_COPIES_LARGE if large else PATH_COPIES) if copies is None else int(copies)
    code = ("import json, sys; from solver.dev.bench import path_memory; "
            f"r = path_memory({copies!r}); sys.stdout.write('\\nPATH_MEMORY ' + json.dumps(r, default=float))")
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=timeout)
    for line in p.stdout.splitlines():
        if line.startswith("PATH_MEMORY "):
            return json.loads(line[len("PATH_MEMORY "):])
    tail = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "no output"
    raise RuntimeError(f"path_memory: the measuring process failed (exit {p.returncode}): {tail}")
