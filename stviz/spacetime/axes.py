"""The space-time scene's axes (the time axis in seconds, the plan view's
flat axes and scale) and its legend."""
from __future__ import annotations

import numpy as np
import pyvista as pv

from .options import ORIGINAL_RGB, EDITED_RGB, EDGE_RGB, HIGHLIGHT_RGB, OBSTACLE_RGB, WALL_RGB, MARKER_RGB, AXES_RGB, PALETTE, nice_step, nice_range, _lines
from solver.post.walls import walkable_of


class Axes:
    """Axes and legend (part of SpaceTimeBuilder)."""

    def _add_axes(self):
        x0, x1, y0, y1, z0, z1 = self.bounds
        t0 = float(self.graph.times[0])
        ax0, ax1, nx = nice_range(x0, x1, 4)
        ay0, ay1, ny = nice_range(y0, y1, 4)
        ta, tb = t0 + z0 / self.time_scale, t0 + z1 / self.time_scale
        at0, at1, nt = nice_range(ta, tb, 5)
        bounds = (ax0, ax1, ay0, ay1, self.z_of(at0), self.z_of(at1))
        self._axes_bounds = bounds
        self.actors["axes"] = self.plotter.show_bounds(
            bounds=bounds, axes_ranges=[ax0, ax1, ay0, ay1, at0, at1],
            xtitle="x (m)", ytitle="y (m)", ztitle="time (s)", n_xlabels=nx, n_ylabels=ny,
            n_zlabels=nt, fmt="%g", location="outer", color=(0.75, 0.75, 0.8), font_size=10,
            render=False)

    def _build_flat_axes(self):
        """Axes in the plane of the moment for the views from above ('slice',
        'plan'): x ticks along the ground's lower edge, y ticks along its left
        edge, labelled in metres at their world positions (so they line up with
        the crowd at any zoom), and a scale bar in the ground's lower left corner."""
        x0, x1, y0, y1 = self.ground
        span = max(x1 - x0, y1 - y0)
        tick = 0.012 * span
        step = nice_step(max(x1 - x0, y1 - y0), 6)
        xs = np.arange(np.ceil(x0 / step - 1e-9), np.floor(x1 / step + 1e-9) + 1) * step
        ys = np.arange(np.ceil(y0 / step - 1e-9), np.floor(y1 / step + 1e-9) + 1) * step
        pts = [(x0, y0), (x1, y0), (x0, y0), (x0, y1)]
        for x in xs:
            pts += [(x, y0), (x, y0 - tick)]
        for y in ys:
            pts += [(x0, y), (x0 - tick, y)]
        bar = nice_step(0.2 * (x1 - x0), 1)
        while bar > 0.3 * (x1 - x0):
            bar = nice_step(bar / 2.5, 1)
        bx, by = x1 - bar, y0 - 5.0 * tick            # under the ground's lower right corner
        pts += [(bx, by), (bx + bar, by), (bx, by - 0.6 * tick), (bx, by + 0.6 * tick),
                (bx + bar, by - 0.6 * tick), (bx + bar, by + 0.6 * tick)]
        p = np.asarray(pts, float)
        lines = pv.PolyData(np.column_stack([p, np.zeros(len(p))]))
        lines.verts = np.zeros(0, np.int64)
        lines.lines = _lines(np.arange(len(p)).reshape(-1, 2))
        self.meshes["flat_axes"] = lines
        a = self._raw_actor("flat_axes", lines, color=AXES_RGB, lighting=False)
        a.prop.line_width = 1.5
        self._scale_bar = (bar, bx, by)
        fmt = lambda v: f"{v + 0.0:g}"                  # no "-0"
        # y labels clear of their ticks whatever their length (a character is about 1.2 ticks)
        where = [(x, y0 - 2.6 * tick) for x in xs] + [(x0 - (1.6 + 0.65 * len(fmt(y))) * tick, y)
                                                      for y in ys]
        text = [fmt(x) for x in xs] + [fmt(y) for y in ys]
        where += [((x0 + x1) / 2, y0 - 5.0 * tick), (x0, y1 + 2.5 * tick),
                  (bx - 4.5 * tick, by)]                    # left of the bar: inside the frame
        text += ["x (m)", "y (m)", f"{bar:g} m"]
        q = np.asarray(where, float)
        labels = pv.PolyData(np.column_stack([q, np.zeros(len(q))]))
        labels["text"] = np.array(text)
        self.meshes["flat_labels"] = labels
        from vtkmodules.vtkRenderingLabel import vtkLabeledDataMapper
        mapper = vtkLabeledDataMapper()
        mapper.SetInputData(labels)
        mapper.SetLabelModeToLabelFieldData()
        mapper.SetFieldDataName("text")
        tp = mapper.GetLabelTextProperty()
        tp.SetFontSize(int(np.clip(min(self.plotter.window_size) / 50, 7, 13)))   # thumbnails: smaller
        tp.SetColor(*AXES_RGB)
        tp.SetJustificationToCentered()
        tp.SetVerticalJustificationToCentered()
        tp.SetBold(False)
        tp.SetShadow(False)
        from vtkmodules.vtkRenderingCore import vtkActor2D
        la = vtkActor2D()
        la.SetMapper(mapper)
        la.SetPickable(False)
        self.plotter.renderer.AddViewProp(la)
        self.actors["flat_labels"] = la

    def _flat_axes_at(self, z):
        for name in ("flat_axes", "flat_labels"):
            m = self.meshes.get(name)
            if m is not None:
                m.points[:, 2] = z
                m.GetPoints().Modified()
                m.Modified()

    def _add_legend(self):
        """The key to every glyph kind on screen."""
        mode = {"individual": "individual", "group": "group (connected piece)",
                "clip": "clip"}[self.options.colour]
        if getattr(self, "preset", "iso") == "plan":
            labels = [[f"individuals, r = {self.options.body_radius:.2g} m", PALETTE[1] / 255],
                      [f"trails: the last {self.options.trail:g} s", (0.75, 0.75, 0.8)],
                      ["pinned (where held)", MARKER_RGB["pinned"]],
                      ["dragged (to where)", MARKER_RGB["dragged"]],
                      ["the moment shown", HIGHLIGHT_RGB]]
        else:
            labels = [["original trajectories", ORIGINAL_RGB], ["edited trajectories", EDITED_RGB],
                      [f"vertices: colour per {mode}", PALETTE[1] / 255],
                      ["highlighted time: cones", HIGHLIGHT_RGB],
                      ["pinned", MARKER_RGB["pinned"]], ["dragged", MARKER_RGB["dragged"]],
                      ["selected", MARKER_RGB["selected"]], ["picked", MARKER_RGB["picked"]],
                      ["formation edges", EDGE_RGB]]
        walk = walkable_of(self.obstacles)
        if [ob for ob in self.obstacles if ob is not walk]:
            labels.append(["obstacles", OBSTACLE_RGB])
        if walk is not None:
            labels.append(["walls (walkable area)", WALL_RGB])
        w, h = self.plotter.window_size
        self.legend_box = None
        if w < 480 or h < 360:               # a thumbnail: the legend would cover it
            return
        rows = 0.022 * len(labels) * 600 / h
        width = 0.2 * 800 / w
        legend = self.plotter.add_legend(
            labels=labels, bcolor=(0.12, 0.12, 0.16), size=(width, rows),
            loc="lower right", face="rectangle", name="legend", font_family="arial")
        # pyvista places a right-hand legend by its height, not its width: put it
        # flush with the right edge ourselves
        legend.SetPosition(1.0 - width - 0.02, 0.05)
        self.actors["legend"] = legend
        self.legend_box = (1.0 - width - 0.02, 0.05, 0.98, 0.05 + rows)
