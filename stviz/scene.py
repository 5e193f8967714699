"""The 3D space-time scene of a group motion graph (drawing only, no numerics).

The ground plane is x, y in metres; the vertical axis is time: a vertex of
plane (sample) s sits at z = times[s] * time_scale.  One :class:`SceneBuilder`
adds every actor to a given PyVista plotter and serves the interactive editor
(stviz/view.py), off-screen shots (stviz/shot.py) and scripted reviews alike:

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

:meth:`SceneBuilder.update` moves the graph to new (V,) positions by writing
the existing meshes' points in place (one shared point array for vertices,
formation edges, motion edges and the edited tubes' centre lines), so a live
drag never rebuilds a mesh.  :meth:`SceneBuilder.set_interactive` switches the
two heavy representations (sphere impostors, tube geometry) to points and
lines while a drag is in progress: the software rasteriser of a machine
without a GPU draws those several times faster.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvista as pv
from vtkmodules.vtkCommonDataModel import vtkPlane
from vtkmodules.vtkFiltersCore import vtkGlyph3D, vtkTubeFilter
from vtkmodules.vtkRenderingCore import vtkPolyDataMapper

from solver.errors import StvizError
from solver.obstacles import Circle, as_obstacles

SHOW = ("original", "edited", "both")
COLOUR_BY = ("individual", "group")
PRESETS = ("iso", "top", "side", "slice")
MAX_PLANES = 24          # plane outlines drawn at most (every k-th plane of a long clip)

BACKGROUND = (0.09, 0.09, 0.12)
ORIGINAL_RGB = (0.25, 0.50, 1.00)     # the paper's blue
EDITED_RGB = (1.00, 1.00, 1.00)       # ... and white
EDGE_RGB = (0.55, 0.58, 0.62)
MOTION_EDGE_RGB = (0.40, 0.42, 0.46)
PLANE_RGB = (0.28, 0.28, 0.36)
HIGHLIGHT_RGB = (1.00, 0.85, 0.35)
OBSTACLE_RGB = (0.95, 0.45, 0.20)
MARKER_RGB = {"pinned": (1.0, 0.15, 0.15), "dragged": (1.0, 0.95, 0.10),
              "selected": (0.10, 0.95, 0.95), "picked": (1.0, 0.25, 1.0)}
MARKER_SIZE = {"pinned": 2.2, "dragged": 2.6, "selected": 1.9, "picked": 3.0}   # x vertex size

#: Individual colours (cycled): distinct on a dark background, none blue or white.
PALETTE = np.array([
    (230, 159, 0), (86, 180, 233), (0, 158, 115), (240, 228, 66), (213, 94, 0),
    (204, 121, 167), (141, 211, 199), (190, 186, 218), (251, 128, 114), (179, 222, 105),
    (252, 205, 229), (188, 128, 189), (255, 237, 111), (128, 177, 211), (253, 180, 98),
], dtype=np.uint8)


@dataclass
class SceneOptions:
    """What the scene shows.

    time_scale : scene units per second along z; None: the stack is as tall as
        the ground extent is wide.
    show : 'original', 'edited' or 'both' trajectory tubes.
    edges : draw formation and motion edges.
    planes : draw the time plane outlines.
    colour : colour vertices by 'individual' or by 'group' (connected piece).
    vertex_size : vertex sphere diameter in pixels.
    time : highlighted time in seconds (snapped to the nearest plane); None:
        the middle plane.
    axes : draw the labelled bounds (x, y in metres, time in seconds).
    legend : draw the trajectory legend.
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


def _lines(segments: np.ndarray) -> np.ndarray:
    """(E, 2) vertex pairs -> VTK line connectivity."""
    segments = np.asarray(segments, np.int64).reshape(-1, 2)
    return np.column_stack([np.full(len(segments), 2), segments]).ravel()


def _polylines(graph) -> np.ndarray:
    """One polyline per individual through its vertices in time order (VTK connectivity)."""
    order = np.lexsort((graph.vsample, graph.vagent))          # by agent, then sample
    counts = np.bincount(graph.vagent, minlength=graph.N)
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    parts = [np.r_[c, order[s:s + c]] for s, c in zip(starts, counts) if c >= 2]
    return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, np.int64)


class SceneBuilder:
    """Build the space-time scene of `graph` into `plotter`.

    graph     : solver.graph.MotionGraph.
    positions : (V,) complex positions of the graph as drawn (vertices, edges,
                edited tubes); default the original positions graph.pos.
    obstacles : solver.obstacles Obstacle objects (Circle, ConvexPolygon) or
                their dicts, validated by solver.obstacles.as_obstacles.
    options   : SceneOptions.
    original  : (V,) complex positions of the original (blue) tubes; default
                graph.pos (e.g. the source motion of an edited scene).

    Attributes: ``meshes`` and ``actors`` by name: 'vertices',
    'formation_edges' (and 'formation_edges_lod', the subset drawn during a
    drag), 'motion_edges', 'original', 'edited', 'planes', 'highlight',
    'glyphs', 'obstacles', 'obstacle_slice', the markers 'pinned', 'dragged',
    'selected', 'picked', and actors 'axes', 'legend', 'time_label'.  Each
    actor draws its mesh itself (no copy), so ``actors[n].GetMapper().GetInput()``
    is what is on screen.  ``z`` (V,) height of each vertex; ``sample`` the
    highlighted plane; ``positions`` (V,) complex as drawn; ``bounds``.
    """

    def __init__(self, plotter, graph, positions=None, obstacles=(), options=None, original=None):
        self.plotter = plotter
        self.graph = graph
        self.options = options or SceneOptions()
        self.obstacles = as_obstacles(obstacles)
        g = graph
        self.positions = np.array(g.pos if positions is None else positions, dtype=complex)
        if self.positions.shape != (g.V,):
            raise StvizError(f"positions must be shaped ({g.V},), got {self.positions.shape}")
        self.original = np.array(g.pos if original is None else original, dtype=complex)
        if self.original.shape != (g.V,):
            raise StvizError(f"original positions must be shaped ({g.V},), got {self.original.shape}")
        self.meshes: dict[str, pv.PolyData] = {}
        self.actors: dict = {}
        self._line_mappers: dict = {}
        self._tube_mappers: dict = {}
        self._interactive = False
        self._slab = None
        self._marker_vertices = {k: np.zeros(0, np.int64) for k in MARKER_RGB}
        self._extent()
        self._build()
        self.set_time(self.options.time)
        self._apply_visibility()

    # -- geometry of the stack ---------------------------------------------------
    def _extent(self):
        g, o = self.graph, self.options
        allz = np.r_[g.pos, self.positions, self.original]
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
        # a length for sizes: the typical distance between neighbours
        e = g.formation_edges
        u = float(np.median(np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]]))) if len(e) else width / 20
        diag = float(np.hypot(x1 - x0, y1 - y0)) or 1.0
        self.tube_radius = max(0.06 * u, 0.0012 * diag)
        self.glyph_radius = max(0.2 * min(u, 1.5), 0.003 * diag)    # about a person's size
        zt = self.sample_z[-1] if g.T > 1 else self.spacing
        self.bounds = (*self.ground, -0.5 * self.spacing if g.T == 1 else 0.0, float(zt))

    def xyz(self, positions) -> np.ndarray:
        """(V,) complex -> (V, 3) scene coordinates."""
        return np.column_stack([positions.real, positions.imag, self.z])

    # -- construction ----------------------------------------------------------------
    def _build(self):
        g, o, pl = self.graph, self.options, self.plotter
        pl.set_background(BACKGROUND)
        # the graph: one shared point array
        verts = pv.PolyData(self.xyz(self.positions))
        verts.point_data["rgb"] = self._vertex_colours()
        self.meshes["vertices"] = verts
        actor = self._raw_actor("vertices", verts, point_size=o.vertex_size, spheres=True)
        actor.SetPickable(True)
        self._colour_by_rgb(actor.GetMapper())
        fe = self._sharing(verts, lines=_lines(g.formation_edges))
        self.meshes["formation_edges"] = fe
        self._raw_actor("formation_edges", fe, color=EDGE_RGB, lighting=False)
        self._edge_sample = g.vsample[g.formation_edges[:, 0]] if len(g.formation_edges) \
            else np.zeros(0, np.int64)
        lod = self._sharing(verts, lines=np.zeros(0, np.int64))
        self.meshes["formation_edges_lod"] = lod
        self._raw_actor("formation_edges_lod", lod, color=EDGE_RGB, lighting=False)
        poly = _polylines(g)
        me = self._sharing(verts, lines=poly)
        self.meshes["motion_edges"] = me
        self._raw_actor("motion_edges", me, color=MOTION_EDGE_RGB, lighting=False)
        # trajectories: the edited ones on the shared points, the original on their own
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
                            point_size=o.vertex_size * MARKER_SIZE[kind], spheres=True)
        if o.axes:
            x0, x1, y0, y1, z0, z1 = self.bounds
            t0 = float(g.times[0])
            self.actors["axes"] = pl.show_bounds(
                bounds=self.bounds,
                axes_ranges=[x0, x1, y0, y1, t0 + z0 / self.time_scale, t0 + z1 / self.time_scale],
                xtitle="x (m)", ytitle="y (m)", ztitle="time (s)", n_xlabels=3, n_ylabels=3,
                n_zlabels=5, fmt="%.4g", location="outer", color=(0.75, 0.75, 0.8), font_size=10,
                render=False)
        if o.legend:
            self._add_legend()
        self.actors["time_label"] = pl.add_text("", position="upper_left", font_size=8,
                                                color=HIGHLIGHT_RGB, name="time_label", render=False)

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
    def _colour_by_rgb(mapper):
        mapper.SetScalarModeToUsePointFieldData()
        mapper.SelectColorArray("rgb")
        mapper.SetColorModeToDirectScalars()
        mapper.ScalarVisibilityOn()

    def _sharing(self, verts, lines):
        mesh = pv.PolyData()
        mesh.SetPoints(verts.GetPoints())
        mesh.lines = lines
        return mesh

    def _vertex_colours(self) -> np.ndarray:
        g = self.graph
        key = g.vagent if self.options.colour == "individual" else g.component
        return PALETTE[np.asarray(key) % len(PALETTE)]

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
        self.meshes["planes"] = planes
        self._raw_actor("planes", planes, color=PLANE_RGB, lighting=False)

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
        # their cross-section on the highlighted plane (what a time slice shows)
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
        # always both entries: it is the colour key (a one-entry vtkLegendBoxActor
        # also sizes its text past the box)
        self.actors["legend"] = self.plotter.add_legend(
            labels=[["original", ORIGINAL_RGB], ["edited", EDITED_RGB]], bcolor=(0.15, 0.15, 0.2),
            size=(0.13, 0.09), loc="upper right", face="rectangle", name="legend")

    def remove(self, keep=()) -> None:
        """Take every actor of this scene off the plotter (before building another
        scene on it, e.g. after a composition operation changed the graph), but
        those named in `keep` (e.g. 'legend', which is the same for every scene:
        build the next one with legend=False and hand it over)."""
        pl = self.plotter
        for name, actor in list(self.actors.items()):
            if name in keep:
                continue
            if name == "axes":
                pl.renderer.remove_bounds_axes()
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
        verts.GetPoints().Modified()
        for kind, idx in self._marker_vertices.items():
            if len(idx):
                self._write_xy(self.meshes[kind], idx)
        if len(self._glyph_vertices):
            self._write_xy(self.meshes["glyph_points"], self._glyph_vertices)

    def _write_xy(self, mesh, idx):
        q = mesh.points
        q[:, 0] = self.positions.real[idx]
        q[:, 1] = self.positions.imag[idx]
        mesh.GetPoints().Modified()

    def set_markers(self, pinned=(), dragged=(), selected=(), picked=None) -> None:
        """Mark vertices: pinned, dragged, selected and the picked one (iterables of
        vertex indices; picked: one vertex or None)."""
        sets = {"pinned": pinned, "dragged": dragged, "selected": selected,
                "picked": () if picked is None else (picked,)}
        for kind, vs in sets.items():
            idx = np.array(sorted(int(v) for v in vs), np.int64)
            if np.array_equal(idx, self._marker_vertices[kind]):
                continue
            self._marker_vertices[kind] = idx
            self.meshes[kind].copy_from(pv.PolyData(self.xyz(self.positions)[idx]))

    def set_time(self, time=None) -> int:
        """Highlight the plane nearest `time` seconds (None: the middle); return its sample."""
        g = self.graph
        s = g.T // 2 if time is None else int(np.argmin(np.abs(g.times - float(time))))
        return self.set_sample(s)

    def set_sample(self, sample: int) -> int:
        g = self.graph
        s = int(np.clip(sample, 0, g.T - 1))
        self.sample = s
        zt = self.sample_z[s]
        quad = self.meshes["highlight"]
        quad.points[:, 2] = zt
        quad.GetPoints().Modified()
        foot = self.meshes.get("obstacle_slice")
        if foot is not None:
            foot.points[:, 2] = zt + 0.002 * self.spacing     # above the highlight quad
            foot.GetPoints().Modified()
        idx = g.vid[s][g.vid[s] >= 0]
        self._glyph_vertices = idx
        at = pv.PolyData(self.xyz(self.positions)[idx])
        at.point_data["rgb"] = self.meshes["vertices"].point_data["rgb"][idx]
        self.meshes["glyph_points"].copy_from(at)
        self._glyph.SetInputData(self.meshes["glyph_points"])
        self._glyph.Modified()
        label = self.actors.get("time_label")
        if label is not None:
            label.SetText(label.UpperLeft, f"t = {g.times[s]:.2f} s   plane {s} of {g.T - 1}   "
                             f"{len(idx)} individuals")
        if self._slab is not None:
            self.set_slab(s)
        return s

    # -- what is visible -----------------------------------------------------------
    def set_option(self, **changes) -> None:
        """Change show / edges / planes and update visibility (no rebuild)."""
        for k, v in changes.items():
            if k not in ("show", "edges", "planes"):
                raise StvizError(f"set_option: {k} cannot be changed on a built scene")
            setattr(self.options, k, v)
        self.options.__post_init__()
        self._apply_visibility()

    def _apply_visibility(self):
        o = self.options
        vis = {
            "formation_edges": o.edges and not self._interactive,
            "formation_edges_lod": o.edges and self._interactive,
            "motion_edges": o.edges and o.show == "original",
            "original": o.show in ("original", "both"),
            "edited": o.show in ("edited", "both"),
            "planes": o.planes and not self._interactive,
        }
        for name, on in vis.items():
            self.actors[name].SetVisibility(bool(on))

    def set_interactive(self, on: bool, planes=()) -> None:
        """Cheap drawing during a drag: points instead of spheres, lines instead of
        tubes, no plane outlines, and formation edges only on every k-th plane (as
        the outlines), on `planes` (e.g. the dragged vertices' planes) and on the
        highlighted plane.  Software rasterisers pay per line fragment, and the
        long Delaunay edges of a sparse real crowd cost most of a frame."""
        on = bool(on)
        if on == self._interactive:
            return
        self._interactive = on
        if on:
            keep = np.zeros(self.graph.T, bool)
            keep[::self._plane_step] = True
            keep[[int(p) for p in planes]] = True
            keep[self.sample] = True
            e = self.graph.formation_edges
            self.meshes["formation_edges_lod"].lines = _lines(e[keep[self._edge_sample]])
        self.actors["vertices"].prop.render_points_as_spheres = not on
        self._apply_visibility()
        for name in ("original", "edited"):
            actor = self.actors[name]
            actor.mapper = self._line_mappers[name] if on else self._tube_mappers[name]
            actor.prop.line_width = 2 if on else 1
            self._reclip(actor.mapper)

    # -- one time slice ------------------------------------------------------------------
    def _mappers(self):
        for name, actor in self.actors.items():
            if hasattr(actor, "GetMapper") and actor.GetMapper() is not None and name != "axes":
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
        """Point the camera: 'iso', 'top', 'side' or 'slice' (top view of the
        highlighted plane alone)."""
        if preset not in PRESETS:
            raise StvizError(f"camera preset must be one of {', '.join(PRESETS)}, got {preset!r}")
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
            zt = self.sample_z[self.sample]
            c[2] = zt
            bounds[4] = bounds[5] = zt
            d, up, parallel = np.array([0.0, 0.0, 1.0]), (0, 1, 0), True
        cam.SetParallelProjection(parallel)
        cam.SetFocalPoint(*c)
        cam.SetPosition(*(c + d / np.linalg.norm(d)))
        cam.SetViewUp(*up)
        ren.ResetCamera(*bounds)
        if parallel:
            cam.SetParallelScale(cam.GetParallelScale() * 0.92)
        ren.ResetCameraClippingRange(*self.bounds)
        ren.camera_set = True          # pyvista: do not reset it on the first render
