"""The editor window's trace: with `trace` (a file object) every event and the
render it caused are JSON lines; `seen()` and `trace_ready()` tell a driver
what the window shows."""
from __future__ import annotations

import json
import time

import numpy as np


class Trace:
    """Trace lines for drivers and tests (part of EditorView)."""

    def _traced(self, what, t0, **extra):
        """One trace line: the event, when its handler started and when its frame was
        rendered (wall clock, seconds since the epoch, comparable across processes)."""
        if self._trace is None:
            return
        t1 = time.perf_counter()
        wall = time.time()
        rec = {"event": what, "wall_event": wall - (t1 - t0), "wall_rendered": wall,
               "ms": round(1000 * (t1 - t0), 3), "state": self.session.state}
        if what == "drag" and self.timing:
            rec.update({k: round(1000 * v, 3) for k, v in self.timing.items()
                        if k in ("solve", "update", "render")})
            rec.update(self.timing.get("kept", {}))       # served by what was kept (view/ahead.py)
        rec.update(extra)
        self._trace.write(json.dumps(rec) + "\n")
        self._trace.flush()

    def seen(self) -> dict:
        """What a key could have changed behind our back (VTK's own key handlers):
        the slider shown, how actors are drawn (wireframe / surface / points),
        stereo, the interactor style, the camera; and what is edited."""
        cam = self.renderer.GetActiveCamera()
        reps = sorted({int(a.GetProperty().GetRepresentation()) for a in self.renderer.GetActors()
                       if a.GetVisibility()})
        return {"slider": None if self._slider is None else bool(self._slider.GetEnabled()),
                "representations": reps,
                "stereo": bool(self.plotter.render_window.GetStereoRender()),
                "style": type(self.iren.GetInteractorStyle()).__name__,
                "camera": [round(float(x), 6) for x in cam.GetPosition() + cam.GetFocalPoint()],
                "props": int(self.renderer.GetViewProps().GetNumberOfItems()),
                "clips": list(self.session.clip_names),
                "constraints": int(len(self.session.layer)),
                "closed": self.closed, "message": self.message,
                "solve": self.solve_text() + self.ahead_text()}

    def trace_ready(self):
        """Trace line 'ready': the window size and where (window pixels, origin top
        left, as X and xdotool count) some vertices are drawn: every constrained
        one and a few free ones, so a driver can press on them."""
        held = sorted(self.session.constrained())
        self._traced("ready", time.perf_counter(), window=list(self.plotter.window_size),
                     probe=self.probe(), held=[int(v) for v in held])

    def probe(self) -> dict:
        """{vertex: [x, y]}: where (window pixels, origin top left) every constrained
        vertex (up to 50) and a few free ones are drawn, when inside the window
        and the vertex the picker finds there."""
        w, h = self.plotter.window_size
        g = self.graph
        held = sorted(self.session.constrained())
        free = [v for v in np.linspace(0, g.V - 1, 12).astype(int) if v not in set(held)]
        probe = {}
        for v in held[:50] + free:
            p = self.builder.meshes["vertices"].points[v]
            self.renderer.SetWorldPoint(float(p[0]), float(p[1]), float(p[2]), 1.0)
            self.renderer.WorldToDisplay()
            x, y, _ = self.renderer.GetDisplayPoint()
            if 0 <= x < w and 0 <= y < h and self.pick(int(round(x)), int(round(y))) == v:
                probe[int(v)] = [int(round(x)), int(h - 1 - round(y))]
        return probe
