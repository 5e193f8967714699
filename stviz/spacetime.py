"""The 3D space-time scene of a group motion graph (drawing only, no numerics).

The ground plane is x, y in metres; the vertical axis is time: a vertex of
plane (sample) s sits at z = times[s] * time_scale.  One :class:`SpaceTimeBuilder`
adds every actor to a given PyVista plotter and serves the interactive editor
(stviz/view), off-screen shots (stviz/shot.py) and scripted reviews alike:

* stacked time planes (outlines) and a time axis labelled in seconds;
* the graph: vertices as pickable points drawn as spheres, coloured by
  individual or by group (connected piece), formation edges in each plane and
  motion edges between planes;
* trajectories as space-time tubes, original (blue) and edited (white), with a
  legend; either can be hidden;
* obstacles (circles, polygons) extruded along time, semi-transparent;
* markers for pinned, dragged, selected and picked vertices;
* a highlighted time plane with small upright glyphs for the individuals
  present at that time.

:meth:`SpaceTimeBuilder.update` moves the graph to new (V,) positions by writing
the existing meshes' points in place (one shared point array for vertices,
formation edges, motion edges and the edited tubes' centre lines), so a live
drag never rebuilds a mesh.  :meth:`SpaceTimeBuilder.set_interactive` switches the
two heavy representations (sphere impostors, tube geometry) to points and
lines while a drag is in progress: the software rasteriser of a machine
without a GPU draws those several times faster.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pyvista as pv
from vtkmodules.vtkCommonDataModel import vtkPlane
from vtkmodules.vtkFiltersCore import vtkGlyph3D, vtkTubeFilter
from vtkmodules.vtkRenderingCore import vtkPolyDataMapper

from solver.errors import StvizError
from solver.post.obstacles import Circle, as_obstacles

from .choices import COLOUR_BY, PRESETS, SHOW  # noqa: E402  (re-exported)
MAX_PLANES = 24          # plane outlines drawn at most (every k-th plane of a long clip)
TUBES_UP_TO = 300        # individuals drawn as tubes; a larger crowd as lines (the tube
                         # geometry of 1000 x 100 costs 0.6 s a frame on a software rasteriser)
LOD_INDIVIDUALS = 200    # during a drag, at most about this many trajectories are drawn

BACKGROUND = (0.09, 0.09, 0.12)
ORIGINAL_RGB = (0.25, 0.50, 1.00)     # the paper's blue
EDITED_RGB = (1.00, 1.00, 1.00)       # ... and white
EDGE_RGB = (0.55, 0.58, 0.62)
MOTION_EDGE_RGB = (0.40, 0.42, 0.46)
PLANE_RGB = (0.28, 0.28, 0.36)
HIGHLIGHT_RGB = (1.00, 0.85, 0.35)
OBSTACLE_RGB = (0.95, 0.45, 0.20)
MARKER_RGB = {"pinned": (1.0, 0.15, 0.15), "dragged": (1.0, 0.95, 0.10),
              "selected": (0.10, 0.95, 0.95), "picked": (1.0, 0.25, 1.0),
              "hover": (0.85, 0.85, 0.85)}
AXES_RGB = (0.75, 0.75, 0.8)
MIN_PERSON_PX = 6.0      # the plan view draws every individual at least this wide on screen
FIT_MARGIN_PX = 70       # room around the framed box for the axes' labels
TOP_RESERVED = 0.11      # the top of the window: the time label, the window's slider
MARKER_SIZE = {"pinned": 2.2, "dragged": 2.6, "selected": 1.9, "picked": 3.0,
               "hover": 2.4}   # x vertex size

#: Individual colours (cycled): distinct on a dark background, none blue or white.
PALETTE = np.array([
    (230, 159, 0), (86, 180, 233), (0, 158, 115), (240, 228, 66), (213, 94, 0),
    (204, 121, 167), (141, 211, 199), (190, 186, 218), (251, 128, 114), (179, 222, 105),
    (252, 205, 229), (188, 128, 189), (255, 237, 111), (128, 177, 211), (253, 180, 98),
], dtype=np.uint8)


@dataclass
class DrawOptions:
    """What the scene shows.

    time_scale : scene units per second along z; None: the stack is as tall as
        the ground extent is wide.
    show : 'original', 'edited' or 'both' trajectory tubes.
    edges : draw formation and motion edges.
    planes : draw the time plane outlines.
    colour : colour vertices by 'individual', 'group' (connected piece) or 'clip'.
    vertex_size : vertex sphere diameter in pixels.
    time : highlighted time in seconds; None: the middle plane.
    axes : draw the labelled axes (x, y in metres, time in seconds, round ticks).
    legend : draw the legend of every glyph kind.
    fade : planes and edges fade with their distance from the highlighted time.
    body_radius : metres, the discs of the plan view.
    trail : seconds of trail behind each disc in the plan view.
    """

    time_scale: float | None = None
    show: str = "both"
    edges: bool = True
    planes: bool = True
    colour: str = "individual"
    vertex_size: float = 7.0
    time: float | None = None
    axes: bool = True
    legend: bool = True
    fade: bool = True
    body_radius: float = 0.25
    trail: float = 3.0

    def __post_init__(self):
        if self.time_scale is not None and not (np.isfinite(self.time_scale) and self.time_scale > 0):
            raise StvizError(f"time scale must be > 0, got {self.time_scale}")
        if self.show not in SHOW:
            raise StvizError(f"show must be one of {', '.join(SHOW)}, got {self.show!r}")
        if self.colour not in COLOUR_BY:
            raise StvizError(f"colour must be one of {', '.join(COLOUR_BY)}, got {self.colour!r}")
        if not self.vertex_size > 0:
            raise StvizError(f"vertex size must be > 0, got {self.vertex_size}")
        if self.time is not None and not np.isfinite(self.time):
            raise StvizError(f"time must be a finite number of seconds, got {self.time}")
        if not (np.isfinite(self.body_radius) and self.body_radius > 0):
            raise StvizError(f"body radius must be > 0 metres, got {self.body_radius}")

    def copy(self) -> "DrawOptions":
        return dataclasses.replace(self)


def nice_step(span: float, target: int = 5) -> float:
    """A round tick step (1, 2 or 5 times a power of ten) giving about `target` ticks."""
    if not (span > 0 and np.isfinite(span)):
        return 1.0
    raw = span / max(target, 1)
    mag = 10 ** np.floor(np.log10(raw))
    for m in (1, 2, 5, 10):
        if m * mag >= raw:
            return float(m * mag)
    return float(10 * mag)


def nice_range(lo: float, hi: float, target: int = 5):
    """(lo', hi', n): the range widened to round ticks and the number of labels."""
    step = nice_step(hi - lo, target)
    a, b = np.floor(lo / step + 1e-9) * step, np.ceil(hi / step - 1e-9) * step
    if b <= a:
        b = a + step
    return float(a), float(b), int(round((b - a) / step)) + 1


def _lines(segments: np.ndarray) -> np.ndarray:
    """(E, 2) vertex pairs -> VTK line connectivity."""
    segments = np.asarray(segments, np.int64).reshape(-1, 2)
    return np.column_stack([np.full(len(segments), 2), segments]).ravel()


def _polylines(graph, agents=None) -> np.ndarray:
    """One polyline per individual (or per individual of `agents`, indices on the
    N axis) through its vertices in time order (VTK connectivity)."""
    order = np.lexsort((graph.vsample, graph.vagent))          # by agent, then sample
    counts = np.bincount(graph.vagent, minlength=graph.N)
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    which = range(graph.N) if agents is None else sorted(set(int(a) for a in agents))
    parts = [np.r_[counts[n], order[starts[n]:starts[n] + counts[n]]] for n in which if counts[n] >= 2]
    return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, np.int64)


class SpaceTimeBuilder:
    """Build the space-time scene of `graph` into `plotter`.

    graph     : solver.graph.MotionGraph.
    positions : (V,) complex positions of the graph as drawn (vertices, edges,
                edited tubes); default the original positions graph.pos.
    obstacles : solver.post.obstacles Obstacle objects (Circle, ConvexPolygon) or
                their dicts, validated by solver.post.obstacles.as_obstacles.
    options   : DrawOptions.
    original  : (V,) complex positions of the original (blue) tubes; default
                graph.pos (e.g. the source motion of an edited scene).
    clips     : callable(vertex) -> clip name, for colouring by clip (default:
                graph.motion.meta['clip'] when present).
    extent    : further (K,) complex points the ground must cover (so two scenes
                drawn side by side share one framing).

    Attributes: ``meshes`` and ``actors`` by name: 'vertices',
    'formation_edges' (and 'formation_edges_lod', the subset drawn during a
    drag), 'motion_edges', 'original', 'edited', 'planes', 'highlight',
    'glyphs', 'obstacles', 'obstacle_slice', the markers 'pinned', 'dragged',
    'selected', 'picked', 'hover', the plan view's 'discs', 'trails',
    'plan_pinned', 'plan_dragged', and actors 'axes', 'legend', 'time_label'.
    Each actor draws its mesh itself (no copy), so
    ``actors[n].GetMapper().GetInput()`` is what is on screen.  ``z`` (V,)
    height of each vertex; ``sample`` the nearest plane to ``time``;
    ``positions`` (V,) complex as drawn; ``bounds``; ``preset`` the camera.
    """

    def __init__(self, plotter, graph, positions=None, obstacles=(), options=None, original=None,
                 clips=None, extent=None):
        self.plotter = plotter
        self._extra = np.zeros(0, complex) if extent is None else np.asarray(extent, complex).ravel()
        self.graph = graph
        self.options = options or DrawOptions()
        self.obstacles = as_obstacles(obstacles)
        g = graph
        self.positions = np.array(g.pos if positions is None else positions, dtype=complex)
        if self.positions.shape != (g.V,):
            raise StvizError(f"positions must be shaped ({g.V},), got {self.positions.shape}")
        self.original = np.array(g.pos if original is None else original, dtype=complex)
        if self.original.shape != (g.V,):
            raise StvizError(f"original positions must be shaped ({g.V},), got {self.original.shape}")
        labels = g.motion.meta.get("clip")
        if clips is not None:
            self._clip_of = np.array([str(clips(v)) for v in range(g.V)], dtype=object)
        elif labels is not None:
            self._clip_of = np.asarray([str(labels[n]) for n in g.vagent], dtype=object)
        else:
            self._clip_of = np.full(g.V, "clip", dtype=object)
        self.meshes: dict[str, pv.PolyData] = {}
        self.actors: dict = {}
        self._line_mappers: dict = {}
        self._tube_mappers: dict = {}
        self._interactive = False
        self._slab = None
        self.preset = "iso"
        self.time = float(g.times[0])
        self._marker_vertices = {k: np.zeros(0, np.int64) for k in MARKER_RGB}
        self._glyph_vertices = np.zeros(0, np.int64)
        self._extent()
        self._build()
        self.set_time(self.options.time)
        self._apply_visibility()

    # -- geometry of the stack ---------------------------------------------------
    def _extent(self):
        g, o = self.graph, self.options
        allz = np.r_[g.pos, self.positions, self.original, self._extra]
        x0, x1 = float(allz.real.min()), float(allz.real.max())
        y0, y1 = float(allz.imag.min()), float(allz.imag.max())
        for ob in self.obstacles:
            bx0, by0, bx1, by1 = (float(b) for b in ob.bounds())
            x0, x1, y0, y1 = min(x0, bx0), max(x1, bx1), min(y0, by0), max(y1, by1)
        width = max(x1 - x0, y1 - y0, 1e-3)
        pad = 0.04 * width
        self.ground = (x0 - pad, x1 + pad, y0 - pad, y1 + pad)
        duration = float(g.times[-1] - g.times[0])
        if o.time_scale is not None:
            self.time_scale = float(o.time_scale)
        else:
            self.time_scale = width / duration if duration > 0 else 1.0
        self.sample_z = (g.times - g.times[0]) * self.time_scale      # (T,)
        self.z = self.sample_z[g.vsample]                               # (V,)
        self.spacing = float(self.sample_z[1] - self.sample_z[0]) if g.T > 1 else width / 10
        e = g.formation_edges
        u = float(np.median(np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]]))) if len(e) else width / 20
        diag = float(np.hypot(x1 - x0, y1 - y0)) or 1.0
        crowd = 0.06 if g.N <= 60 else 0.035          # thinner tubes in a crowd
        self.tube_radius = max(crowd * u, 0.0008 * diag)
        # smaller vertices in a large graph, so the tubes stay readable
        self.vertex_px = o.vertex_size * (1.0 if g.V <= 2000 else 0.7 if g.V <= 8000 else 0.5)
        self.glyph_radius = max(0.2 * min(u, 1.5), 0.003 * diag)    # about a person's size
        zt = self.sample_z[-1] if g.T > 1 else self.spacing
        self.bounds = (*self.ground, -0.5 * self.spacing if g.T == 1 else 0.0, float(zt))

    def xyz(self, positions) -> np.ndarray:
        """(V,) complex -> (V, 3) scene coordinates."""
        return np.column_stack([positions.real, positions.imag, self.z])

    def z_of(self, t: float) -> float:
        return float((t - self.graph.times[0]) * self.time_scale)

    # -- construction ----------------------------------------------------------------
    def _build(self):
        g, o, pl = self.graph, self.options, self.plotter
        pl.set_background(BACKGROUND)
        verts = pv.PolyData(self.xyz(self.positions))
        verts.point_data["rgb"] = self._vertex_colours()
        self.meshes["vertices"] = verts
        actor = self._raw_actor("vertices", verts, point_size=self.vertex_px, spheres=True)
        actor.SetPickable(True)
        self._colour_by_rgb(actor.GetMapper())
        fe = self._sharing(verts, lines=_lines(g.formation_edges))
        fe.point_data["rgba"] = np.tile(np.r_[np.array(EDGE_RGB) * 255, 255].astype(np.uint8), (g.V, 1))
        self.meshes["formation_edges"] = fe
        fa = self._raw_actor("formation_edges", fe, color=EDGE_RGB, lighting=False)
        self._colour_by_rgb(fa.GetMapper(), "rgba")
        self._edge_sample = g.vsample[g.formation_edges[:, 0]] if len(g.formation_edges) \
            else np.zeros(0, np.int64)
        lod = self._sharing(verts, lines=np.zeros(0, np.int64))
        self.meshes["formation_edges_lod"] = lod
        self._raw_actor("formation_edges_lod", lod, color=EDGE_RGB, lighting=False)
        poly = _polylines(g)
        me = self._sharing(verts, lines=poly)
        self.meshes["motion_edges"] = me
        self._raw_actor("motion_edges", me, color=MOTION_EDGE_RGB, lighting=False)
        orig = pv.PolyData(self.xyz(self.original))
        orig.lines = poly
        orig.verts = np.zeros(0, np.int64)
        self.meshes["original"] = orig
        self._tube_actor("original", orig, ORIGINAL_RGB)
        self._tube_actor("edited", me, EDITED_RGB)
        self._build_planes()
        self._build_highlight()
        self._build_obstacles()
        for kind in MARKER_RGB:
            m = pv.PolyData(np.zeros((0, 3)))
            self.meshes[kind] = m
            self._raw_actor(kind, m, color=MARKER_RGB[kind],
                            point_size=max(self.vertex_px, 5.0) * MARKER_SIZE[kind], spheres=True)
        self._build_plan()
        if o.axes:
            self._add_axes()
            self._build_flat_axes()
        if o.legend:
            self._add_legend()
        self.actors["time_label"] = pl.add_text("", position="upper_left", font_size=9,
                                                color=HIGHLIGHT_RGB, name="time_label", render=False)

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

    def _raw_actor(self, name, mesh_or_port, color=None, opacity=None, lighting=True,
                   point_size=None, spheres=False):
        """An actor drawing exactly `mesh_or_port` (a PolyData, drawn as is, not a
        copy: its points are what update() writes, or a pipeline output port)."""
        mapper = vtkPolyDataMapper()
        if isinstance(mesh_or_port, pv.PolyData):
            mapper.SetInputData(mesh_or_port)
        else:
            mapper.SetInputConnection(mesh_or_port)
        mapper.ScalarVisibilityOff()
        actor = pv.Actor(mapper=mapper)
        actor.SetPickable(False)
        prop = actor.prop
        if color is not None:
            prop.color = color
        if opacity is not None:
            prop.opacity = opacity
        prop.lighting = lighting
        if point_size is not None:
            prop.point_size = point_size
        prop.render_points_as_spheres = spheres
        self.plotter.add_actor(actor, name=name, reset_camera=False, render=False)
        self.actors[name] = actor
        return actor

    @staticmethod
    def _colour_by_rgb(mapper, name="rgb"):
        mapper.SetScalarModeToUsePointFieldData()
        mapper.SelectColorArray(name)
        mapper.SetColorModeToDirectScalars()
        mapper.ScalarVisibilityOn()

    def _sharing(self, verts, lines):
        mesh = pv.PolyData()
        mesh.SetPoints(verts.GetPoints())
        mesh.lines = lines
        return mesh

    def _vertex_colours(self) -> np.ndarray:
        g, mode = self.graph, self.options.colour
        if mode == "individual":
            key = np.asarray(g.vagent)
        elif mode == "group":
            key = np.asarray(g.component)
        else:
            _, key = np.unique(self._clip_of.astype(str), return_inverse=True)
        return PALETTE[np.asarray(key).ravel() % len(PALETTE)]

    def set_colour(self, mode: str) -> None:
        """Colour vertices (and the time plane's glyphs) by individual, group or clip."""
        if mode not in COLOUR_BY:
            raise StvizError(f"colour must be one of {', '.join(COLOUR_BY)}, got {mode!r}")
        self.options.colour = mode
        verts = self.meshes["vertices"]
        verts.point_data["rgb"] = self._vertex_colours()
        verts.Modified()
        if self.options.legend and "legend" in self.actors:
            self.plotter.renderer.remove_legend(render=False)
            self._add_legend()
        self.set_time_continuous(self.time)

    def _tube_actor(self, name, lines_mesh, rgb):
        tube = vtkTubeFilter()
        tube.SetInputData(lines_mesh)
        tube.SetRadius(self.tube_radius)
        tube.SetNumberOfSides(8)
        tube.CappingOn()
        actor = self._raw_actor(name, tube.GetOutputPort(), color=rgb)
        tube_mapper = actor.GetMapper()
        line_mapper = vtkPolyDataMapper()
        line_mapper.SetInputData(lines_mesh)
        line_mapper.ScalarVisibilityOff()
        self._tube_mappers[name] = tube_mapper
        self._line_mappers[name] = line_mapper
        self._full_lines = getattr(self, "_full_lines", {})
        self._full_lines[name] = lines_mesh
        if self.graph.N > TUBES_UP_TO:           # a large crowd: lines, even when still
            actor.mapper = line_mapper
            actor.prop.line_width = 2
        self._tubes = getattr(self, "_tubes", {})
        self._tubes[name] = tube

    def _build_planes(self):
        x0, x1, y0, y1 = self.ground
        # at most MAX_PLANES outlines (every k-th plane), else they merge into walls
        step = self._plane_step = int(np.ceil(self.graph.T / MAX_PLANES))
        zs = self.sample_z[::step]
        T = len(zs)
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        pts = np.zeros((T, 4, 3))
        pts[:, :, :2] = corners
        pts[:, :, 2] = zs[:, None]
        ids = np.arange(4 * T).reshape(T, 4)
        lines = np.column_stack([np.full(T, 5), ids, ids[:, 0]]).ravel()
        planes = pv.PolyData(pts.reshape(-1, 3))
        planes.verts = np.zeros(0, np.int64)
        planes.lines = lines
        planes.point_data["rgba"] = np.tile(np.r_[np.array(PLANE_RGB) * 255, 255].astype(np.uint8),
                                            (4 * T, 1))
        self.meshes["planes"] = planes
        self._plane_z = np.repeat(zs, 4)
        a = self._raw_actor("planes", planes, color=PLANE_RGB, lighting=False)
        self._colour_by_rgb(a.GetMapper(), "rgba")

    def _build_highlight(self):
        x0, x1, y0, y1 = self.ground
        quad = pv.PolyData(np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float),
                           faces=[4, 0, 1, 2, 3])
        quad.lines = [5, 0, 1, 2, 3, 0]
        self.meshes["highlight"] = quad
        self._raw_actor("highlight", quad, color=HIGHLIGHT_RGB, opacity=0.16, lighting=False)
        # upright glyphs (cones along +z) at the individuals present at that time
        at = pv.PolyData(np.zeros((0, 3)))
        self.meshes["glyph_points"] = at
        r = self.glyph_radius
        cone = pv.Cone(center=(0, 0, 1.5 * r), direction=(0, 0, 1), height=3 * r, radius=r,
                       resolution=10)
        glyph = vtkGlyph3D()
        glyph.SetInputData(at)
        glyph.SetSourceData(cone)
        glyph.SetScaleModeToDataScalingOff()
        glyph.OrientOff()
        glyph.SetColorModeToColorByScalar()
        self._glyph = glyph
        self._colour_by_rgb(self._raw_actor("glyphs", glyph.GetOutputPort()).GetMapper())

    def _build_plan(self):
        """The plan view's actors: a disc at body radius per individual present,
        its trail, and the crowd's pins and drags flattened onto the moment."""
        at = pv.PolyData(np.zeros((0, 3)))
        self.meshes["disc_points"] = at
        disc = pv.Disc(inner=0.0, outer=self.options.body_radius, r_res=1, c_res=24)
        glyph = vtkGlyph3D()
        glyph.SetInputData(at)
        glyph.SetSourceData(disc)
        glyph.SetScaleModeToDataScalingOff()
        glyph.OrientOff()
        glyph.SetColorModeToColorByScalar()
        self._discs = glyph
        a = self._raw_actor("discs", glyph.GetOutputPort(), lighting=False)
        self._colour_by_rgb(a.GetMapper())
        # every individual at least MIN_PERSON_PX wide, however large the ground
        people = self._raw_actor("people", at, lighting=False, point_size=MIN_PERSON_PX, spheres=True)
        self._colour_by_rgb(people.GetMapper())
        trails = pv.PolyData(np.zeros((0, 3)))
        self.meshes["trails"] = trails
        self._raw_actor("trails", trails, color=(0.75, 0.75, 0.8), lighting=False)
        for kind in ("pinned", "dragged"):
            m = pv.PolyData(np.zeros((0, 3)))
            self.meshes[f"plan_{kind}"] = m
            self._raw_actor(f"plan_{kind}", m, color=MARKER_RGB[kind], lighting=False,
                            point_size=self.options.vertex_size * 1.4, spheres=True)

    def _build_obstacles(self):
        if not self.obstacles:
            return
        z0, z1 = self.bounds[4], self.bounds[5]
        h = max(z1 - z0, self.spacing)
        parts = []
        for ob in self.obstacles:
            if isinstance(ob, Circle):
                cx, cy, r = ob.center.real, ob.center.imag, ob.radius
                parts.append(pv.Cylinder(center=(cx, cy, z0 + h / 2), direction=(0, 0, 1),
                                         radius=r, height=h, resolution=48, capping=True))
            else:
                p = np.asarray(ob.points, float)
                base = pv.PolyData(np.column_stack([p, np.full(len(p), z0)]),
                                   faces=np.r_[len(p), np.arange(len(p))])
                parts.append(base.extrude((0, 0, h), capping=True).triangulate())
        mesh = pv.merge(parts) if len(parts) > 1 else parts[0]
        self.meshes["obstacles"] = mesh
        self._raw_actor("obstacles", mesh, color=OBSTACLE_RGB, opacity=0.35)
        feet = []
        for ob in self.obstacles:
            if isinstance(ob, Circle):
                cx, cy, r = ob.center.real, ob.center.imag, ob.radius
                a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
                p = np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
            else:
                p = np.asarray(ob.points, float)
            feet.append(pv.PolyData(np.column_stack([p, np.zeros(len(p))]),
                                    faces=np.r_[len(p), np.arange(len(p))]).triangulate())
        foot = pv.merge(feet) if len(feet) > 1 else feet[0]
        self.meshes["obstacle_slice"] = foot
        self._raw_actor("obstacle_slice", foot, color=OBSTACLE_RGB, opacity=0.6, lighting=False)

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
        if self.obstacles:
            labels.append(["obstacles", OBSTACLE_RGB])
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

    def remove(self) -> None:
        """Take every actor of this scene off the plotter (before building another
        scene on it, e.g. after a composition operation changed the graph)."""
        pl = self.plotter
        for name, actor in list(self.actors.items()):
            if name == "axes":
                pl.renderer.remove_bounds_axes()
            elif name == "flat_labels":
                pl.renderer.RemoveViewProp(actor)
            elif name == "legend":
                pl.renderer.remove_legend(render=False)
            else:
                pl.renderer.remove_actor(actor, reset_camera=False, render=False)
        self.actors.clear()

    # -- live updates ------------------------------------------------------------------
    def update(self, positions) -> None:
        """Move the graph (vertices, edges, edited tubes, markers, glyphs) to `positions`
        (V,) complex, writing the existing point arrays in place."""
        z = np.asarray(positions)
        self.positions = np.array(z, dtype=complex)
        verts = self.meshes["vertices"]
        p = verts.points                      # a view of the VTK array
        p[:, 0] = z.real
        p[:, 1] = z.imag
        lod = getattr(self, "_lod", None)
        if lod:                               # a crowd being dragged: its compact copy
            q = lod["points"].points
            q[:, 0] = z.real[lod["idx"]]
            q[:, 1] = z.imag[lod["idx"]]
            lod["points"].GetPoints().Modified()
        else:
            verts.GetPoints().Modified()
        for kind, idx in self._marker_vertices.items():
            if len(idx):
                self._write_xy(self.meshes[kind], idx)
        # the moment's glyphs follow, unless hidden (a crowd being dragged: they are
        # placed again when the drag ends and they show)
        if self.preset == "plan" or (len(self._glyph_vertices) and self.actors["glyphs"].GetVisibility()):
            self._place_moment()

    def _write_xy(self, mesh, idx):
        q = mesh.points
        q[:, 0] = self.positions.real[idx]
        q[:, 1] = self.positions.imag[idx]
        mesh.GetPoints().Modified()

    def set_markers(self, pinned=(), dragged=(), selected=(), picked=None, hover=None) -> None:
        """Mark vertices: pinned, dragged, selected and the picked one (iterables of
        vertex indices; picked: one vertex or None)."""
        sets = {"pinned": pinned, "dragged": dragged, "selected": selected,
                "picked": () if picked is None else (picked,)}
        if hover is not None or "hover" in self._marker_vertices:
            sets["hover"] = () if hover is None else (hover,)
        for kind, vs in sets.items():
            idx = np.array(sorted(int(v) for v in vs), np.int64)
            if np.array_equal(idx, self._marker_vertices[kind]):
                continue
            self._marker_vertices[kind] = idx
            self.meshes[kind].copy_from(pv.PolyData(self.xyz(self.positions)[idx]))
        self._flat_markers()

    def set_hover(self, v) -> None:
        """Mark the vertex under the mouse (None: none)."""
        idx = np.array([] if v is None else [int(v)], np.int64)
        self._marker_vertices["hover"] = idx
        self.meshes["hover"].copy_from(pv.PolyData(self.xyz(self.positions)[idx]))

    def _flat_markers(self):
        zt = self.z_of(self.time) + 0.003 * self.spacing
        for kind in ("pinned", "dragged"):
            idx = self._marker_vertices[kind]
            p = np.column_stack([self.positions.real[idx], self.positions.imag[idx],
                                 np.full(len(idx), zt)])
            self.meshes[f"plan_{kind}"].copy_from(pv.PolyData(p))

    def set_time(self, time=None) -> int:
        """Highlight the plane nearest `time` seconds (None: the middle); return its sample."""
        g = self.graph
        s = g.T // 2 if time is None else int(np.argmin(np.abs(g.times - float(time))))
        return self.set_sample(s)

    def set_sample(self, sample: int) -> int:
        g = self.graph
        s = int(np.clip(sample, 0, g.T - 1))
        self.set_time_continuous(float(g.times[s]))
        return s

    def _moment(self, t):
        """Vertices (a, b) and weight w: each individual present at time t is at
        (1 - w) z[a] + w z[b] (planes s, s+1 around t)."""
        g = self.graph
        s = int(np.clip(np.searchsorted(g.times, t, side="right") - 1, 0, g.T - 1))
        if s >= g.T - 1 or t <= g.times[s]:
            idx = g.vid[s][g.vid[s] >= 0]
            return idx, idx, 0.0, s
        w = float((t - g.times[s]) / (g.times[s + 1] - g.times[s]))
        a, b = g.vid[s], g.vid[s + 1]
        both = (a >= 0) & (b >= 0)
        only_a = (a >= 0) & (b < 0) & (w < 0.5)
        only_b = (b >= 0) & (a < 0) & (w >= 0.5)
        A = np.r_[a[both], a[only_a], b[only_b]]
        B = np.r_[b[both], a[only_a], b[only_b]]
        return A, B, w, s

    def set_time_continuous(self, t: float) -> None:
        """Highlight the moment `t` seconds (between planes: the individuals between
        their vertices), for playback and the plan view."""
        g = self.graph
        t = float(np.clip(t, g.times[0], g.times[-1]))
        self.time = t
        A, B, w, s = self._moment(t)
        self.sample = int(np.argmin(np.abs(g.times - t)))
        zt = self.z_of(t)
        quad = self.meshes["highlight"]
        quad.points[:, 2] = zt
        quad.GetPoints().Modified()
        foot = self.meshes.get("obstacle_slice")
        if foot is not None:
            foot.points[:, 2] = zt + 0.002 * self.spacing     # above the highlight quad
            foot.GetPoints().Modified()
        self._glyph_vertices = A
        self._moment_ab = (A, B, w)
        if self.preset == "plan":
            self._flat_axes_at(zt + 0.002 * self.spacing)
        elif self.preset == "slice":
            self._flat_axes_at(float(self.sample_z[self.sample]))
        self._place_moment()
        self._fade()
        label = self.actors.get("time_label")
        if label is not None:
            n_total = g.N
            label.SetText(label.UpperLeft, f"t = {t:.2f} s   plane {self.sample + 1} of {g.T}   "
                                           f"{len(A)} present / {n_total} individuals")
        if self._slab is not None:
            self.set_slab(self.sample)

    def _place_moment(self):
        A, B, w = getattr(self, "_moment_ab", (np.zeros(0, int),) * 2 + (0.0,))
        zt = self.z_of(self.time)
        p = (1 - w) * self.positions[A] + w * self.positions[B]
        rgb = self.meshes["vertices"].point_data["rgb"][A]
        at = pv.PolyData(np.column_stack([p.real, p.imag, np.full(len(A), zt)]))
        at.point_data["rgb"] = rgb
        self.meshes["glyph_points"].copy_from(at)
        self._glyph.SetInputData(self.meshes["glyph_points"])
        self._glyph.Modified()
        if self.preset != "plan":            # the plan's discs and trails only when shown
            return
        disc = pv.PolyData(np.column_stack([p.real, p.imag, np.full(len(A), zt + 0.001 * self.spacing)]))
        disc.point_data["rgb"] = rgb
        self.meshes["disc_points"].copy_from(disc)
        self._discs.SetInputData(self.meshes["disc_points"])
        self._discs.Modified()
        self._trails(p, A)
        self._flat_markers()

    def _trails(self, now, A):
        """Each present individual's path over the last `trail` seconds, flattened
        onto the moment's height."""
        g = self.graph
        zt = self.z_of(self.time) + 0.0005 * self.spacing
        past = np.nonzero((g.times <= self.time) & (g.times >= self.time - self.options.trail))[0]
        pts, lines = [], []
        k = 0
        agent = g.vagent[A]
        for j, n in enumerate(agent):
            vs = g.vid[past, n]
            vs = vs[vs >= 0]
            chain = [self.positions[v] for v in vs] + [now[j]]
            if len(chain) < 2:
                continue
            pts += chain
            lines += [len(chain)] + list(range(k, k + len(chain)))
            k += len(chain)
        mesh = self.meshes["trails"]
        if pts:
            z = np.asarray(pts)
            new = pv.PolyData(np.column_stack([z.real, z.imag, np.full(len(z), zt)]))
            new.verts = np.zeros(0, np.int64)
            new.lines = np.asarray(lines, np.int64)
            mesh.copy_from(new)
        else:
            mesh.copy_from(pv.PolyData(np.zeros((0, 3))))

    def _fade(self):
        """Planes and formation edges fade with their distance from the moment."""
        if not self.options.fade:
            alpha_e = np.full(self.graph.V, 255, np.uint8)
            alpha_p = np.full(len(self._plane_z), 255, np.uint8)
        else:
            zt = self.z_of(self.time)
            span = max(self.bounds[5] - self.bounds[4], 1e-9)
            tau = 0.1 * span
            alpha_e = (255 * np.clip(np.exp(-np.abs(self.z - zt) / tau), 0.03, 1)).astype(np.uint8)
            alpha_p = (255 * np.clip(np.exp(-np.abs(self._plane_z - zt) / tau), 0.08, 1)).astype(np.uint8)
        fe = self.meshes["formation_edges"]
        fe.point_data["rgba"][:, 3] = alpha_e
        fe.GetPointData().GetArray("rgba").Modified()
        pl = self.meshes["planes"]
        pl.point_data["rgba"][:, 3] = alpha_p
        pl.GetPointData().GetArray("rgba").Modified()

    # -- what is visible -----------------------------------------------------------
    def set_option(self, **changes) -> None:
        """Change show / edges / planes / fade and update visibility (no rebuild)."""
        for k, v in changes.items():
            if k not in ("show", "edges", "planes", "fade"):
                raise StvizError(f"set_option: {k} cannot be changed on a built scene")
            setattr(self.options, k, v)
        self.options.__post_init__()
        if "fade" in changes:
            self._fade()
        self._apply_visibility()

    def _apply_visibility(self):
        o = self.options
        plan = self.preset == "plan"
        vis = {
            "formation_edges": o.edges and not self._interactive and not plan,
            "formation_edges_lod": o.edges and self._interactive and not plan,
            "motion_edges": o.edges and o.show == "original" and not plan,
            "original": o.show in ("original", "both") and not plan,
            "edited": o.show in ("edited", "both") and not plan,
            "planes": o.planes and not self._interactive and not plan,
            "vertices": not plan, "obstacles": not plan,
            "glyphs": not plan and not (self._interactive and self.graph.N > LOD_INDIVIDUALS),
            "selected": True, "picked": not plan, "pinned": not plan, "dragged": not plan,
            "discs": plan, "trails": plan, "plan_pinned": plan, "plan_dragged": plan,
            "highlight": not self._interactive or plan, "hover": not plan,
            "people": plan,
        }
        for name, on in vis.items():
            if name in self.actors:
                self.actors[name].SetVisibility(bool(on))
        crowd_drag = self._interactive and self.graph.N > LOD_INDIVIDUALS
        flat = self.preset in ("slice", "plan")
        shown = {"axes": not flat, "legend": True, "flat_axes": flat, "flat_labels": flat}
        for name, on in shown.items():         # static: left out while a crowd is dragged
            if name in self.actors:
                self.actors[name].SetVisibility(bool(not crowd_drag and on))

    def set_interactive(self, on: bool, planes=(), agents=()) -> None:
        """Cheap drawing during a drag: points instead of spheres, lines instead of
        tubes, no plane outlines, and formation edges only on every k-th plane (as
        the outlines), on `planes` (e.g. the dragged vertices' planes) and on the
        highlighted plane.  Software rasterisers pay per line fragment, and the
        long Delaunay edges of a sparse real crowd cost most of a frame."""
        on = bool(on)
        if on == self._interactive:
            return
        self._interactive = on
        g = self.graph
        if on:
            keep = np.zeros(g.T, bool)
            if g.N <= LOD_INDIVIDUALS:          # a crowd: only the planes being dragged
                keep[::self._plane_step] = True
            keep[[int(p) for p in planes]] = True
            keep[self.sample] = True
            e = g.formation_edges
            self.meshes["formation_edges_lod"].lines = _lines(e[keep[self._edge_sample]])
        if g.N > LOD_INDIVIDUALS:
            # A crowd: while dragging, a compact copy of a subset -- every k-th
            # trajectory and the dragged ones, their vertices and those of the
            # planes kept -- with points of its own, so a move uploads those
            # and not the whole graph's (three mappers share the full points);
            # everything again on release.
            vmap = self.actors["vertices"].GetMapper()
            emap = self.actors["formation_edges_lod"].GetMapper()
            if on:
                k = int(np.ceil(g.N / LOD_INDIVIDUALS))
                agents = set(range(0, g.N, k)) | {int(a) for a in agents}
                idx = np.nonzero(np.isin(g.vagent, sorted(agents)) | keep[g.vsample])[0]
                where = np.full(g.V, -1, np.int64)
                where[idx] = np.arange(len(idx))
                pts = self.xyz(self.positions)[idx]
                lod = pv.PolyData(pts)
                lod.point_data["rgb"] = self.meshes["vertices"].point_data["rgb"][idx]
                lines = _polylines(g, agents)
                remap = lines.copy()
                pos = 0
                while pos < len(lines):                    # VTK connectivity: n, ids...
                    n = int(lines[pos])
                    remap[pos + 1:pos + 1 + n] = where[lines[pos + 1:pos + 1 + n]]
                    pos += n + 1
                edited = pv.PolyData()
                edited.SetPoints(lod.GetPoints())
                edited.lines = remap
                fe = g.formation_edges[keep[self._edge_sample]]
                edges = pv.PolyData()
                edges.SetPoints(lod.GetPoints())
                edges.lines = _lines(where[fe]) if len(fe) else np.zeros(0, np.int64)
                original = pv.PolyData(self.xyz(self.original)[idx])
                original.verts = np.zeros(0, np.int64)
                original.lines = remap
                self._lod = {"idx": idx, "points": lod, "edited": edited, "original": original}
                vmap.SetInputData(lod)
                emap.SetInputData(edges)
                self._line_mappers["edited"].SetInputData(edited)
                self._line_mappers["original"].SetInputData(original)
            else:
                self._lod = None
                vmap.SetInputData(self.meshes["vertices"])
                emap.SetInputData(self.meshes["formation_edges_lod"])
                for name in ("original", "edited"):
                    self._line_mappers[name].SetInputData(self._full_lines[name])
        self.actors["vertices"].prop.render_points_as_spheres = not on
        self._apply_visibility()
        tubes = g.N <= TUBES_UP_TO
        for name in ("original", "edited"):
            actor = self.actors[name]
            actor.mapper = self._tube_mappers[name] if (tubes and not on) else self._line_mappers[name]
            actor.prop.line_width = 1 if on else (2 if not tubes else 1)
            self._reclip(actor.mapper)

    # -- one time slice ------------------------------------------------------------------
    def _mappers(self):
        for name, actor in self.actors.items():
            if hasattr(actor, "GetMapper") and actor.GetMapper() is not None and \
                    name not in ("axes", "flat_labels"):
                yield actor.GetMapper()
        yield from self._line_mappers.values()
        yield from self._tube_mappers.values()

    def set_slab(self, sample: int | None) -> None:
        """Show only what lies within half a plane spacing of plane `sample` (None: all)."""
        for m in set(self._mappers()):
            m.RemoveAllClippingPlanes()
        if sample is None:
            self._slab = None
            return
        self._slab = int(sample)
        h = 0.5 * self.spacing
        zt = self.sample_z[self._slab]
        lo, hi = vtkPlane(), vtkPlane()
        lo.SetOrigin(0, 0, zt - h)
        lo.SetNormal(0, 0, 1)
        hi.SetOrigin(0, 0, zt + h)
        hi.SetNormal(0, 0, -1)
        self._slab_planes = (lo, hi)
        for m in set(self._mappers()):
            self._reclip(m)

    def _reclip(self, mapper):
        mapper.RemoveAllClippingPlanes()
        if self._slab is not None:
            for p in self._slab_planes:
                mapper.AddClippingPlane(p)

    # -- camera ----------------------------------------------------------------------------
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
