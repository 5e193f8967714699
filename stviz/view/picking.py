"""Picking in the editor window: the vertex under the mouse (VTK point picker),
the mouse ray and where it meets a time plane, box selection."""
from __future__ import annotations

import numpy as np
from vtkmodules.vtkRenderingCore import vtkAreaPicker
from vtkmodules.util.numpy_support import vtk_to_numpy

GRAZING = 0.02             # rays closer than ~1 degree to a time plane do not drag in it


class Picking:
    """Vertices under the mouse and the mouse ray (part of EditorView)."""

    def pick(self, x, y) -> int | None:
        """The vertex under display position (x, y) (VTK point picker), or None."""
        if self.picker.Pick(x, y, 0, self.renderer) and \
                self.picker.GetActor() is self.builder.actors["vertices"]:
            v = self.picker.GetPointId()
            return int(v) if v >= 0 else None
        return None

    def ray(self, x, y):
        """World points (near, far) of the mouse ray through display position (x, y)."""
        out = []
        for depth in (0.0, 1.0):
            self.renderer.SetDisplayPoint(float(x), float(y), depth)
            self.renderer.DisplayToWorld()
            X, Y, Z, W = self.renderer.GetWorldPoint()
            out.append(np.array([X, Y, Z]) / W)
        return out

    def ray_plane(self, x, y, z) -> complex | None:
        """x + iy where the mouse ray through (x, y) meets the plane at height z
        (None when the ray runs along the plane)."""
        near, far = self.ray(x, y)
        d = far - near
        if abs(d[2]) <= GRAZING * np.linalg.norm(d):
            return None
        s = (z - near[2]) / d[2]
        p = near + s * d
        return complex(p[0], p[1])

    def box_select(self, x0, y0, x1, y1) -> set[int]:
        """Vertices inside the display rectangle (VTK area picker's frustum)."""
        x0, x1 = sorted((x0, x1))
        y0, y1 = sorted((y0, y1))
        if x1 - x0 < 2 or y1 - y0 < 2:
            return set()
        ap = vtkAreaPicker()
        ap.AreaPick(x0, y0, x1, y1, self.renderer)
        planes = ap.GetFrustum()
        n = vtk_to_numpy(planes.GetNormals())
        o = vtk_to_numpy(planes.GetPoints().GetData())
        p = np.asarray(self.builder.meshes["vertices"].points)
        inside = (np.einsum("kj,vj->vk", n, p) - np.sum(n * o, axis=1)).max(axis=1) <= 0
        return set(np.nonzero(inside)[0].tolist())

    def _hover_at(self, x, y):
        v = self.pick(x, y)
        if v == self._hover:
            return
        self._hover = v
        self.builder.set_hover(v)
        self._show_info()
        self._render()
