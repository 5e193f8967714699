"""§6.1 detection: trajectories as piecewise-linear curves, closest approaches of
pairs and the deepest points inside obstacles, found analytically (see the
package docstring for the method)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ...errors import StvizError
from ...graph import MotionGraph
from ..obstacles import INSIDE_TOL

STEP = 0.1          # §6.1: pull apart by 10 % of the threshold per pass ...
OVERSHOOT = 0.02    # ... but to at most 2 % beyond the threshold
GUARD = 0.1         # guard rows within (1 + GUARD) threshold (see above)
PUSH_MARGIN = 1e-3  # metres beyond an obstacle's boundary a pulled point is put


@dataclass
class Contact:
    """One remaining (or found) collision.

    kind     : 'pair' (two individuals closer than the threshold) or 'obstacle'.
    ``agents`` : individual ids, (a, b) for a pair, (a,) for an obstacle contact.
    obstacle : the obstacle's name, or None.
    interval : i, the contact lies between planes i and i+1 (a plane, for a
               pair that is together at a single plane only).
    s        : fraction of the interval in [0, 1].
    time     : seconds on the graph's timeline (before time warping).
    frame    : input frame index of that time (fractional, frame0 not added).
    distance : pair: distance of the closest points (m); obstacle: depth inside (m).
    """
    kind: str
    agents: tuple
    obstacle: str | None
    interval: int
    s: float
    time: float
    frame: float
    distance: float

    def __str__(self):
        if self.kind == "pair":
            return (f"individuals {self.agents[0]} and {self.agents[1]} {self.distance:.3f} m apart "
                    f"at t={self.time:.3f} s (frame {self.frame:.1f})")
        return (f"individual {self.agents[0]} {self.distance:.3f} m inside obstacle {self.obstacle!r} "
                f"at t={self.time:.3f} s (frame {self.frame:.1f})")



class Trajectories:
    """Segments and temporal triples of a graph's trajectories.

    seg_i, seg_j : (S,) interval and individual of each segment;
    seg_v0, seg_v1 : (S,) its vertices at planes i and i+1;
    tri_u, tri_v, tri_w : temporal triples (v_{t-1}, v_t, v_{t+1}) (Eq. 6);
    first, last : (V,) bool, each trajectory's first / last vertex.
    """

    def __init__(self, g: MotionGraph):
        self.g = g
        # all from the motion edges (sorted by their first vertex, so in the
        # order a plane-by-plane scan finds them): memory O(V)
        e = g.motion_edges
        self.seg_v0, self.seg_v1 = e[:, 0], e[:, 1]
        self.seg_i, self.seg_j = g.vsample[self.seg_v0], g.vagent[self.seg_v0]
        prv, nxt = g.pred, g.succ
        mid = np.nonzero((prv >= 0) & (nxt >= 0))[0]
        self.tri_u, self.tri_v, self.tri_w = prv[mid], mid, nxt[mid]
        self.first = prv < 0
        self.last = nxt < 0
        # planes where a pair can be together without a common segment: someone
        # there lacks a neighbour on both sides of the plane for the pair
        self.point_planes = []
        for t in range(g.T):
            vs = g.plane(t)
            if len(vs) < 2:
                continue
            miss_next = nxt[vs] < 0
            miss_prev = prv[vs] < 0
            if miss_next.any() and miss_prev.any():
                self.point_planes.append((t, g.vagent[vs], miss_prev, miss_next))
        self.isolated = np.nonzero(self.first & self.last)[0]
        self.isolated_t, self.isolated_j = g.vsample[self.isolated], g.vagent[self.isolated]


def default_held(g: MotionGraph, hold: str = "trajectory", extra=()) -> np.ndarray:
    """(V,) bool vertices the collision passes keep fixed.

    hold : 'trajectory' -- each trajectory's first and last vertex (for an
        individual present throughout, the first and last frames of the clip);
        'clip' -- only the vertices on the clip's first and last planes.
    extra : further vertex indices (e.g. ``editor.fixed``, the user's pins).
    """
    held = np.zeros(g.V, bool)
    if hold == "trajectory":
        tr = Trajectories(g)
        held |= tr.first | tr.last
    elif hold == "clip":
        held[g.plane(0)] = True
        held[g.plane(g.T - 1)] = True
    else:
        raise StvizError(f"hold must be 'trajectory' or 'clip', got {hold!r}")
    extra = np.asarray(list(extra), dtype=np.int64)
    if extra.size:
        if extra.min() < 0 or extra.max() >= g.V:
            raise StvizError(f"held vertices must be in 0..{g.V - 1}")
        held[extra] = True
    return held




@dataclass
class _Found:
    """Contacts as arrays; rows Re(sum coef * z[verts]) = target."""
    kind: np.ndarray       # (m,) 0 pair, 1 obstacle
    a: np.ndarray          # individual index
    b: np.ndarray          # other individual's index, or obstacle index
    interval: np.ndarray
    s: np.ndarray
    value: np.ndarray      # distance (pair) or depth (obstacle)
    verts: np.ndarray      # (m, 4) int, -1 unused
    coef: np.ndarray       # (m, 4) complex
    target: np.ndarray     # (m,)
    guard: np.ndarray      # (m,) bool: not a contact, only kept from getting closer

    @property
    def n_pairs(self):
        return int(((self.kind == 0) & ~self.guard).sum())

    @property
    def n_obstacle(self):
        return int(((self.kind == 1) & ~self.guard).sum())

    @property
    def n_contacts(self):
        return int((~self.guard).sum())

    def contacts(self) -> "_Found":
        keep = ~self.guard
        return _Found(*(getattr(self, f)[keep] for f in self.__dataclass_fields__))


def _unit(r, fallback):
    a = np.abs(r)
    return np.where(a > 1e-12, r / np.where(a > 1e-12, a, 1.0), fallback)


def _segment_pairs(tr: Trajectories, p0, p1, reach):
    """(K, 2) indices of segment pairs of one interval whose points may come
    closer than `reach` (a superset: the closest approach is checked after)."""
    if len(p0) < 2:
        cand = np.zeros((0, 2), int)
    else:
        mid = (p0 + p1) / 2
        hl = np.abs(p1 - p0) / 2
        # one tree layer per interval (third coordinate); segments up to hcap long
        # are found by one radius query, the few longer ones by their own radius
        hcap = float(np.percentile(hl, 90)) * 1.5 + 1e-9
        hmax = float(hl.max())
        big = 4.0 * (reach + 2 * hmax) + 1.0
        X = np.stack([mid.real, mid.imag, tr.seg_i * big], axis=1)
        tree = cKDTree(X)
        cand = tree.query_pairs(reach + 2 * min(hcap, hmax), output_type="ndarray")
        long_ = np.nonzero(hl > hcap)[0]
        if len(long_):
            extra = tree.query_ball_point(X[long_], reach + hl[long_] + hmax)
            lens = np.array([len(e) for e in extra])
            if lens.sum():
                k2 = np.concatenate([np.asarray(e, int) for e in extra])
                k1 = np.repeat(long_, lens)
                more = np.stack([np.minimum(k1, k2), np.maximum(k1, k2)], axis=1)
                more = more[more[:, 0] != more[:, 1]]
                cand = np.unique(np.vstack([cand.reshape(-1, 2), more]), axis=0)
    return cand


def _pair_contacts(tr: Trajectories, z, threshold, reach, tol):
    """Closest approaches of pairs closer than `reach` (>= threshold): arrays
    (ja, jb, interval, s, distance, verts, coef, target, guard)."""
    g = tr.g
    p0, p1 = z[tr.seg_v0], z[tr.seg_v1]
    cand = _segment_pairs(tr, p0, p1, reach)
    out = []
    if len(cand):
        k1, k2 = cand[:, 0], cand[:, 1]
        r0 = p0[k1] - p0[k2]
        dr = (p1[k1] - p1[k2]) - r0
        dd = np.abs(dr) ** 2
        flat = dd <= 1e-24                          # constant offset: any s, take the middle
        s = np.where(flat, 0.5, -(np.conj(r0) * dr).real / np.where(flat, 1.0, dd))
        s = np.clip(s, 0.0, 1.0)                     # analytic time of closest approach
        r = r0 + s * dr
        d = np.abs(r)
        hit = d < reach
        k1, k2, s, r, d, dr = k1[hit], k2[hit], s[hit], r[hit], d[hit], dr[hit]
        ja, jb = tr.seg_j[k1], tr.seg_j[k2]
        swap = ja > jb                               # order pairs a < b
        k1, k2 = np.where(swap, k2, k1), np.where(swap, k1, k2)
        ja, jb = np.where(swap, jb, ja), np.where(swap, ja, jb)
        r = np.where(swap, -r, r)
        dr = np.where(swap, -dr, dr)
        head = p1[k1] - p0[k1]
        fallback = _unit(1j * dr, _unit(1j * head, 1.0 + 0j))
        n = _unit(r, fallback)                       # from b's closest point to a's
        i = tr.seg_i[k1]
        # one contact per shared vertex (s = 1 on an interval, 0 on the next)
        key = np.stack([ja, jb, i + s], axis=1)
        _, keep = np.unique(key, axis=0, return_index=True)
        keep = np.sort(keep)
        k1, k2, s, d, n, ja, jb, i = (x[keep] for x in (k1, k2, s, d, n, ja, jb, i))
        verts = np.stack([tr.seg_v0[k1], tr.seg_v1[k1], tr.seg_v0[k2], tr.seg_v1[k2]], axis=1)
        w = np.stack([1 - s, s, -(1 - s), -s], axis=1)
        out.append((ja, jb, i, s, d, n, verts, w))
    # pairs together at a single plane only (no common segment)
    for t, here, miss_prev, miss_next in tr.point_planes:
        vs = g.plane(t)                              # the individuals `here`, in order
        P = z[vs]
        pairs = cKDTree(np.stack([P.real, P.imag], axis=1)).query_pairs(reach, output_type="ndarray")
        if not len(pairs):
            continue
        x, y = pairs[:, 0], pairs[:, 1]
        ok = (miss_prev[x] | miss_prev[y]) & (miss_next[x] | miss_next[y])
        x, y = x[ok], y[ok]
        if not len(x):
            continue
        r = P[x] - P[y]
        d = np.abs(r)
        n = _unit(r, 1.0 + 0j)
        va, vb = vs[x], vs[y]
        verts = np.stack([va, va, vb, vb], axis=1)
        one, zero = np.ones(len(x)), np.zeros(len(x))
        w = np.stack([one, zero, -one, zero], axis=1)
        out.append((here[x], here[y], np.full(len(x), t), zero, d, n, verts, w))
    if not out:
        return None
    ja, jb, i, s, d, n, verts, w = (np.concatenate(c) for c in zip(*out))
    coef = np.conj(n)[:, None] * w
    guard = d >= threshold - tol
    target = np.where(guard, (1 + OVERSHOOT / 2) * threshold,
                      np.minimum(d + STEP * threshold, (1 + OVERSHOOT) * threshold))
    return ja, jb, i, s, d, verts, coef, target, guard


def _obstacle_contacts(tr: Trajectories, z, obstacles, margin, band, clearance=0.0):
    """Deepest points of segments inside obstacles grown by `clearance` (or within
    `band` outside them): arrays (j, obstacle, interval, s, depth, verts, coef,
    target, guard); depth is measured from the grown boundary."""
    out = []
    p0, p1 = z[tr.seg_v0], z[tr.seg_v1]
    lo_x, hi_x = np.minimum(p0.real, p1.real), np.maximum(p0.real, p1.real)
    lo_y, hi_y = np.minimum(p0.imag, p1.imag), np.maximum(p0.imag, p1.imag)
    iso = z[tr.isolated]
    reach = band + clearance
    for k, ob in enumerate(obstacles):
        if getattr(ob, "unbounded", False):          # a walkable area: its outside is everywhere
            c = np.arange(len(p0))
            s, depth = ob.deepest_on_segments(p0, p1, near=reach) if len(c) else (None, None)
        else:
            x0, y0, x1, y1 = ob.bounds()
            c = np.nonzero((hi_x > x0 - reach) & (lo_x < x1 + reach) & (hi_y > y0 - reach)
                           & (lo_y < y1 + reach))[0]
            if len(c):
                s, depth = ob.deepest_on_segments(p0[c], p1[c])
        if len(c):
            depth = depth + clearance
            hit = depth > -band
            c, s, depth = c[hit], s[hit], depth[hit]
            if len(c):
                j, i = tr.seg_j[c], tr.seg_i[c]
                key = np.stack([j, i + s], axis=1)
                _, keep = np.unique(key, axis=0, return_index=True)
                keep = np.sort(keep)
                c, s, depth, j, i = c[keep], s[keep], depth[keep], j[keep], i[keep]
                p = p0[c] + s * (p1[c] - p0[c])
                q, n = ob.nearest_boundary(p)
                minus = np.full(len(c), -1)
                zero = np.zeros(len(c))
                verts = np.stack([tr.seg_v0[c], tr.seg_v1[c], minus, minus], axis=1)
                w = np.stack([1 - s, s, zero, zero], axis=1)
                out.append((j, np.full(len(c), k), i, s, depth, verts, np.conj(n)[:, None] * w,
                            (np.conj(n) * q).real + clearance + margin))
        if len(iso):
            depth = ob.depth(iso) + clearance
            hit = depth > -band
            if hit.any():
                q, n = ob.nearest_boundary(iso[hit])
                m = int(hit.sum())
                v = tr.isolated[hit]
                minus, zero = np.full(m, -1), np.zeros(m)
                verts = np.stack([v, minus, minus, minus], axis=1)
                w = np.stack([np.ones(m), zero, zero, zero], axis=1)
                out.append((tr.isolated_j[hit], np.full(m, k), tr.isolated_t[hit], zero, depth[hit],
                            verts, np.conj(n)[:, None] * w,
                            (np.conj(n) * q).real + clearance + margin))
    if not out:
        return None
    j, k, i, s, depth, verts, coef, target = (np.concatenate(c) for c in zip(*out))
    return j, k, i, s, depth, verts, coef, target, depth <= INSIDE_TOL


def find_contacts(tr: Trajectories, z, threshold, obstacles=(), tol=None, margin=PUSH_MARGIN,
                  guard: float = GUARD, clearance: float = 0.0) -> _Found:
    """Pair contacts closer than `threshold` and obstacle penetrations of the
    piecewise-linear trajectories through z ((V,) complex), plus guard rows:
    pairs within (1 + guard) threshold and points within guard * threshold
    outside an obstacle, which must not come closer in the pass (they are
    inequality rows that only act if the pass would push them in).
    clearance : metres the points must keep from every obstacle (the obstacles
    grow by it; for a polygon the grown corners are mitred, so near a corner a
    point may be kept slightly further away than asked)."""
    tol = 1e-9 * max(1.0, threshold) if tol is None else tol
    band = guard * threshold if threshold > 0 else guard * 0.5
    parts = []
    if threshold > 0:
        pc = _pair_contacts(tr, z, threshold, threshold * (1 + guard), tol)
        if pc is not None:
            parts.append((np.zeros(len(pc[0]), int),) + pc)
    if obstacles:
        oc = _obstacle_contacts(tr, z, obstacles, margin, band, clearance)
        if oc is not None:
            parts.append((np.ones(len(oc[0]), int),) + oc)
    if not parts:
        e = np.zeros(0)
        return _Found(e.astype(int), e.astype(int), e.astype(int), e.astype(int), e, e,
                      np.zeros((0, 4), int), np.zeros((0, 4), complex), e, e.astype(bool))
    cols = [np.concatenate(c) for c in zip(*parts)]
    return _Found(*cols)


def contacts_list(g: MotionGraph, found: _Found, obstacles=()) -> list[Contact]:
    """Arrays of `find_contacts` -> readable Contact records (time order)."""
    ids = g.ids
    T = g.T
    out = []
    for kind, a, b, i, s, val in zip(found.kind.tolist(), found.a.tolist(), found.b.tolist(),
                                     found.interval.tolist(), found.s.tolist(), found.value.tolist()):
        i2 = min(i + 1, T - 1)
        t = float(g.times[i] + s * (g.times[i2] - g.times[i]))
        f = float(g.sample_frames[i] + s * (g.sample_frames[i2] - g.sample_frames[i]))
        if kind == 0:
            out.append(Contact("pair", (ids[a], ids[b]), None, i, s, t, f, val))
        else:
            out.append(Contact("obstacle", (ids[a],), obstacles[b].name, i, s, t, f, val))
    out.sort(key=lambda c: (c.time, c.kind, str(c.agents)))
    return out


def _violation(found: _Found, threshold) -> float:
    gap = np.where(found.kind == 0, threshold - found.value, found.value)
    return float(np.maximum(gap[~found.guard], 0).sum())

