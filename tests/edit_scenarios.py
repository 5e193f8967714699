"""Scripted edits for the old-vs-new editor comparison (tests/test_edit_reference.py).

`run(name, strategy)` builds one graph (a synthetic crowd, or a bundled scene's
composed graph with the scene's own constraints), adds scripted pins, drags,
lines, a velocity and a relative constraint, and records the solver's output
after each step: the solve, a drag move (same constraint structure, new
target), a release, and for the iterative path the preview too.  The
reference file tests/reference/edit_core.npz was written by
`python tests/edit_scenarios.py` with the editor as it was before the
solver/edit/ redesign (commit 49fd73c).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "reference" / "edit_core.npz"
GRAPHS = ("group", "rows", "fig5", "fig10", "zara", "students")
STRATEGIES = ("schur", "eliminate", "iterative")
# students (8988 vertices) on the iterative path is slow to converge on a busy
# machine; the other five cover it there
SKIP = {("students", "iterative")}


def _graph(name):
    from solver import MotionGraph
    from solver.dev.synth import marching_group, two_rows
    if name == "group":
        return MotionGraph(marching_group(12, 241, fps=30, path="s", jitter=0.05, seed=3)), None
    if name == "rows":
        return MotionGraph(two_rows()), None
    from solver.scene import replay
    from solver.scene.document import load_scene
    sc = load_scene(ROOT / "scenes" / f"{name}.toml")
    st = replay.edit_stage(sc, replay.composed(sc, sc.compose), solve=False)
    return st.graph, (st, sc)


def _strategy(strategy, V):
    """(DIRECT_LIMIT, ELIMINATE_ABOVE) forcing a path."""
    if strategy == "schur":
        return max(V + 1, 40000), 10 ** 6
    if strategy == "eliminate":
        return max(V + 1, 40000), 0
    return min(V - 1, 200), 24


def _key(g, v):
    return g.ids[g.vagent[v]], int(g.vsample[v])


def _script(ed, g, rng):
    """Scripted constraints: vertices chosen by a seeded generator, well apart."""
    order = rng.permutation(g.V)
    picks = [int(v) for v in order[:6]]
    a, s = _key(g, picks[0])
    ed.pin(a, s)
    a, s = _key(g, picks[1])
    ed.pin(a, s, at=(float(g.pos[picks[1]].real + 0.3), float(g.pos[picks[1]].imag - 0.2)))
    a, s = _key(g, picks[2])
    ed.drag(a, s, (float(g.pos[picks[2]].real + 1.5), float(g.pos[picks[2]].imag + 0.5)))
    a, s = _key(g, picks[3])
    p = g.pos[picks[3]]
    ed.constrain_line(a, s, (float(p.real), float(p.imag + 0.4)), (1.0, 0.25))
    # a velocity and a relative constraint where the individual has a neighbour plane
    for v in order[6:]:
        a, s = _key(g, int(v))
        i = g.motion.index_of(a)
        if s + 1 < g.T and g.vid[s + 1, i] >= 0:
            ed.constrain_velocity(a, s, (1.1, -0.2))
            break
    for v in order[6:]:
        a, s = _key(g, int(v))
        others = [int(w) for w in np.nonzero(g.vsample == s)[0] if w != v]
        if others:
            b = g.ids[g.vagent[others[0]]]
            ed.constrain_relative(a, b, s)
            break
    return picks


def run(name, strategy):
    """Dict of arrays: the outputs of each step of the script on one path."""
    import solver.editor as E
    from solver import Editor
    from solver.scene.layer import constrain
    g, scene = _graph(name)
    old = E.DIRECT_LIMIT, E.ELIMINATE_ABOVE
    E.DIRECT_LIMIT, E.ELIMINATE_ABOVE = _strategy(strategy, g.V)
    try:
        ed = Editor(g, **(scene[1].solver if scene else {}))
        if scene is not None:
            constrain(ed, scene[0].layer, scene[0].resolver)
        picks = _script(ed, g, np.random.default_rng(len(name)))
        out = {}
        if strategy == "iterative":
            ed.solve(preview=True)
            out["preview_d"], out["preview_d1"] = ed.d.copy(), ed.d1.copy()
        ed.solve()
        out["solve_d"], out["solve_d1"] = ed.d.copy(), ed.d1.copy()
        out["energy"] = np.array([ed.energy(step=1), ed.energy(step=2)])
        a, s = _key(g, picks[2])
        ed.drag(a, s, (float(g.pos[picks[2]].real + 2.0), float(g.pos[picks[2]].imag - 0.5)))
        if strategy == "iterative":
            ed.solve(preview=True)
            out["move_preview_d"] = ed.d.copy()
            sol = ed.exact_solution()
            out["move_exact_d"] = sol.d.copy()
        ed.solve()
        out["move_d"] = ed.d.copy()
        a, s = _key(g, picks[0])
        ed.release(a, s)
        ed.solve()
        out["release_d"] = ed.d.copy()
        return out
    finally:
        E.DIRECT_LIMIT, E.ELIMINATE_ABOVE = old


def capture(path=REFERENCE):
    data = {}
    for name in GRAPHS:
        for strategy in STRATEGIES:
            if (name, strategy) in SKIP:
                continue
            for k, v in run(name, strategy).items():
                data[f"{name}/{strategy}/{k}"] = v
            print(name, strategy, flush=True)
    np.savez_compressed(path, **data)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    capture()
