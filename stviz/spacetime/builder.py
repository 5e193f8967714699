"""SpaceTimeBuilder: the space-time scene of a motion graph, as one object made of
its parts (meshes, axes, state, visibility, camera)."""
from __future__ import annotations

import numpy as np
import pyvista as pv

from solver.errors import StvizError
from solver.post.obstacles import as_obstacles

from .options import MARKER_RGB, DrawOptions

from .axes import Axes
from .camera import Camera
from .meshes import Meshes
from .state import State
from .visibility import Visibility


class SpaceTimeBuilder(Meshes, Axes, State, Visibility, Camera):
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
                graph.motion.clip when present).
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
        labels = g.motion.clip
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

    def remove(self) -> None:
        """Take every actor of this scene off the plotter (before building another
        scene on it, e.g. after a composition operation changed the graph)."""
        pl = self.plotter
        for name, actor in list(self.actors.items()):
            if name == "axes":
                # pyvista renders the window after taking the axes off: a whole
                # frame drawn for nothing (the next scene is drawn anyway)
                was = pl.suppress_rendering
                pl.suppress_rendering = True
                try:
                    pl.renderer.remove_bounds_axes()
                finally:
                    pl.suppress_rendering = was
            elif name == "flat_labels":
                pl.renderer.RemoveViewProp(actor)
            elif name == "legend":
                pl.renderer.remove_legend(render=False)
            else:
                pl.renderer.remove_actor(actor, reset_camera=False, render=False)
        self.actors.clear()
