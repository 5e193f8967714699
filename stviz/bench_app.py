"""What the window and the session cost on a large crowd (issue 17): pinning a
whole plane, a second one, releasing one, a drag move with 2 000 point
constraints, and the background exact solve's speed inside VTK's event loop.

Off-screen (bench_window_costs) the events go through the view's own handlers
(keys and mouse events invoked on the interactor), as in stviz.bench_view;
the worker's speed inside the loop needs a real event loop, so
worker_speed_in_loop() opens a window on the display ($DISPLAY, e.g. Xvfb).
Figures are wall-clock milliseconds on whatever else the machine is doing.
"""
from __future__ import annotations

import os
import time

import numpy as np

from solver.errors import InternalError


def _crowd(kind: str):
    if kind == "synthetic":
        from solver.dev.synth import marching_group
        return marching_group(1000, 3000, path="s", jitter=0.05)      # 1000 x 100 planes at 30 fps
    if kind == "real":
        from solver.dev.realdata import real_structured
        return real_structured(16)
    raise InternalError(f"bench_app: unknown crowd {kind!r}")


def _largest_planes(g, n=2):
    count = np.diff(g.plane_ptr)
    order = np.argsort(-count, kind="stable")
    return [int(s) for s in order[:n]]


def _drag(view, pl, scene, g, moves) -> dict:
    """A drag of a free vertex of the middle plane, by mouse events: the first
    move and the median of the others (ms)."""
    iren = pl.iren.interactor
    out = {}
    ren = pl.renderer
    mid = g.plane(g.T // 2)
    for v in mid[np.argsort(np.abs(np.arange(len(mid)) - len(mid) / 2))]:
        ren.SetWorldPoint(*scene.meshes["vertices"].points[int(v)], 1.0)
        ren.WorldToDisplay()
        x, y, _ = ren.GetDisplayPoint()
        x, y = int(round(x)), int(round(y))
        if view.pick(x, y) == int(v):
            break
    else:
        raise InternalError("bench_app: no vertex of the middle plane could be picked")
    iren.SetEventInformation(x, y, 0, 0)
    iren.InvokeEvent("LeftButtonPressEvent")
    steps = []
    for k in range(moves + 1):
        a = 2 * np.pi * k / max(moves, 1)
        iren.SetEventInformation(int(x + 20 * np.sin(a)) + 5, int(y + 20 * (1 - np.cos(a))) + 5, 0, 0)
        t = time.perf_counter()
        iren.InvokeEvent("MouseMoveEvent")
        steps.append((time.perf_counter() - t, dict(view.timing)))
    iren.InvokeEvent("LeftButtonReleaseEvent")
    out["first_move_ms"] = 1000 * steps[0][0]
    out["drag_move_ms"] = 1000 * float(np.median([s for s, _ in steps[1:]]))
    for part in ("solve", "update", "render"):
        out[f"drag_{part}_ms"] = 1000 * float(np.median([tm.get(part, np.nan) for _, tm in steps[1:]]))
    return out


def bench_window_costs(crowd: str = "synthetic", size=(900, 640), moves: int = 8,
                       exact: bool = True) -> dict:
    """Milliseconds of each handler on an off-screen window over `crowd`
    ('synthetic': marching_group(1000, 3000), 100k vertices; 'real':
    real_structured(16), 92k): 'pin_plane' (select a plane, 'p': the key's
    handler, its solve deferred to the worker), 'second_plane', the worker's
    'exact_after_pins' (s: preparing the 2 000 pins and solving), 'first_move'
    of a drag (the new structure prepared in the window's thread), 'drag_move'
    (median of `moves`), 'release_plane' ('x' on the first plane)."""
    import pyvista as pv

    from .backend import check_backend
    from .session import Session
    from .spacetime import DrawOptions, SpaceTimeBuilder
    from .view import EditorView

    check_backend()
    t0 = time.perf_counter()
    ses = Session.for_motion(_crowd(crowd))
    g = ses.graph
    out = {"crowd": crowd, "V": g.V, "T": g.T, "N": g.N, "open_s": time.perf_counter() - t0}
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        pl.disable_anti_aliasing()
        scene = SpaceTimeBuilder(pl, g, ses.positions, options=DrawOptions(),
                                 original=ses.original_positions())
        scene.camera("iso")
        view = EditorView(pl, scene, ses)
        pl.show(auto_close=False)
        iren = pl.iren.interactor

        def key(sym):
            iren.SetKeySym(sym)
            iren.SetKeyCode(sym if len(sym) == 1 else "\0")
            t = time.perf_counter()
            iren.InvokeEvent("KeyPressEvent")
            return 1000 * (time.perf_counter() - t)

        def pin_plane(s):
            vs = g.plane(s)
            view.cmd.sel.clear()
            view.cmd.sel.picked = int(vs[0])
            key("l")
            return key("p"), len(vs)

        s1, s2 = _largest_planes(g)
        out["pin_plane_ms"], out["plane_size"] = pin_plane(s1)
        out["second_plane_ms"], _ = pin_plane(s2)
        out["constraints"] = ses.n_constraints
        if exact:
            t = time.perf_counter()
            view.wait_exact()
            out["exact_after_pins_s"] = time.perf_counter() - t
            out["state_after_pins"] = ses.state
            out["residual"] = ses.solve_stats.residual
        view.cmd.sel.clear()
        view._refresh()
        out.update(_drag(view, pl, scene, g, moves))
        out["constraints_in_drag"] = ses.n_constraints
        view.exact.cancel()
        view.cmd.sel.clear()
        vs = g.plane(s1)
        view.cmd.sel.picked = int(vs[0])
        key("l")
        out["release_plane_ms"] = key("x")
        view.exact.cancel()
    finally:
        pl.close()
    out["load_average"] = round(os.getloadavg()[0], 2)
    return out


def worker_speed_in_loop(seconds: float = 8.0, n_agents: int = 200, n_samples: int = 100) -> dict:
    """PCG iterations per second of the background exact solve, with the main
    thread asleep ('outside') and inside a real `iren.Start()` of the editor
    window ('inside'; needs a display).  The graph (n_agents x n_samples
    planes) goes the large-graph path through a lowered DIRECT_LIMIT, and the
    PCG is asked for a residual of 0 so that it runs for the whole measurement."""
    import pyvista as pv

    import solver.editor as E
    import solver.edit.iterative as IT
    from solver.dev.synth import marching_group
    from solver.edit.results import ExactJob

    from .app.jobs import ExactSolve
    from .session import Session
    from .spacetime import DrawOptions, SpaceTimeBuilder
    from .view import EditorView

    if not os.environ.get("DISPLAY"):
        raise InternalError("worker_speed_in_loop needs a display (DISPLAY unset)")
    count = {"n": 0}
    saved = E.DIRECT_LIMIT, IT.RTOL, ExactJob.run
    real_run = ExactJob.run

    def run(self, callback=None):
        def cb(it, r):
            count["n"] += 1
            return callback(it, r) if callback is not None else False
        return real_run(self, callback=cb)

    E.DIRECT_LIMIT, IT.RTOL, ExactJob.run = 1000, 0.0, run
    try:
        ses = Session.for_motion(marching_group(n_agents, n_samples * 30, fps=30, path="s",
                                                jitter=0.05, seed=1))
        g = ses.graph
        v = int(g.vertex(n_agents // 2, g.T // 2))
        w = int(g.vertex(0, 0))
        ses.drag_to({w: g.pos[w], v: g.pos[v] + 1j}, preview=True)
        ses.end_drag({w: g.pos[w], v: g.pos[v] + 1j}, background=True)
        job = ExactSolve(ses)
        job.start()
        time.sleep(1.0)
        n0, t0 = count["n"], time.perf_counter()
        time.sleep(seconds)
        outside = (count["n"] - n0) / (time.perf_counter() - t0)
        job.cancel()
        time.sleep(0.5)
        pl = pv.Plotter(window_size=(800, 600))
        scene = SpaceTimeBuilder(pl, g, ses.positions, options=DrawOptions(),
                                 original=ses.original_positions())
        scene.camera("iso")
        view = EditorView(pl, scene, ses)
        res = {}

        def begin(*_):
            pl.render_window.RemoveObserver(tag)
            view._solve_exact_in_background()
            res["n0"], res["t0"] = count["n"], time.perf_counter()

            def stop(*_):
                if time.perf_counter() - res["t0"] >= seconds and "inside" not in res:
                    res["inside"] = (count["n"] - res["n0"]) / (time.perf_counter() - res["t0"])
                    view.exact.cancel()
                    view.iren.TerminateApp()
            view.iren.AddObserver("TimerEvent", stop)
            view.iren.CreateRepeatingTimer(250)
        tag = pl.render_window.AddObserver("EndEvent", begin)
        pl.show()
        pl.close()
    finally:
        E.DIRECT_LIMIT, IT.RTOL, ExactJob.run = saved
    return {"V": g.V, "outside_steps_per_s": outside, "inside_steps_per_s": res.get("inside"),
            "load_average": round(os.getloadavg()[0], 2)}


if __name__ == "__main__":          # python -m stviz.bench_app [synthetic|real|loop]
    import json
    import sys
    what = sys.argv[1] if len(sys.argv) > 1 else "synthetic"
    row = worker_speed_in_loop() if what == "loop" else bench_window_costs(what)
    print(json.dumps(row, default=float))
    os._exit(0)
