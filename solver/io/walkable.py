"""The walkable region of a scene: its walkable area when it has one (a
solver.post.walls.WalkableArea among the obstacles: ``[scene] walkable`` or the
source's own geometry), otherwise the bounding box of every present position
(and obstacle) grown by a margin; minus the other obstacles.

The JuPedSim export writes it as the file's geometry and the crowd measures
use it as PedPy's walkable area, so both see the same region.  Shapely (the
``interop`` extra) is needed only when there are obstacles to cut out.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..post.obstacles import Circle, as_obstacles
from ..post.walls import WalkableArea, from_geojson, from_wkt, looks_like_wkt, walkable_of
from ..validate import escape
from .pedpy_data import INTEROP_HINT

#: largest GeoJSON file read as a walkable area (bytes)
MAX_GEOJSON_BYTES = 64 * 1024 * 1024
#: metres added around the positions' bounding box
MARGIN = 1.0
#: segments per quarter circle when a Circle obstacle becomes a polygon
QUAD_SEGMENTS = 8


def bounding_box(motions, obstacles=(), margin=MARGIN):
    """(xmin, ymin, xmax, ymax): every present position of ``motions`` and the
    obstacles' bounds, grown by ``margin``."""
    pts = np.concatenate([m.xy[~np.isnan(m.xy[:, 0])] for m in motions])     # the runs' samples
    if not len(pts):
        raise StvizError(f"{motions[0].source or 'motion'}: nobody is present in any frame")
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    for ob in as_obstacles(obstacles):
        x0, y0, x1, y1 = ob.bounds()
        lo, hi = np.minimum(lo, (x0, y0)), np.maximum(hi, (x1, y1))
    return float(lo[0] - margin), float(lo[1] - margin), float(hi[0] + margin), float(hi[1] + margin)


def obstacle_polygons(obstacles):
    """shapely polygons of the obstacles (a Circle as a regular polygon; a
    walkable area is not one of them)."""
    import shapely
    out = []
    for ob in as_obstacles(obstacles):
        if isinstance(ob, WalkableArea):
            continue
        if isinstance(ob, Circle):
            out.append(shapely.Point(ob.center.real, ob.center.imag).buffer(
                ob.radius, quad_segs=QUAD_SEGMENTS))
        else:
            out.append(shapely.Polygon(ob.points))
    return out


def walkable_polygon(motions, obstacles=(), margin=MARGIN, name="motion"):
    """The default walkable region as a shapely Polygon (holes where obstacles are)."""
    try:
        import shapely
    except ImportError:
        raise StvizError(f"{name}: the walkable region needs shapely ({INTEROP_HINT})") from None
    area = walkable_of(as_obstacles(obstacles))
    if area is not None:
        box = area.geometry
    else:
        x0, y0, x1, y1 = bounding_box(motions, obstacles, margin)
        box = shapely.box(x0, y0, x1, y1)
    obs = obstacle_polygons(obstacles)
    return box.difference(shapely.union_all(obs)) if obs else box


def walkable_wkt(motions, obstacles=(), margin=MARGIN, name="motion") -> str:
    """WKT of :func:`walkable_polygon` (written without shapely when there are no obstacles)."""
    if as_obstacles(obstacles):
        obs = as_obstacles(obstacles)
        if len(obs) == 1 and isinstance(obs[0], WalkableArea):
            return obs[0].wkt                                   # as read: written back equal
        return walkable_polygon(motions, obstacles, margin, name).wkt
    x0, y0, x1, y1 = bounding_box(motions, (), margin)
    ring = ", ".join(f"{x!r} {y!r}" for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)))
    return f"POLYGON (({ring}))"


def read_walkable(value, base: Path | None = None, where: str = "[scene] walkable") -> WalkableArea:
    """``[scene] walkable``: WKT text, or the path of a GeoJSON file (relative to
    `base`, the scene's folder) -> WalkableArea (radius unbound)."""
    from .files import check_readable
    if not isinstance(value, str) or not value.strip():
        raise StvizError(f"{where}: must be WKT text or a GeoJSON file name, got {escape(repr(value))[:80]}")
    if looks_like_wkt(value):
        return WalkableArea(from_wkt(value, where), name="walkable area", source="scene WKT")
    path = Path(value)
    path = path if path.is_absolute() or base is None else base / path
    try:
        check_readable(path, "GeoJSON file")
    except StvizError as e:
        raise StvizError(f"{where}: {e} (give WKT such as 'POLYGON ((0 0, 10 0, 10 5, 0 5, 0 0))' "
                         f"or a GeoJSON file)") from None
    if path.stat().st_size > MAX_GEOJSON_BYTES:
        raise StvizError(f"{where}: {path}: larger than {MAX_GEOJSON_BYTES // 2**20} MB")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise StvizError(f"{where}: {path}: not GeoJSON ({escape(str(e))[:200]})") from None
    return WalkableArea(from_geojson(data, f"{where}: {path}"), name="walkable area",
                        source=str(path))
