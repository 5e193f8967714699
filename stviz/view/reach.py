"""The reach of an edit in the editor window (issue 20 item 5): a band on the
time axis (the seconds before and after the picked vertex's plane) and a disc in
its plane (the metres around it), for the picked vertex: the reach its own
constraint has, or the one the next gesture gets.  The keys are in the help
(`n` on / off, `,` `.` seconds, `<` `>` metres: stviz.view.commands.change_reach).

The reach is measured on the original positions (solver.edit.reach), so the
disc is centred where the picked individual originally is at that plane."""
from __future__ import annotations

import math

import numpy as np
import pyvista as pv
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

REACH_RGB = (1.0, 0.62, 0.15)
DISC_OPACITY = 0.22
BAND_OPACITY = 0.55


class ReachView:
    """The reach's band and disc (part of EditorView)."""

    def _add_reach(self):
        """Two actors made once (shown or hidden later: no actor is added by a key)."""
        self._reach_meshes = {}
        self._reach_actors = {}
        for name, opacity in (("reach_disc", DISC_OPACITY), ("reach_ring", 0.9),
                              ("reach_band", BAND_OPACITY)):
            mesh = pv.PolyData()
            mapper = vtkPolyDataMapper()
            mapper.SetInputData(mesh)
            mapper.ScalarVisibilityOff()
            actor = vtkActor()
            actor.SetMapper(mapper)
            actor.SetPickable(False)
            actor.GetProperty().SetColor(*REACH_RGB)
            actor.GetProperty().SetOpacity(opacity)
            actor.GetProperty().LightingOff()
            actor.SetVisibility(False)
            self.renderer.AddActor(actor)
            self._reach_meshes[name], self._reach_actors[name] = mesh, actor

    def reach_shown(self):
        """(vertex, Spec) of the reach drawn now, or None."""
        v = self._drag["vertex"] if getattr(self, "_drag", None) else self.picked
        if v is None:
            return None
        spec = self.session.reach_of(v)
        if spec is None or not (math.isfinite(spec.seconds) or math.isfinite(spec.metres)):
            return None
        return v, spec

    def _draw_reach(self):
        shown = self.reach_shown()
        acts, meshes = self._reach_actors, self._reach_meshes
        if shown is None:
            for a in acts.values():
                a.SetVisibility(False)
            return
        v, spec = shown
        b, g = self.builder, self.graph
        z = float(b.z[v])
        c = g.pos[v]
        x0, x1, y0, y1 = b.ground
        if math.isfinite(spec.metres):
            r = float(spec.metres)
            lift = 0.02 * max(b.spacing, 1e-6)        # just above the plane, so it is not hidden
            meshes["reach_disc"].copy_from(pv.Disc(center=(c.real, c.imag, z + lift), inner=0.0,
                                                   outer=r, normal=(0, 0, 1), c_res=72))
            meshes["reach_ring"].copy_from(pv.Disc(center=(c.real, c.imag, z + lift), inner=0.96 * r,
                                                   outer=r, normal=(0, 0, 1), c_res=72))
        for n in ("reach_disc", "reach_ring"):
            acts[n].SetVisibility(math.isfinite(spec.metres))
        t = float(g.times[g.vsample[v]])
        lo = b.z_of(max(t - spec.seconds, float(g.times[0])))
        hi = b.z_of(min(t + spec.seconds, float(g.times[-1])))
        if hi <= lo:
            hi = lo + 0.05 * max(b.spacing, 1e-6)
        w = 0.012 * max(x1 - x0, y1 - y0)
        meshes["reach_band"].copy_from(pv.Box(bounds=(x0 - w, x0, y0 - w, y0, lo, hi)))
        acts["reach_band"].SetVisibility(True)

    def reach_geometry(self) -> dict:
        """What the reach actors draw (for tests): name -> (points (n, 3), visible)."""
        return {n: (np.asarray(m.points).copy(), bool(self._reach_actors[n].GetVisibility()))
                for n, m in self._reach_meshes.items()}
