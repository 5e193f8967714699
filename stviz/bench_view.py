"""Timing of one drag step of the editor, end to end, off-screen.

A drag step is what one mouse move during a drag costs: the mouse ray meets
the vertex's time plane, the solver re-solves (drag session: no refactoring),
the scene's points are rewritten in place and the window renders.  The moves
are real interactor events on an off-screen window (the same path as a
user's), so the numbers include VTK's picking and event dispatch.
"""
from __future__ import annotations

import os
import time

import numpy as np

from solver.errors import InternalError


def _gl_renderer(render_window) -> str:
    for line in render_window.ReportCapabilities().splitlines():
        if "renderer string" in line:
            return line.split(":", 1)[1].strip()
    return "unknown"


def drag_step_timing(n_agents: int = 50, n_samples: int = 132, repeats: int = 30,
                     size=(800, 600), motion=None, sample_every=None) -> dict:
    """Median cost of one drag step on the graph of marching_group(n_agents,
    n_samples * 30, fps=30, path='s') (6600 vertices by default), or of `motion`.

    Two vertices of the first plane are pinned and a vertex of the last plane
    is dragged around a circle on screen.  Returns milliseconds: 'total'
    (median, wall clock), 'total_p90', 'cpu' (median CPU time of the step, all
    threads of this process: the wall time an otherwise idle machine would see,
    roughly), 'solve', 'update', 'render' (medians), 'first_move'
    (includes factoring the new constraint set), 'release' (the full-quality
    redraw at the end of the gesture), 'still_render' (a full-quality frame),
    plus 'V', 'T', 'N', 'size', 'gl_renderer', 'load_average'.
    """
    import pyvista as pv

    from solver.dev.synth import marching_group

    from .backend import check_backend
    from .session import Session
    from .spacetime import DrawOptions, SpaceTimeBuilder
    from .view import EditorView

    check_backend()
    if motion is None:
        motion = marching_group(n_agents, n_samples * 30, fps=30, path="s")
    ses = Session.for_motion(motion, sample_every=sample_every)
    g = ses.graph
    first = g.plane(0)
    ses.set_constraints([("pin", int(v), None) for v in (first[0], first[-1])])
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        pl.disable_anti_aliasing()
        scene = SpaceTimeBuilder(pl, g, ses.positions, options=DrawOptions())
        scene.camera("iso")
        view = EditorView(pl, scene, ses)
        pl.show(auto_close=False)
        rw = pl.render_window
        still = []
        for _ in range(3):
            t0 = time.perf_counter()
            rw.Render()
            still.append(time.perf_counter() - t0)
        last = g.plane(g.T - 1)
        v = int(last[len(last) // 2])
        ren = pl.renderer
        ren.SetWorldPoint(*scene.meshes["vertices"].points[v], 1.0)
        ren.WorldToDisplay()
        x, y, _ = ren.GetDisplayPoint()
        x, y = int(round(x)), int(round(y))
        iren = pl.iren.interactor
        iren.SetEventInformation(x, y, 0, 0)
        iren.InvokeEvent("LeftButtonPressEvent")
        if view.picked is None:
            raise InternalError(f"bench: no vertex picked at ({x}, {y})")
        steps = []
        for k in range(repeats + 1):
            a = 2 * np.pi * k / max(repeats, 1)
            iren.SetEventInformation(int(x + 30 * np.sin(a)) + 5, int(y + 30 * (1 - np.cos(a))) + 5, 0, 0)
            iren.InvokeEvent("MouseMoveEvent")
            steps.append(dict(view.timing))
        t0 = time.perf_counter()
        iren.InvokeEvent("LeftButtonReleaseEvent")
        release = time.perf_counter() - t0
        exact = None
        if view.wait_exact():                   # a large graph: the exact solve after release
            exact = time.perf_counter() - t0
        gl = _gl_renderer(rw)
    finally:
        pl.close()
    run = steps[1:]
    ms = lambda key, q=50: 1000 * float(np.percentile([s[key] for s in run], q))
    return {
        "V": g.V, "T": g.T, "N": g.N, "size": f"{size[0]}x{size[1]}",
        "total": ms("total"), "total_p90": ms("total", 90), "cpu": ms("cpu"), "solve": ms("solve"),
        "update": ms("update"), "render": ms("render"),
        "first_move": 1000 * steps[0]["total"], "release": 1000 * release,
        "exact_after_release": None if exact is None else 1000 * exact,
        "still_render": 1000 * float(np.median(still)),
        "refactored_per_move": any(s["refactored"] for s in run),
        "gl_renderer": gl, "load_average": round(os.getloadavg()[0], 2),
    }
