"""Walkable areas: the region people may walk in, with walls, holes and several
pieces, as one obstacle of paper §6.1 ("pull the deepest penetrating point
toward the nearest point on the boundary of the obstacle"; §6.1 has no
numbered equation, the pass's rows are in solver.post.collisions).

The area is a shapely Polygon or MultiPolygon (any shape: non-convex, holes,
pieces).  Its *complement*, grown by the body radius r, is the obstacle: an
individual's centre must stay at least r inside the area.  With the signed
distance sd(p) to the area's boundary (> 0 inside, < 0 outside):

    depth(p) = r - sd(p)                           (> 0: too close to a wall, or outside)
    nearest_boundary(p) = (w + r n, n)             w the nearest wall point, n the unit
                                                   normal into the area at w

so for a point too close to a wall q = p + depth(p) n, as for the convex
obstacles (solver.post.obstacles).  Every query is vectorized over points:
the walls' edges sit in a shapely STRtree, nearest edges come from
``STRtree.query_nearest``, inside from ``shapely.contains_xy``, and the nearest
points and segment distances are then closed-form numpy (no Python loop per
individual or per frame).

``deepest_on_segments`` is exact for a segment that stays inside the area (its
distance to the walls, from the nearest edge, analytic); a segment that leaves
the area (crosses a wall, or lies in a hole) has depth >= r at its crossing and
its deepest point is taken among 17 samples and the crossing, so every such
segment is a contact and the rows pull its worst point back inside.

The radius may be left None ("the body radius of whoever asks"): the
postprocess binds it to threshold / 2 (:func:`bind`).

>>> import shapely
>>> room = WalkableArea(shapely.box(0, 0, 10, 4).difference(shapely.box(4, 1, 6, 3)), radius=0.25)
>>> [round(float(d), 3) for d in room.depth(np.array([5 + 0.5j, 5 + 2j, 1 + 2j]))]
[-0.25, 1.25, -0.75]
"""
from __future__ import annotations

import numpy as np

from ..errors import StvizError
from ..validate import MAX_COORD, escape
from .obstacles import INSIDE_TOL, Obstacle

#: samples along a segment that leaves the area, for its deepest point
SEGMENT_SAMPLES = 17
#: most vertices of a walkable area
MAX_VERTICES = 2_000_000


def _shapely():
    try:
        import shapely
    except ImportError:           # pragma: no cover - shapely comes with pedpy
        raise StvizError("walkable areas need shapely (pip install 'stviz[interop]')") from None
    return shapely


def _xy(p):
    p = np.atleast_1d(np.asarray(p, dtype=complex))
    return p, p.real, p.imag


class WalkableArea(Obstacle):
    """The walkable area as an obstacle (see the module docstring).

    geometry : shapely Polygon or MultiPolygon (validated by :func:`check_geometry`);
    radius   : body radius in metres, or None until :func:`bind` sets it;
    name     : how messages name it; source : where it came from (for the review).
    """
    #: its forbidden region reaches to infinity: no bounding-box filter applies
    unbounded = True

    def __init__(self, geometry, radius=None, name: str = "walkable area", source: str = ""):
        shapely = _shapely()
        self.name = str(name)
        self.source = str(source)
        self.geometry = check_geometry(geometry, self.name)
        if radius is not None:
            radius = float(radius)
            if not (np.isfinite(radius) and radius >= 0):
                raise StvizError(f"{self.name}: body radius must be >= 0 metres, got {radius!r}")
        self.radius = radius
        g = shapely.orient_polygons(self.geometry, exterior_cw=False)   # area on the left of every edge
        a, b = [], []
        for ring in shapely.get_rings(shapely.get_parts(g)):
            c = shapely.get_coordinates(ring)
            z = c[:, 0] + 1j * c[:, 1]
            a.append(z[:-1])
            b.append(z[1:])
        a, b = np.concatenate(a), np.concatenate(b)
        keep = np.abs(b - a) > 0
        self._a, self._e = a[keep], (b - a)[keep]
        self._inward = 1j * self._e / np.abs(self._e)
        edges = shapely.linestrings(np.stack([np.stack([self._a.real, self._a.imag], 1),
                                              np.stack([(self._a + self._e).real,
                                                        (self._a + self._e).imag], 1)], axis=1))
        self._tree = shapely.STRtree(edges)
        shapely.prepare(self.geometry)

    # -- construction -------------------------------------------------------------
    def with_radius(self, radius) -> "WalkableArea":
        """The same area with another body radius (the geometry and index shared)."""
        out = object.__new__(WalkableArea)
        out.__dict__.update(self.__dict__)
        r = float(radius)
        if not (np.isfinite(r) and r >= 0):
            raise StvizError(f"{self.name}: body radius must be >= 0 metres, got {radius!r}")
        out.radius = r
        return out

    @property
    def wkt(self) -> str:
        return self.geometry.wkt

    @property
    def r(self) -> float:
        return 0.0 if self.radius is None else self.radius

    # -- queries (vectorized) --------------------------------------------------------
    def contains_xy(self, x, y) -> np.ndarray:
        """(n,) bool: the points are inside the area (walls excluded), whatever the radius."""
        return _shapely().contains_xy(self.geometry, np.asarray(x, float), np.asarray(y, float))

    def _nearest(self, p, within=None):
        """(w, k, dist): nearest wall points, their edges and distances, (n,).
        within : only points closer than this to a wall are searched (the
        others get k = -1, w = NaN, dist = inf): an indexed search stays short."""
        shapely = _shapely()
        n = len(p)
        pts = shapely.points(np.stack([p.real, p.imag], axis=1)) if n else np.zeros(0, object)
        kw = {} if within is None else {"max_distance": max(float(within), 1e-9)}
        idx = self._tree.query_nearest(pts, all_matches=False, **kw) if n else np.zeros((2, 0), int)
        k = np.full(n, -1, np.int64)
        k[idx[0]] = idx[1]
        kk = np.maximum(k, 0)
        a, e = self._a[kk], self._e[kk]
        t = np.clip((np.conj(e) * (p - a)).real / np.abs(e) ** 2, 0.0, 1.0)
        w = np.where(k >= 0, a + t * e, np.nan)
        return w, k, np.where(k >= 0, np.abs(p - w), np.inf)

    def signed_distance(self, p, within=None) -> np.ndarray:
        """(n,) distance to the nearest wall, > 0 inside the area, < 0 outside.
        within : points inside and farther than this from every wall give +inf
        (an outside point always gets its exact distance)."""
        p, x, y = _xy(p)
        inside = self.contains_xy(x, y)
        _, _, d = self._nearest(p, within)
        lost = ~inside & ~np.isfinite(d)
        if lost.any():
            _, _, d[lost] = self._nearest(p[lost])
        return np.where(inside, d, -d)

    def depth(self, p, near=None) -> np.ndarray:
        """(n,) r - signed distance; near : depths below -near may be given as -inf
        (the indexed search then stops at r + near from the point)."""
        return self.r - self.signed_distance(p, None if near is None else self.r + float(near))

    def nearest_boundary(self, p):
        """(q, n): q = w + r n, w the nearest wall point, n the unit normal into
        the area there (from w towards p inside, from p towards w outside; the
        edge's own inward normal for a point on the wall)."""
        p, x, y = _xy(p)
        w, k, d = self._nearest(p)
        inside = self.contains_xy(x, y)
        off = p - w
        tiny = d <= 1e-12 * max(1.0, float(np.abs(w).max(initial=0.0)))
        n = np.where(tiny, self._inward[k], np.where(inside, 1, -1) * off / np.where(tiny, 1.0, d))
        return w + self.r * n, n

    def deepest_on_segments(self, p0, p1, near=None):
        """(s, depth) of the deepest point of each segment p0 + s (p1 - p0).

        near : only depths above -near matter (the caller's guard band); a
        segment inside the area farther than r + near from every wall reports
        depth -inf instead of its exact value."""
        shapely = _shapely()
        p0, x0, y0 = _xy(p0)
        p1 = np.atleast_1d(np.asarray(p1, dtype=complex))
        n = len(p0)
        s_out = np.zeros(n)
        depth = np.full(n, -np.inf)
        if not n:
            return s_out, depth
        coords = np.stack([np.stack([p0.real, p0.imag], 1), np.stack([p1.real, p1.imag], 1)], axis=1)
        segs = shapely.linestrings(coords)
        kw = {} if near is None else {"max_distance": max(self.r + float(near), 1e-9)}
        idx = self._tree.query_nearest(segs, all_matches=False, **kw)
        inside0 = self.contains_xy(x0, y0)
        near_ = np.zeros(n, bool)
        near_[idx[0]] = True
        far = ~near_
        # far from every wall and inside: wholly inside, depth below -near (left -inf)
        j, k = idx[0], idx[1]
        s, dist = _segment_segment(p0[j], p1[j], self._a[k], self._a[k] + self._e[k])
        clean = inside0[j] & (dist > 0)          # inside and touching no wall: exact
        s_out[j[clean]], depth[j[clean]] = s[clean], self.r - dist[clean]
        left = np.concatenate([j[~clean], np.nonzero(far & ~inside0)[0]])
        if len(left):
            # leaves the area: sample it (plus the crossing, where depth = r exactly)
            grid = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)
            sj = np.zeros(len(left))
            sj[:int((~clean).sum())] = s[~clean]
            cand = np.concatenate([np.broadcast_to(grid, (len(left), len(grid))), sj[:, None]], axis=1)
            pts = p0[left, None] + cand * (p1[left] - p0[left])[:, None]
            dep = self.depth(pts.ravel()).reshape(pts.shape)
            best = dep.argmax(axis=1)
            s_out[left] = cand[np.arange(len(left)), best]
            depth[left] = dep[np.arange(len(left)), best]
        return s_out, depth

    def bounds(self):
        return tuple(float(v) for v in self.geometry.bounds)

    def to_dict(self) -> dict:
        return {"type": "walkable", "name": self.name, "wkt": self.wkt}

    def __repr__(self):
        return (f"WalkableArea({self.geometry.geom_type}, {len(self._a)} wall edges, "
                f"radius={self.radius}, name={self.name!r})")


def _segment_segment(a0, a1, b0, b1):
    """(s, distance): the closest points of segments a0-a1 and b0-b1 (complex,
    vectorized): s in [0, 1] on the first, distance 0 where they cross."""
    da, db = a1 - a0, b1 - b0
    # crossing: a0 + s da = b0 + t db
    den = (np.conj(da) * db).imag
    r = b0 - a0
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = (np.conj(r) * db).imag / den
        tx = (np.conj(r) * da).imag / den
    cross = (den != 0) & (sx >= 0) & (sx <= 1) & (tx >= 0) & (tx <= 1)

    def foot(p, q0, dq):                    # parameter of p's foot on q0 + t dq, clipped
        dd = np.abs(dq) ** 2
        return np.clip(np.where(dd > 0, (np.conj(dq) * (p - q0)).real / np.where(dd > 0, dd, 1.0),
                                0.0), 0.0, 1.0)

    # the four endpoint-to-segment candidates
    t0, t1 = foot(a0, b0, db), foot(a1, b0, db)
    s0, s1 = foot(b0, a0, da), foot(b1, a0, da)
    cand_s = np.stack([np.zeros_like(t0), np.ones_like(t0), s0, s1], axis=1)
    cand_d = np.stack([np.abs(a0 - (b0 + t0 * db)), np.abs(a1 - (b0 + t1 * db)),
                       np.abs(a0 + s0 * da - b0), np.abs(a0 + s1 * da - b1)], axis=1)
    m = cand_d.argmin(axis=1)
    rows = np.arange(len(m))
    s, d = cand_s[rows, m], cand_d[rows, m]
    s = np.where(cross, np.nan_to_num(sx), s)
    d = np.where(cross, 0.0, d)
    return s, d


# -- validation and reading ---------------------------------------------------------
def check_geometry(geometry, where: str = "walkable area"):
    """A shapely geometry as a walkable area: a valid, non-empty Polygon or
    MultiPolygon with finite coordinates within +-MAX_COORD (a GeometryCollection
    of polygons is merged); StvizError naming `where` and the cause otherwise."""
    shapely = _shapely()
    if not isinstance(geometry, shapely.Geometry):
        raise StvizError(f"{where}: not a geometry ({type(geometry).__name__})")
    if geometry.geom_type == "GeometryCollection":
        parts = shapely.get_parts(geometry)
        if any(p.geom_type not in ("Polygon", "MultiPolygon") for p in parts):
            kinds = sorted({p.geom_type for p in parts})
            raise StvizError(f"{where}: must be polygons, got a collection of {', '.join(kinds)}")
        bad = [k for k, p in enumerate(parts) if not p.is_valid]
        if bad:
            raise StvizError(f"{where}: part {bad[0]} is not a valid polygon: "
                             f"{shapely.is_valid_reason(parts[bad[0]])}")
        geometry = shapely.union_all(parts) if len(parts) else shapely.Polygon()
    if geometry.is_empty:
        raise StvizError(f"{where}: the walkable area is empty")
    if geometry.geom_type not in ("Polygon", "MultiPolygon"):
        raise StvizError(f"{where}: a walkable area must be a Polygon or MultiPolygon, got "
                         f"{geometry.geom_type}")
    c = shapely.get_coordinates(geometry)
    if not np.isfinite(c).all():
        raise StvizError(f"{where}: coordinates must be finite")
    if (np.abs(c) > MAX_COORD).any():
        raise StvizError(f"{where}: coordinates must lie within +-{MAX_COORD:g} m")
    if len(c) > MAX_VERTICES:
        raise StvizError(f"{where}: {len(c)} vertices, more than {MAX_VERTICES}")
    if not geometry.is_valid:
        raise StvizError(f"{where}: not a valid polygon ({shapely.is_valid_reason(geometry)}); "
                         f"an outline must not cross itself and holes must lie inside it")
    if not geometry.area > 0:
        raise StvizError(f"{where}: the walkable area has zero area")
    return geometry


def from_wkt(text: str, where: str = "walkable area") -> "object":
    """A WKT text -> validated shapely geometry (StvizError naming `where`)."""
    import warnings
    shapely = _shapely()
    try:
        with warnings.catch_warnings():            # 'nan' coordinates: refused below, by name
            warnings.simplefilter("ignore", RuntimeWarning)
            g = shapely.from_wkt(text)
    except (shapely.errors.GEOSException, ValueError, TypeError) as e:
        raise StvizError(f"{where}: not readable as WKT ({escape(str(e))[:200]})") from None
    if g is None:
        raise StvizError(f"{where}: not readable as WKT")
    return check_geometry(g, where)


def from_geojson(data, where: str = "walkable area"):
    """A parsed GeoJSON object (geometry, Feature or FeatureCollection of polygons) ->
    validated shapely geometry; the features' polygons are merged."""
    shapely = _shapely()
    from shapely.geometry import shape
    if not isinstance(data, dict):
        raise StvizError(f"{where}: GeoJSON must be an object, got {type(data).__name__}")
    kind = data.get("type")
    if kind == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list) or not feats:
            raise StvizError(f"{where}: a FeatureCollection needs a non-empty 'features' list")
        geoms = [from_geojson(f, f"{where}: features[{k}]") for k, f in enumerate(feats)]
        return check_geometry(shapely.union_all(geoms), where)
    if kind == "Feature":
        if not isinstance(data.get("geometry"), dict):
            raise StvizError(f"{where}: a Feature needs a 'geometry' object")
        return from_geojson(data["geometry"], where)
    if kind not in ("Polygon", "MultiPolygon", "GeometryCollection"):
        raise StvizError(f"{where}: GeoJSON type must be Polygon, MultiPolygon, Feature or "
                         f"FeatureCollection, got {escape(str(kind))[:60]!r}")
    try:
        g = shape(data)
    except Exception as e:          # shapely raises many kinds on malformed coordinates
        raise StvizError(f"{where}: malformed GeoJSON {kind} ({escape(str(e))[:200]})") from None
    return check_geometry(g, where)


def looks_like_wkt(text: str) -> bool:
    head = text.lstrip()[:20].upper()
    return head.startswith(("POLYGON", "MULTIPOLYGON", "GEOMETRYCOLLECTION"))


def source_walkable(motion, where: str = "source"):
    """The walkable area a source file carries (JuPedSim's geometry, a PedPy
    WalkableArea, a Vadere topography: ``meta['walkable_wkt']`` or
    ``meta['jupedsim']['geometry_wkt']``), or None."""
    meta = getattr(motion, "meta", None) or {}
    wkt = meta.get("walkable_wkt") or (meta.get("jupedsim") or {}).get("geometry_wkt")
    if not wkt:
        return None
    return WalkableArea(from_wkt(wkt, f"{where}: its walkable area"), name="walkable area",
                        source=f"{where} geometry")


def bind(obstacles, threshold: float) -> list:
    """The obstacles with every WalkableArea whose radius is None bound to the
    body radius threshold / 2 (the others as they are)."""
    out = []
    for ob in obstacles:
        if isinstance(ob, WalkableArea) and ob.radius is None:
            ob = ob.with_radius(float(threshold) / 2)
        out.append(ob)
    return out


def walkable_of(obstacles):
    """The WalkableArea among `obstacles`, or None."""
    for ob in obstacles or ():
        if isinstance(ob, WalkableArea):
            return ob
    return None


def outside_walkable(area: WalkableArea, z, tol: float = INSIDE_TOL) -> np.ndarray:
    """(n,) bool: points closer than the body radius to a wall, or outside."""
    return area.depth(z) > tol


def held_outside(area: WalkableArea, z: complex, clearance: float = 0.0) -> str:
    """Why a held point breaks the walkable area (the end of an error message)."""
    sd = float(area.signed_distance(np.array([z]))[0])
    need = area.r + clearance
    where = f"({z.real:.4g}, {z.imag:.4g})"
    if sd <= 0:
        return (f"lies outside the {area.name} at {where}, {-sd:.3g} m from it; move it inside "
                f"(or give --clamp to move pinned and dragged points inside)")
    return (f"lies {sd:.3g} m from a wall of the {area.name} at {where}, closer than the body "
            f"radius {need:g} m (threshold / 2{' + clearance' if clearance else ''}); move it or "
            f"lower the threshold")


def check_passable(g, z, held_mask, area: WalkableArea, clearance: float = 0.0) -> None:
    """StvizError naming the individual and frames when two consecutive held
    vertices of one trajectory (its ends, pins, drags) lie in different pieces of
    the walkable area shrunk by the body radius: no path between them keeps
    the radius from every wall (a corridor or door narrower than two body
    radii, or separate rooms), so the passes could only break the rule."""
    shapely = _shapely()
    r = area.r + clearance
    hv = np.nonzero(held_mask)[0]
    if r <= 0 or len(hv) < 2:
        return
    # a hair less than r: a held point exactly at the radius stays in its piece
    shrunk = area.geometry.buffer(-r * (1 - 1e-6), quad_segs=8)
    pieces = shapely.get_parts(shrunk)
    if len(pieces) == 1:
        return
    if not len(pieces):
        raise StvizError(f"the {area.name} has no place {r:g} m (the body radius) from every wall: "
                         f"every passage is narrower than {2 * r:g} m; lower the threshold")
    tree = shapely.STRtree(pieces)
    zz = z[hv]
    piece = tree.query_nearest(shapely.points(np.stack([zz.real, zz.imag], 1)), all_matches=False)
    of = np.empty(len(hv), np.int64)
    of[piece[0]] = piece[1]
    order = np.lexsort((g.vsample[hv], g.vagent[hv]))
    hv, of = hv[order], of[order]
    same = g.vagent[hv[1:]] == g.vagent[hv[:-1]]
    bad = np.nonzero(same & (of[1:] != of[:-1]))[0]
    if len(bad):
        k = int(bad[0])
        a, b = int(hv[k]), int(hv[k + 1])
        f0 = g.sample_frames[g.vsample[a]] + g.motion.frame0
        f1 = g.sample_frames[g.vsample[b]] + g.motion.frame0
        n = len({int(g.vagent[hv[j]]) for j in bad})
        raise StvizError(
            f"infeasible: individual {g.ids[g.vagent[a]]} must go from ({z[a].real:.4g}, "
            f"{z[a].imag:.4g}) at frame {f0} to ({z[b].real:.4g}, {z[b].imag:.4g}) at frame {f1}, "
            f"but the {area.name} has no passage between them at least {2 * r:g} m wide (two body "
            f"radii, threshold{' + 2 clearance' if clearance else ''}): a corridor or door there is "
            f"narrower than one body"
            + (f" ({n} individuals in all)" if n > 1 else "")
            + "; widen it in the walkable area or lower the threshold")


def check_source_inside(area: WalkableArea, motion, where: str = "scene") -> None:
    """StvizError when the source puts someone's first or last position outside
    the walkable area (radius 0): an area that does not fit the source (other
    coordinates, other units, another floor).  Names the individual and frame."""
    n, f = motion.run_index()
    ok = ~np.isnan(motion.xy[:, 0])
    n, f, xy = n[ok], f[ok], motion.xy[ok]
    if not len(n):
        return
    order = np.lexsort((f, n))
    n, f, xy = n[order], f[order], xy[order]
    first = np.r_[True, n[1:] != n[:-1]]
    last = np.r_[n[1:] != n[:-1], True]
    pick = np.nonzero(first | last)[0]
    out = pick[~area.contains_xy(xy[pick, 0], xy[pick, 1])]
    if len(out):
        k = int(out[0])
        who = {int(n[j]) for j in out}
        raise StvizError(
            f"{where}: the {area.name} does not contain individual {motion.ids[n[k]]}'s "
            f"{'first' if first[k] else 'last'} position ({xy[k, 0]:.4g}, {xy[k, 1]:.4g}) at frame "
            f"{motion.frame0 + f[k]} in the source ({len(who)} individual{'s' if len(who) != 1 else ''} "
            f"start or end outside it): is it in other coordinates or units than the source?")


def nearest_inside(area: WalkableArea, z, radius: float, margin: float = 1e-3) -> np.ndarray:
    """(n,) complex: each point moved to the nearest point at least `radius` (+
    `margin`) inside the area, or left where it is when it already is."""
    a = area.with_radius(radius + margin)
    z = np.atleast_1d(np.asarray(z, complex))
    bad = a.depth(z) > 0
    out = z.copy()
    if bad.any():
        q, _ = a.nearest_boundary(z[bad])
        out[bad] = q
    return out
