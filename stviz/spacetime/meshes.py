"""The space-time scene's meshes and actors: the graph's vertices and edges, the
trajectories as tubes or lines, the time planes, the highlighted plane, the
plan view's discs and the obstacles; `update` writes new positions in place."""
from __future__ import annotations

import numpy as np
import pyvista as pv
from vtkmodules.vtkFiltersCore import vtkGlyph3D, vtkTubeFilter
from vtkmodules.vtkRenderingCore import vtkPolyDataMapper

from solver.errors import StvizError
from solver.post.obstacles import Circle
from solver.post.walls import walkable_of

from stviz.choices import COLOUR_BY
from .options import MAX_PLANES, TUBES_UP_TO, BACKGROUND, ORIGINAL_RGB, EDITED_RGB, EDGE_RGB, MOTION_EDGE_RGB, PLANE_RGB, HIGHLIGHT_RGB, OBSTACLE_RGB, WALL_RGB, MARKER_RGB, MIN_PERSON_PX, MARKER_SIZE, PALETTE, _lines, _polylines


class Meshes:
    """Building the meshes and actors, and moving them (part of SpaceTimeBuilder)."""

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

    def _build_walls(self, area, z0, h):
        """A walkable area: its walls (every ring: outline, holes, pieces) as
        translucent ribbons along time ('walls') and as outlines that follow the
        highlighted time ('wall_outline': the plan view's and the shots' walls)."""
        rings = wall_rings(area)
        if not rings:
            return
        pts = np.concatenate(rings)
        sizes = np.array([len(r) for r in rings])
        starts = np.r_[0, np.cumsum(sizes)[:-1]]
        lines = np.concatenate([np.r_[n + 1, s + np.arange(n), s] for s, n in zip(starts, sizes)])
        outline = pv.PolyData(np.column_stack([pts, np.full(len(pts), z0)]), lines=lines)
        walls = outline.extrude((0, 0, h), capping=False).triangulate()
        self.meshes["walls"] = walls
        self._raw_actor("walls", walls, color=WALL_RGB, opacity=0.22)
        foot = pv.PolyData(np.column_stack([pts, np.zeros(len(pts))]), lines=lines)
        self.meshes["wall_outline"] = foot
        a = self._raw_actor("wall_outline", foot, color=WALL_RGB, lighting=False)
        a.prop.line_width = 2.5

    def _build_obstacles(self):
        if not self.obstacles:
            return
        z0, z1 = self.bounds[4], self.bounds[5]
        h = max(z1 - z0, self.spacing)
        area = walkable_of(self.obstacles)
        if area is not None:
            self._build_walls(area, z0, h)
        solid = [ob for ob in self.obstacles if ob is not area]
        if not solid:
            return
        parts = []
        for ob in solid:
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
        for ob in solid:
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


def wall_rings(area) -> list:
    """(k, 2) arrays: the rings of a walkable area (each piece's outline and holes),
    without the closing repeat."""
    import shapely
    out = []
    for ring in shapely.get_rings(shapely.get_parts(area.geometry)):
        c = shapely.get_coordinates(ring)
        if len(c) >= 4:
            out.append(np.asarray(c[:-1], float))
    return out
