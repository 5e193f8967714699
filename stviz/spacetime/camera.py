"""The space-time scene's camera: the presets (iso, top, side, slice, plan) and
framing the stack in the window's free part."""
from __future__ import annotations

import numpy as np

from solver.errors import StvizError

from stviz.choices import PRESETS
from .options import FIT_MARGIN_PX, TOP_RESERVED


class Camera:
    """Camera presets and framing (part of SpaceTimeBuilder)."""

    def fit(self) -> None:
        """Frame what the preset shows in the part of the window the overlays leave
        free (below the time label; FIT_MARGIN_PX around for the axes' labels):
        the data, or -- when the axes' labels would then run under the legend --
        the axes' box left of the legend.  From above: the ground and its axes."""
        W, H = self.plotter.window_size
        if W < 2 or H < 2:
            return
        legend = getattr(self, "legend_box", None)
        flat = self.preset in ("slice", "plan")
        if flat:
            self._fit_into(self._fit_box(), 0.0 if legend is None else 1.0 - legend[0])
            return
        self._fit_into(self.bounds, 0.0)
        if legend is not None and "axes" in self.actors:
            bx0, by0, bx1, by1 = self._ndc_box(self._axes_bounds, margin=True)
            lx0, ly0 = 2 * legend[0] - 1, 2 * legend[1] - 1
            lx1, ly1 = 2 * legend[2] - 1, 2 * legend[3] - 1
            if bx1 > lx0 and bx0 < lx1 and by1 > ly0 and by0 < ly1:
                self._fit_into(self._axes_bounds, 1.0 - legend[0])

    def _ndc_box(self, box, margin=False):
        """(x0, y0, x1, y1) normalised device coordinates of `box`'s corners on screen
        (widened by the label margin)."""
        W, H = self.plotter.window_size
        cam = self.plotter.renderer.GetActiveCamera()
        x0, x1, y0, y1, z0, z1 = box
        corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
        m = cam.GetCompositeProjectionTransformMatrix(W / H, -1, 1)
        M = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
        h = np.c_[corners, np.ones(8)] @ M.T
        ndc = h[:, :2] / h[:, 3:4]
        (a, b), (c, d) = ndc.min(axis=0), ndc.max(axis=0)
        if margin:
            mx, my = self._margins()
            a, b, c, d = a - 2 * mx / W, b - 2 * my / H, c + 2 * mx / W, d + 2 * my / H
        return a, b, c, d

    def _margins(self):
        W, H = self.plotter.window_size
        return min(FIT_MARGIN_PX, 0.06 * W), min(FIT_MARGIN_PX, 0.06 * H)

    def _fit_into(self, box, right_reserved):
        ren = self.plotter.renderer
        cam = ren.GetActiveCamera()
        W, H = self.plotter.window_size
        mx, my = self._margins()
        fx0, fx1 = 2.0 * mx / W - 1.0, 2.0 * ((1.0 - right_reserved) * W - mx) / W - 1.0
        fy0 = 2.0 * (my + getattr(self, "bottom_px", 0)) / H - 1.0   # the window's status lines
        fy1 = 1.0 - 2.0 * TOP_RESERVED - 2.0 * 10 / H
        if fx1 - fx0 < 0.2 or fy1 - fy0 < 0.2:       # no room: the camera as it is
            return
        cam.SetWindowCenter(0.0, 0.0)
        for _ in range(3):
            bx0, by0, bx1, by1 = self._ndc_box(box)
            f = min((fx1 - fx0) / max(bx1 - bx0, 1e-9), (fy1 - fy0) / max(by1 - by0, 1e-9))
            c = np.array([bx0 + bx1, by0 + by1]) / 2 + np.array(cam.GetWindowCenter())
            if abs(f - 1.0) > 1e-3:
                if cam.GetParallelProjection():
                    cam.SetParallelScale(cam.GetParallelScale() / f)
                else:
                    cam.Zoom(f)
                c = c * f
            cam.SetWindowCenter(*(c - np.array([(fx0 + fx1) / 2, (fy0 + fy1) / 2])))
        ren.ResetCameraClippingRange(*self.bounds)

    def _fit_box(self):
        x0, x1, y0, y1 = self.ground
        z = self.z_of(self.time) if self.preset == "plan" else float(self.sample_z[self.sample])
        return (x0, x1, y0, y1, z, z)

    def camera(self, preset: str = "iso") -> None:
        """Point the camera: 'iso', 'top' (orthographic), 'side', 'slice' (top view
        of the highlighted plane alone) or 'plan' (the crowd at the moment: discs
        at body radius, trails, obstacles, pins and drags)."""
        if preset not in PRESETS:
            raise StvizError(f"camera preset must be one of {', '.join(PRESETS)}, got {preset!r}")
        was, self.preset = self.preset, preset
        ren = self.plotter.renderer
        cam = ren.GetActiveCamera()
        x0, x1, y0, y1, z0, z1 = self.bounds
        c = np.array([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2])
        bounds = list(self.bounds)
        self.set_slab(self.sample if preset == "slice" else None)
        if preset == "iso":
            d, up, parallel = np.array([1.0, -1.4, 0.9]), (0, 0, 1), False
        elif preset == "top":
            d, up, parallel = np.array([0.0, 0.0, 1.0]), (0, 1, 0), True
        elif preset == "side":
            d, up, parallel = np.array([0.0, -1.0, 0.0]), (0, 0, 1), True
        else:
            zt = self.z_of(self.time) if preset == "plan" else self.sample_z[self.sample]
            c[2] = zt
            bounds[4] = bounds[5] = zt
            d, up, parallel = np.array([0.0, 0.0, 1.0]), (0, 1, 0), True
        cam.SetParallelProjection(parallel)
        cam.SetFocalPoint(*c)
        cam.SetPosition(*(c + d / np.linalg.norm(d)))
        cam.SetViewUp(*up)
        cam.SetWindowCenter(0.0, 0.0)
        ren.ResetCamera(*bounds)
        ren.ResetCameraClippingRange(*self.bounds)
        ren.camera_set = True          # pyvista: do not reset it on the first render
        if self.options.legend and (was == "plan") != (preset == "plan"):
            if "legend" in self.actors:                     # the plan has a legend of its own
                self.plotter.renderer.remove_legend(render=False)
                del self.actors["legend"]
            self._add_legend()
        if preset in ("slice", "plan"):
            self._flat_axes_at(c[2])
        self.fit()
        self._place_moment()
        self._apply_visibility()
