"""Issue 17's measurements: large-graph solver candidates on real-structured
crowds (solver.dev.realdata) and on the synthetic formation, side by side.

`python -m solver.dev.compare 2 11 16 --synthetic` prints, per graph and
candidate: iterations per step, relative residual reached, seconds, the
largest difference from a direct solve (elimination, SuperLU) and the
preview's RMS / max deviation from it (% of the handle's displacement).
Numbers, not assertions; the machine may be loaded.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from ..edit import Constraints, Problem, elimination, iterative
from ..graph import MotionGraph
from .realdata import real_structured
from .synth import marching_group

SHIFT = 5.0 + 3.0j


def real_edit(g, n_pinned=20):
    """The bench's edit on a real-structured graph: pins on the `n_pinned`
    longest-present individuals at their own first and last planes, one drag of
    another individual present at the middle of the scene's time."""
    life = np.bincount(g.vagent, minlength=g.N)
    order = np.argsort(-life, kind="stable")
    who = order[:n_pinned]
    c = Constraints()
    for a in who:
        vs = np.nonzero(g.vagent == a)[0]
        s = g.vsample[vs]
        for v in (vs[np.argmin(s)], vs[np.argmax(s)]):
            c = c.with_point(int(v), "pin", g.pos[v])
    pinned = set(who.tolist())
    planes = np.unique(g.vsample)
    mid = (int(planes[0]) + int(planes[-1])) / 2
    at = []
    for s in planes[np.argsort(np.abs(planes - mid), kind="stable")]:
        at = [v for v in np.nonzero(g.vsample == s)[0] if g.vagent[v] not in pinned]
        if at:
            break
    # the longest-present individual there
    v = max(at, key=lambda v: life[g.vagent[v]])
    return c.with_point(int(v), "drag", g.pos[v] + SHIFT), int(v)


def synthetic_edit(g, n_agents, n_samples, n_pinned=20):
    c = Constraints()
    who = np.unique(np.linspace(0, n_agents - 1, n_pinned).round().astype(int))
    for a in who:
        for s in (0, n_samples - 1):
            v = g.vertex(int(a), s)
            c = c.with_point(v, "pin", g.pos[v])
    a = [a for a in np.argsort(np.abs(np.arange(n_agents) - n_agents / 2), kind="stable")
         if a not in set(who.tolist())][0]
    v = g.vertex(int(a), n_samples // 2)
    return c.with_point(v, "drag", g.pos[v] + SHIFT), v


def graphs(args):
    for a in args:
        if a == "--synthetic":
            n, t = 1000, 100
            g = MotionGraph(marching_group(n, t * 30, fps=30.0, path="s", jitter=0.05))
            yield "synthetic 1000x100", g, synthetic_edit(g, n, t)[0]
        else:
            g = MotionGraph(real_structured(int(a)))
            yield f"real-structured x{a}", g, real_edit(g)[0]


def run_candidate(name, module, p, c, ref):
    t = time.perf_counter()
    prep = module.prepare(p, c)
    t_prep = time.perf_counter() - t
    tg = prep.targets(c)
    t = time.perf_counter()
    pv = prep.solve(tg, preview=True)
    t_prev = time.perf_counter() - t
    t = time.perf_counter()
    sol = prep.solve(tg, warm=(pv.d1, pv.d))
    t_exact = time.perf_counter() - t
    dev = np.abs(pv.d - ref) / abs(SHIFT)
    row = dict(candidate=name, prepare_s=t_prep, preview_s=t_prev, exact_s=t_exact,
               iterations=sol.info.get("iterations"), residual=sol.info.get("residual"),
               converged=sol.info.get("converged"),
               err_m=float(np.max(np.abs(sol.d - ref))),
               prev_rms_pct=100 * float(np.sqrt(np.mean(dev ** 2))), prev_max_pct=100 * float(dev.max()))
    return row


CANDIDATES = {"iterative": iterative}


def main(argv):
    names = [a for a in argv if a.startswith("cand=")]
    argv = [a for a in argv if not a.startswith("cand=")]
    cands = names[0][5:].split(",") if names else list(CANDIDATES)
    for label, g, c in graphs(argv):
        t = time.perf_counter()
        p = Problem(g)
        t_build = time.perf_counter() - t
        t = time.perf_counter()
        ref_prep = elimination.prepare(p, c)
        ref = ref_prep.solve(ref_prep.targets(c)).d
        t_ref = time.perf_counter() - t
        print(f"{label}: V={g.V} build {t_build:.2f}s direct (elimination) {t_ref:.2f}s", flush=True)
        for name in cands:
            row = run_candidate(name, CANDIDATES[name], p, c, ref)
            print("  " + "  ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                                   for k, v in row.items()), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
