"""What of the space-time scene is drawn: the display options, the light
representation during a drag (level of detail), one time slice."""
from __future__ import annotations

import dataclasses

import numpy as np
import pyvista as pv
from vtkmodules.vtkCommonDataModel import vtkPlane

from solver.errors import StvizError

from .options import TUBES_UP_TO, LOD_INDIVIDUALS, _lines, _polylines


class Visibility:
    """Options, level of detail and slicing (part of SpaceTimeBuilder)."""

    def set_option(self, **changes) -> None:
        """Change show / edges / planes / fade and update visibility (no rebuild)."""
        for k in changes:
            if k not in ("show", "edges", "planes", "fade"):
                raise StvizError(f"set_option: {k} cannot be changed on a built scene")
        dataclasses.replace(self.options, **changes)      # validates them all first: a refusal changes nothing
        for k, v in changes.items():
            setattr(self.options, k, v)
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
            "vertices": not plan, "obstacles": not plan, "walls": not plan,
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

    def set_interactive(self, on: bool, planes=(), individuals=()) -> None:
        """Cheap drawing during a drag: points instead of spheres, lines instead of
        tubes, no plane outlines, and formation edges only on every k-th plane (as
        the outlines), on `planes` (e.g. the dragged vertices' planes) and on the
        highlighted plane; a crowd keeps the trajectories of `individuals` (N-axis
        indices, e.g. the dragged ones).  Software rasterisers pay per line fragment, and the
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
                kept = set(range(0, g.N, k)) | {int(a) for a in individuals}
                idx = np.nonzero(np.isin(g.vagent, sorted(kept)) | keep[g.vsample])[0]
                where = np.full(g.V, -1, np.int64)
                where[idx] = np.arange(len(idx))
                pts = self.xyz(self.positions)[idx]
                lod = pv.PolyData(pts)
                lod.point_data["rgb"] = self.meshes["vertices"].point_data["rgb"][idx]
                lines = _polylines(g, kept)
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
