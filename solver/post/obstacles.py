"""Paper §6.1: static obstacles, convex polygons and circles.

Positions are complex numbers x + iy, as in the rest of the solver.  An
obstacle bounds where an individual's *centre point* may be; to keep a body
radius away from a wall, draw the obstacle inflated by that radius.

Every obstacle answers the same few questions, vectorized over points:

* ``depth(p)``: distance from p to the boundary where p is inside (> 0),
  minus the distance to the obstacle where p is outside (<= 0);
* ``contains(p)``: depth above a tiny tolerance;
* ``nearest_boundary(p)``: the nearest boundary point q and the outward unit
  normal there (for an inside point q = p + depth * normal);
* ``deepest_on_segments(p0, p1)``: the parameter s in [0, 1] where the
  segment p0 + s (p1 - p0) is deepest inside, found analytically (§6.1:
  "pull the deepest penetrating point toward the nearest point on the
  boundary").

A non-convex polygon is refused with a StvizError naming the obstacle; it is
*not* split into convex parts (a split would silently add internal edges whose
"nearest boundary point" lies inside the union, so pushes could leave a point
inside the neighbouring part).  Draw a non-convex obstacle as several convex
ones instead, or give the region people walk in as a walkable area
(solver.post.walls.WalkableArea: any polygon with holes and pieces).

>>> wall = ConvexPolygon([(0, 0), (1, 0), (1, 4), (0, 4)], name="wall")
>>> float(wall.depth(np.array([0.25 + 2j]))[0])
0.25
"""
from __future__ import annotations

import numpy as np

from ..errors import StvizError
from ..validate import MAX_COORD

INSIDE_TOL = 1e-9  # metres: a point this close to the boundary counts as outside


def _as_points(p) -> np.ndarray:
    return np.atleast_1d(np.asarray(p, dtype=complex))


class Obstacle:
    """Common interface; see the module docstring."""
    name: str

    def depth(self, p) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def contains(self, p, tol: float = INSIDE_TOL) -> np.ndarray:
        """(n,) bool: p strictly inside (deeper than tol)."""
        return self.depth(p) > tol

    def bounds(self) -> tuple[float, float, float, float]:  # pragma: no cover
        raise NotImplementedError

    def to_dict(self) -> dict:  # pragma: no cover
        raise NotImplementedError


class Circle(Obstacle):
    """A disc: centre (x, y) and radius (metres)."""

    def __init__(self, center, radius, name: str = "circle"):
        self.name = str(name)
        try:
            cx, cy = (float(t) for t in center)
            r = float(radius)
        except (TypeError, ValueError, OverflowError):
            raise StvizError(f"obstacle {self.name!r}: a circle needs center (x, y) and a radius, "
                             f"got center={center!r}, radius={radius!r}") from None
        if not (np.isfinite(cx) and np.isfinite(cy)):
            raise StvizError(f"obstacle {self.name!r}: center must be finite, got {center!r}")
        if not (np.isfinite(r) and r > 0):
            raise StvizError(f"obstacle {self.name!r}: radius must be > 0, got {radius!r}")
        if max(abs(cx), abs(cy), r) > MAX_COORD:
            raise StvizError(f"obstacle {self.name!r}: center and radius must lie within "
                             f"+-{MAX_COORD:g} m, got center={center!r}, radius={radius!r}")
        self.center = complex(cx, cy)
        self.radius = r

    def depth(self, p) -> np.ndarray:
        return self.radius - np.abs(_as_points(p) - self.center)

    def nearest_boundary(self, p):
        """(q, normal): nearest boundary points and outward unit normals, (n,) complex.
        At the centre itself any direction is nearest; +x is returned."""
        off = _as_points(p) - self.center
        a = np.abs(off)
        n = np.where(a > 0, off / np.where(a > 0, a, 1.0), 1.0 + 0j)
        return self.center + self.radius * n, n

    def deepest_on_segments(self, p0, p1):
        """(s, depth): the point of each segment closest to the centre (analytic)."""
        p0, p1 = _as_points(p0), _as_points(p1)
        d = p1 - p0
        dd = np.abs(d) ** 2
        s = np.where(dd > 0, -((np.conj(d) * (p0 - self.center)).real) / np.where(dd > 0, dd, 1.0), 0.0)
        s = np.clip(s, 0.0, 1.0)
        return s, self.depth(p0 + s * d)

    def bounds(self):
        c, r = self.center, self.radius
        return c.real - r, c.imag - r, c.real + r, c.imag + r

    def to_dict(self) -> dict:
        return {"type": "circle", "name": self.name, "center": [self.center.real, self.center.imag],
                "radius": self.radius}

    def __repr__(self):
        return f"Circle(center={self.center}, radius={self.radius}, name={self.name!r})"


class ConvexPolygon(Obstacle):
    """A convex polygon from its corners (x, y), in either winding order.

    Collinear corners are dropped; repeated corners, fewer than three
    distinct corners, zero area, a non-convex or a self-intersecting outline
    raise StvizError naming the obstacle.
    """

    def __init__(self, points, name: str = "polygon"):
        self.name = str(name)
        try:
            P = np.asarray(points, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise StvizError(f"obstacle {self.name!r}: polygon points must be (x, y) pairs") from None
        if P.ndim != 2 or P.shape[1] != 2:
            raise StvizError(f"obstacle {self.name!r}: polygon points must be (x, y) pairs, "
                             f"got shape {P.shape}")
        if not np.isfinite(P).all():
            raise StvizError(f"obstacle {self.name!r}: polygon points must be finite")
        if not (np.abs(P) <= MAX_COORD).all():
            raise StvizError(f"obstacle {self.name!r}: polygon points must lie within +-{MAX_COORD:g} m")
        if len(P) > 1 and np.allclose(P[0], P[-1]):
            P = P[:-1]  # closed outline written with the first corner repeated
        if len(P) < 3:
            raise StvizError(f"obstacle {self.name!r}: a polygon needs at least 3 corners, got {len(P)}")
        z = P[:, 0] + 1j * P[:, 1]
        scale = max(np.ptp(P, axis=0).max(), 1e-300)
        e = np.roll(z, -1) - z
        if (np.abs(e) <= 1e-12 * scale).any():
            k = int(np.nonzero(np.abs(e) <= 1e-12 * scale)[0][0])
            raise StvizError(f"obstacle {self.name!r}: corner {k} repeats corner {(k + 1) % len(z)}")
        cross = (np.conj(np.roll(e, 1)) * e).imag          # turn at each corner
        keep = np.abs(cross) > 1e-12 * scale * scale
        z = z[keep]
        if len(z) < 3:
            raise StvizError(f"obstacle {self.name!r}: polygon has zero area")
        e = np.roll(z, -1) - z
        cross = (np.conj(np.roll(e, 1)) * e).imag
        if not ((cross > 0).all() or (cross < 0).all()):
            k = int(np.nonzero(np.sign(cross) != np.sign(cross.sum()))[0][0])
            raise StvizError(f"obstacle {self.name!r}: polygon is not convex (reflex corner at "
                             f"({z[k].real:g}, {z[k].imag:g})); split it into convex obstacles")
        turning = np.angle(e / np.roll(e, 1)).sum()
        if abs(abs(turning) - 2 * np.pi) > 1e-6:
            raise StvizError(f"obstacle {self.name!r}: polygon outline crosses itself")
        if cross[0] < 0:                                   # store counter-clockwise
            z = z[::-1]
            e = np.roll(z, -1) - z
        self.corners = z
        self._a = z                                        # edge k: a_k -> a_k + e_k
        self._e = e
        self._n = -1j * e / np.abs(e)                      # outward normals (CCW outline)
        self._h = (np.conj(self._n) * z).real              # inside: Re(conj(n_k) p) < h_k

    @property
    def points(self) -> np.ndarray:
        """(k, 2) corners, counter-clockwise."""
        return np.stack([self.corners.real, self.corners.imag], axis=1)

    def _halfplane(self, p):
        """(n, k): h_k - Re(conj(n_k) p), the distance inside each edge's line."""
        return self._h[None, :] - (np.conj(self._n)[None, :] * p[:, None]).real

    def _edge_distance(self, p):
        """(n, k) distances from p to each edge segment and the nearest points."""
        a, e = self._a[None, :], self._e[None, :]
        t = np.clip(((np.conj(e) * (p[:, None] - a)).real) / np.abs(e) ** 2, 0.0, 1.0)
        q = a + t * e
        return np.abs(p[:, None] - q), q

    def depth(self, p) -> np.ndarray:
        p = _as_points(p)
        inner = self._halfplane(p).min(axis=1)
        out = inner <= 0
        if out.any():
            dist, _ = self._edge_distance(p[out])
            inner = inner.copy()
            inner[out] = -dist.min(axis=1)
        return inner

    def nearest_boundary(self, p):
        """(q, normal): nearest boundary points and outward unit normals, (n,) complex.
        Inside, the nearest point is the foot on the nearest edge line (for a convex
        polygon that foot lies on the edge); outside, the nearest edge point, with
        the normal pointing from the boundary towards p."""
        p = _as_points(p)
        hp = self._halfplane(p)
        k = hp.argmin(axis=1)
        depth = hp[np.arange(len(p)), k]
        n = self._n[k]
        q = p + depth * n
        out = depth <= 0
        if out.any():
            dist, qq = self._edge_distance(p[out])
            kk = dist.argmin(axis=1)
            qo = qq[np.arange(len(kk)), kk]
            off = p[out] - qo
            a = np.abs(off)
            q[out] = qo
            n = n.copy()
            n[out] = np.where(a > 0, off / np.where(a > 0, a, 1.0), self._n[kk])
        return q, n

    def deepest_on_segments(self, p0, p1):
        """(s, depth) of the deepest point of each segment (analytic).

        Inside depth along p(s) = p0 + s d is min_k (a_k + b_k s), a concave
        piecewise-linear function; its maximum over [0, 1] lies at s = 0, s = 1
        or where two of the lines cross, so all those candidates are evaluated.
        (Segments that stay outside get their least-outside endpoint or
        crossing; only positive depths matter to the caller.)
        """
        p0, p1 = _as_points(p0), _as_points(p1)
        a = self._halfplane(p0)                            # (n, k)
        b = self._halfplane(p1) - a
        k = a.shape[1]
        i, j = np.triu_indices(k, 1)
        db = b[:, i] - b[:, j]
        with np.errstate(divide="ignore", invalid="ignore"):
            sx = (a[:, j] - a[:, i]) / db
        sx = np.where(np.isfinite(sx), np.clip(sx, 0.0, 1.0), 0.0)
        cand = np.concatenate([np.zeros((len(p0), 1)), np.ones((len(p0), 1)), sx], axis=1)
        val = (a[:, None, :] + b[:, None, :] * cand[:, :, None]).min(axis=2)
        best = val.argmax(axis=1)
        s = cand[np.arange(len(p0)), best]
        return s, val[np.arange(len(p0)), best]

    def bounds(self):
        z = self.corners
        return z.real.min(), z.imag.min(), z.real.max(), z.imag.max()

    def to_dict(self) -> dict:
        return {"type": "polygon", "name": self.name, "points": self.points.tolist()}

    def __repr__(self):
        return f"ConvexPolygon({len(self.corners)} corners, name={self.name!r})"


def obstacle_from_dict(spec: dict, name: str | None = None) -> Obstacle:
    """An obstacle from a plain dict (a scene file's [[obstacles]] entry):
    ``{"type": "circle", "center": [x, y], "radius": r}`` or
    ``{"type": "polygon", "points": [[x, y], ...]}``, optional ``"name"``."""
    if not isinstance(spec, dict):
        raise StvizError(f"obstacle {name or '?'}: must be a mapping, got {type(spec).__name__}")
    name = str(spec.get("name", name if name is not None else spec.get("type", "obstacle")))
    kind = spec.get("type")
    allowed = {"circle": {"type", "name", "center", "radius"},
               "polygon": {"type", "name", "points"}}.get(kind) if isinstance(kind, str) else None
    if allowed is not None:
        extra = sorted(set(spec) - allowed, key=str)
        if extra:
            raise StvizError(f"obstacle {name!r}: unknown key {extra[0]!r} for a {kind} "
                             f"(known: {', '.join(sorted(allowed))})")
    if kind == "circle":
        for key in ("center", "radius"):
            if key not in spec:
                raise StvizError(f"obstacle {name!r}: circle needs {key!r}")
        return Circle(spec["center"], spec["radius"], name)
    if kind == "polygon":
        if "points" not in spec:
            raise StvizError(f"obstacle {name!r}: polygon needs 'points'")
        return ConvexPolygon(spec["points"], name)
    from ..validate import show
    raise StvizError(f"obstacle {name!r}: type must be 'circle' or 'polygon' (a walkable area is "
                     f"[scene] walkable), got {show(kind)}")


def as_obstacles(items) -> list[Obstacle]:
    """Obstacles or dicts -> list of Obstacle (dicts named 'obstacle <k>' unless named)."""
    out = []
    for k, o in enumerate(items or ()):
        out.append(o if isinstance(o, Obstacle) else obstacle_from_dict(o, f"obstacle {k}"))
    return out
