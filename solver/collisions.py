"""Paper §6.1: collision avoidance between individuals and with obstacles.

Each trajectory is the time-parameterized piecewise-linear curve through its
vertices: on the interval between planes i and i+1 an individual is at
``p(s) = (1 - s) z[v_i] + s z[v_{i+1}]``, s in [0, 1], for everyone at the same
s (planes are shared times, so any common time warp of §6.2 leaves the
closest approaches unchanged).

Detection (per pass, vectorized)
    Candidate pairs come from a cKDTree on the segments' midpoints, one
    layer per interval (no all-pairs test): two segments can come closer
    than the threshold only if their midpoints are closer than threshold +
    both half-lengths.  For a candidate pair the relative position is
    r(s) = r0 + s (r1 - r0), so the moment of closest approach is
    s* = clip(-Re(conj(r0) (r1 - r0)) / |r1 - r0|^2, 0, 1) and the closest
    points are p_a(s*), p_b(s*) -- exactly, no sampling.  Each pair gets one
    contact per interval where it is closer than the threshold (a contact at
    a shared vertex, s* = 1 on one interval and 0 on the next, is kept once).
    Obstacle contacts: the deepest point of every segment inside an obstacle
    (obstacles.py, analytic).

Response (one pass = one constrained solve, all contacts together)
    A pair contact becomes one linear row on the positions (§6.1: the point is
    a combination of two temporally adjacent vertices):

        Re( conj(n) [ (1-s) a_i + s a_{i+1} - (1-s) b_i - s b_{i+1} ] ) >= d + 0.1 threshold

    with n the unit direction from b's closest point to a's and d their
    distance: the pair is pulled apart by 10 % of the threshold along n (the
    target is capped at 1.02 threshold, so a pair just short of it is not
    over-pushed).  An obstacle contact pulls the deepest point p to the
    nearest boundary point q (outward normal n), plus a 1 mm push margin:

        Re( conj(n) [ (1-s) v_i + s v_{i+1} ] ) >= Re(conj(n) q) + margin.

    Guard rows: pairs already within 1.1 threshold, and points within
    0.1 threshold outside an obstacle, get the same rows with the target
    "stay at least at the threshold / outside"; they are inactive unless the
    pass would push them in, which keeps one pass from creating the next
    pass's collisions (Fig. 8 needs 7 passes with them, 31 without; Fig. 9 13 and 147).

    Energy: Eq. 6's temporal features E_T on the subgraph of the trajectories
    the contacts touch (their vertices and motion edges only), with local
    coordinates (Eq. 1) taken from the current positions, so a pass without
    contacts moves nothing and each pass minimally distorts the trajectories
    as they are; plus a weak spring  EPS * diag(H) |d|^2  (EPS = 1e-2) to the
    current positions.  The spring is a documented addition: E_T alone is a
    second difference along each chain, under which long stretches of a
    trajectory slide almost for free, and a pass then moved people by tens of
    metres to satisfy a 6 cm push; the spring keeps pushes local and makes
    every chain determined.  Each trajectory's first and last vertex is held
    (the first and last frames of the clip, for individuals present
    throughout), and so is every vertex the caller holds (the editor's pins).

    In real unknowns x = (Re d, Im d) of the free displacements the pass is the
    inequality-constrained least-squares problem (the KKT system of §4.2 with
    one-sided rows)

        min x^T H x   s.t.   C x >= h,        H = real form of A^H A + spring,

    H block diagonal (one banded block per chain, bandwidth 5), so rows that
    share no trajectory are independent and each cluster of linked rows is
    solved on its own chains by a banded Cholesky.  It is solved exactly
    through its dual: with S = C H^-1 C^T (the Schur complement) the multipliers
    solve  min mu^T S mu / 2 - h^T mu,  0 <= mu <= cap,  a non-negative
    least-squares problem (see `_dual_qp`), and x = H^-1 C^T mu.  Every row
    holds after the pass (to ~1e-9 m) unless it is capped: a push is bounded
    (cap) and a row whose free vertices have small weights (right next to a
    held vertex) asks for at most max_move of them per pass, so a pass whose
    rows cannot all hold (a person between a wall and a neighbour) stays
    bounded; the rest is picked up by the next pass.  At most max_rows rows
    (worst first) enter one pass, which bounds a pass's time.

Passes repeat until no contact is left.  They stop early, never loop forever,
at ``max_iterations`` passes, ``max_seconds`` (checked between passes), when
nothing can move (every remaining contact touches only held vertices:
"stuck") or when the total violation has not improved for ``patience``
passes ("stalled").  The result then lists exactly which pairs and
penetrations remain, with their times; it holds the best state met.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded, solve_triangular
from scipy.optimize import nnls
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import StvizError
from .features import make_features
from .graph import MotionGraph
from ._threads import single_threaded_blas
from .obstacles import INSIDE_TOL, as_obstacles

STEP = 0.1          # §6.1: pull apart by 10 % of the threshold per pass ...
OVERSHOOT = 0.02    # ... but to at most 2 % beyond the threshold
GUARD = 0.1         # guard rows within (1 + GUARD) threshold (see above)
PUSH_MARGIN = 1e-3  # metres beyond an obstacle's boundary a pulled point is put
EPS = 1e-2          # weight of the spring to the current positions, relative to diag(H)
DELTA = 1e-10       # ridge on the multipliers' system (exactly redundant rows)
MU_CAP = 10.0       # a push is at most this many times what max_move alone needs
MAX_ROWS = 400      # rows of one pass at most (worst first), bounds a pass's time


@dataclass
class Contact:
    """One remaining (or found) collision.

    kind     : 'pair' (two individuals closer than the threshold) or 'obstacle'.
    agents   : ids, (a, b) for a pair, (a,) for an obstacle contact.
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
            return (f"agents {self.agents[0]} and {self.agents[1]} {self.distance:.3f} m apart "
                    f"at t={self.time:.3f} s (frame {self.frame:.1f})")
        return (f"agent {self.agents[0]} {self.distance:.3f} m inside obstacle {self.obstacle!r} "
                f"at t={self.time:.3f} s (frame {self.frame:.1f})")


@dataclass
class CollisionResult:
    """What a collision-avoidance run did.

    positions  : (V,) complex vertex positions: after the last pass if it
                 converged, else the best state met (fewest contacts, then the
                 least total violation).
    converged  : no contact remains.
    reason     : 'resolved', 'max_iterations', 'max_seconds', 'stuck', 'stalled'
                 or 'cancelled'.
    iterations : passes (constrained solves) run.
    seconds    : wall time.
    remaining  : list[Contact] still violated at `positions`.
    history    : one dict per detection: pairs, penetrations, violation (m, the
                 summed shortfall), and for a pass rows, unknowns, qp_rounds.
    timings    : seconds in detection and in the solves.
    """
    positions: np.ndarray
    converged: bool
    reason: str
    iterations: int
    seconds: float
    remaining: list
    threshold: float
    history: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)

    @property
    def remaining_pairs(self) -> list:
        return [c for c in self.remaining if c.kind == "pair"]

    @property
    def remaining_penetrations(self) -> list:
        return [c for c in self.remaining if c.kind == "obstacle"]

    def report(self, limit: int = 20) -> str:
        """Readable summary: why it stopped, then the remaining contacts."""
        head = (f"collision avoidance: {self.reason} after {self.iterations} passes in "
                f"{self.seconds:.3f} s; {len(self.remaining_pairs)} pair contacts and "
                f"{len(self.remaining_penetrations)} obstacle penetrations remain "
                f"(threshold {self.threshold:g} m)")
        if not self.converged and self.reason in _REASONS:
            head += f"\n  ({_REASONS[self.reason]})"
        lines = [head] + [f"  {c}" for c in self.remaining[:limit]]
        if len(self.remaining) > limit:
            lines.append(f"  ... and {len(self.remaining) - limit} more")
        return "\n".join(lines)


_REASONS = {
    "stuck": "every remaining contact involves only held vertices (a trajectory's first or "
             "last vertex, or a pin): the threshold cannot be met there",
    "stalled": "the remaining violation stopped shrinking: the threshold is probably larger "
               "than the space allows",
    "max_iterations": "the pass limit max_iterations was reached",
    "max_seconds": "the time limit max_seconds was reached",
    "cancelled": "cancelled by the progress callback",
}


# ---------------------------------------------------------------------------
# trajectory structure (depends only on who is present where)
# ---------------------------------------------------------------------------

class Trajectories:
    """Segments and temporal triples of a graph's trajectories.

    seg_i, seg_j : (S,) interval and individual of each segment;
    seg_v0, seg_v1 : (S,) its vertices at planes i and i+1;
    tri_u, tri_v, tri_w : temporal triples (v_{t-1}, v_t, v_{t+1}) (Eq. 6);
    first, last : (V,) bool, each trajectory's first / last vertex.
    """

    def __init__(self, g: MotionGraph):
        self.g = g
        vid = g.vid
        a, b = vid[:-1], vid[1:]
        ok = (a >= 0) & (b >= 0)
        self.seg_i, self.seg_j = np.nonzero(ok)
        self.seg_v0, self.seg_v1 = a[ok], b[ok]
        u, v, w = vid[:-2], vid[1:-1], vid[2:]
        ok3 = (u >= 0) & (v >= 0) & (w >= 0)
        self.tri_u, self.tri_v, self.tri_w = u[ok3], v[ok3], w[ok3]
        present = vid >= 0
        before = np.zeros_like(present)
        before[1:] = present[:-1]
        after = np.zeros_like(present)
        after[:-1] = present[1:]
        self.first = np.zeros(g.V, bool)
        self.last = np.zeros(g.V, bool)
        self.first[vid[present & ~before]] = True
        self.last[vid[present & ~after]] = True
        # planes where a pair can be together without a common segment: someone
        # there lacks a neighbour on both sides of the plane for the pair
        self.point_planes = []
        for t in range(g.T):
            here = np.nonzero(present[t])[0]
            if len(here) < 2:
                continue
            miss_next = ~after[t, here]
            miss_prev = ~before[t, here]
            if miss_next.any() and miss_prev.any():
                self.point_planes.append((t, here, miss_prev, miss_next))
        isolated = present & ~before & ~after
        self.isolated = vid[isolated]
        self.isolated_t, self.isolated_j = np.nonzero(isolated)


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
        held[g.vid[0][g.vid[0] >= 0]] = True
        held[g.vid[-1][g.vid[-1] >= 0]] = True
    else:
        raise StvizError(f"hold must be 'trajectory' or 'clip', got {hold!r}")
    extra = np.asarray(list(extra), dtype=np.int64)
    if extra.size:
        if extra.min() < 0 or extra.max() >= g.V:
            raise StvizError(f"held vertices must be in 0..{g.V - 1}")
        held[extra] = True
    return held


# ---------------------------------------------------------------------------
# detection
# ---------------------------------------------------------------------------

@dataclass
class _Found:
    """Contacts as arrays; rows Re(sum coef * z[verts]) = target."""
    kind: np.ndarray       # (m,) 0 pair, 1 obstacle
    a: np.ndarray          # agent index
    b: np.ndarray          # other agent index, or obstacle index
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


def _pair_contacts(tr: Trajectories, z, threshold, reach, tol):
    """Closest approaches of pairs closer than `reach` (>= threshold): arrays
    (ja, jb, interval, s, distance, verts, coef, target, guard)."""
    g = tr.g
    p0, p1 = z[tr.seg_v0], z[tr.seg_v1]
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
        P = z[g.vid[t, here]]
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
        va, vb = g.vid[t, here[x]], g.vid[t, here[y]]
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
        x0, y0, x1, y1 = ob.bounds()
        c = np.nonzero((hi_x > x0 - reach) & (lo_x < x1 + reach) & (hi_y > y0 - reach)
                       & (lo_y < y1 + reach))[0]
        if len(c):
            s, depth = ob.deepest_on_segments(p0[c], p1[c])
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


# ---------------------------------------------------------------------------
# one pass: equality-constrained least squares on the colliding chains
# ---------------------------------------------------------------------------

def _dual_qp(S, h, cap):
    """0 <= mu <= cap minimizing mu^T S mu / 2 - h^T mu: the dual of the pass's QP.

    With x = H^-1 C^T mu the pass's problem  min x^T H x  s.t.  C x >= h  becomes
    this small dense problem on the multipliers (S = C H^-1 C^T, the Schur
    complement of the KKT system).  The rows are one-sided: solving them all as
    equalities would be wrong where rows are redundant (separating a-b and b-c
    already separates a-c more than asked) and for guard rows.  The bound `cap`
    on each multiplier (the largest push a contact may exert) keeps a pass
    bounded when its rows cannot all hold at once -- a person squeezed between
    a wall and a neighbour -- instead of throwing people away along a
    near-singular direction of S; such rows are met as far as the cap allows
    and come back in the next pass.

    Without the cap this is a non-negative least-squares problem: with
    S = L L^T it is min |L^T mu - L^-1 h|^2 over mu >= 0 (scipy's NNLS,
    Lawson-Hanson, finite).  If that solution exceeds a cap, a bounded active
    set finishes from it.  A tiny ridge on S gives exactly redundant rows a
    shared multiplier instead of a singular matrix.  Returns (mu, steps).
    """
    m = len(h)
    ridge = DELTA * max(float(np.mean(np.diag(S))), 1e-300)
    for _ in range(6):
        try:
            L = np.linalg.cholesky(S + ridge * np.eye(m))
            break
        except np.linalg.LinAlgError:
            ridge *= 100.0
    else:  # pragma: no cover - S is a Gram matrix; this would take a NaN
        raise StvizError("collision pass: the contact rows give a non-finite system")
    b = solve_triangular(L, h, lower=True)
    mu, _ = nnls(L.T, b, maxiter=50 * m + 100)
    if (mu <= cap).all():
        return mu, 1
    mu, k = _box_qp(S + ridge * np.eye(m), h, cap, np.minimum(mu, cap))
    return mu, 1 + k


def _box_qp(S, h, cap, mu, max_steps=None):
    """Primal active set for min mu^T S mu / 2 - h^T mu on 0 <= mu <= cap: each step
    solves for the free variables with the others at their bounds and either
    moves there, or walks until the first variable reaches a bound and fixes it;
    at a minimum over the free set it frees the bound variable whose gradient
    points inwards most.  The objective never increases, so it ends."""
    m = len(h)
    lo = mu <= 0
    up = mu >= cap
    mu = np.clip(mu, 0, cap)
    scale = max(float(np.abs(h).max()), 1e-300) * 1e-10
    max_steps = 4 * m + 10 if max_steps is None else max_steps
    for k in range(1, max_steps + 1):
        F = np.nonzero(~lo & ~up)[0]
        B = np.nonzero(lo | up)[0]
        if len(F):
            rhs = h[F] - S[np.ix_(F, B)] @ mu[B] if len(B) else h[F]
            target = np.linalg.solve(S[np.ix_(F, F)], rhs)
            step = target - mu[F]
            with np.errstate(divide="ignore", invalid="ignore"):
                a_lo = np.where(step < 0, -mu[F] / step, np.inf)
                a_up = np.where(step > 0, (cap[F] - mu[F]) / step, np.inf)
            a = np.minimum(a_lo, a_up)
            q = int(np.argmin(a))
            if a[q] < 1:
                mu[F] = mu[F] + a[q] * step
                if a_lo[q] <= a_up[q]:
                    mu[F[q]], lo[F[q]] = 0.0, True
                else:
                    mu[F[q]], up[F[q]] = cap[F[q]], True
                continue
            mu[F] = target
        g = S @ mu - h                            # gradient of the objective
        push = np.where(lo, -g, np.where(up, g, 0.0))
        q = int(np.argmax(push))
        if push[q] <= scale:
            return mu, k
        lo[q] = up[q] = False
    return mu, max_steps


def _solve_pass(tr: Trajectories, z, held, found: _Found, max_move: float, max_rows: int = 10**9):
    """Displacement (V,) complex of one pass; also the mask of rows that could act
    (a row whose vertices are all held cannot)."""
    g = tr.g
    V = g.V
    verts, coef = found.verts, found.coef
    used = verts >= 0
    vv = np.where(used, verts, 0)
    h = found.target - (np.where(used, coef * z[vv], 0)).sum(axis=1).real
    reach = np.where(used & ~held[vv], np.abs(coef), 0).sum(axis=1)
    movable = reach > 0
    # a row whose free vertices have small weights (a contact right next to a held
    # vertex) would need a huge move of them: ask for at most max_move this pass
    h = np.minimum(h, max_move * reach)
    if not movable.any():
        return np.zeros(V, complex), movable, {"rows": 0, "unknowns": 0, "qp_rounds": 0}
    R = np.nonzero(movable)[0]
    if len(R) > max_rows:                          # worst first; the rest wait a pass
        R = np.sort(R[np.argsort(-h[R], kind="stable")[:max_rows]])
    agents = np.unique(g.vagent[vv[R][used[R]]])
    in_sub = np.zeros(g.N, bool)
    in_sub[agents] = True
    free = in_sub[g.vagent] & ~held
    fv = np.nonzero(free)[0]
    fv = fv[np.lexsort((g.vsample[fv], g.vagent[fv]))]   # chain after chain: banded
    nf = len(fv)
    loc = np.full(V, -1)
    loc[fv] = np.arange(nf)
    # Eq. 6 on the subgraph: temporal features of the involved chains, local
    # coordinates from the current positions (zero energy at d = 0)
    sel = in_sub[g.vagent[tr.tri_v]]
    f = make_features(z, tr.tri_u[sel], tr.tri_v[sel], tr.tri_w[sel])
    c = np.where(f.degenerate, 0.5, f.c)
    sw = np.sqrt(f.weight)
    K = len(f)
    rows = np.repeat(np.arange(K), 3)
    cols = loc[np.stack([f.u, f.w, f.v], axis=1).ravel()]
    vals = (np.stack([1 - c, c, -np.ones(K)], axis=1) * sw[:, None]).ravel()
    ok = cols >= 0
    A = sp.csr_matrix((vals[ok], (rows[ok], cols[ok])), shape=(K, nf))
    M = (A.conj().T @ A).tocoo()
    # real form of the Hermitian M on x = (Re d_0, Im d_0, Re d_1, ...):
    # M_kl = a + ib  ->  [[a, -b], [b, a]]
    k, l, a_, b_ = M.row, M.col, M.data.real, M.data.imag
    hi = np.concatenate([2 * k, 2 * k, 2 * k + 1, 2 * k + 1])
    hj = np.concatenate([2 * l, 2 * l + 1, 2 * l, 2 * l + 1])
    hv = np.concatenate([a_, -b_, b_, a_])
    n = 2 * nf
    dg = np.zeros(n)
    np.add.at(dg, hi[hi == hj], hv[hi == hj])
    scale = float(dg.mean()) if n and dg.mean() > 0 else 1.0
    # EPS: a weak spring to the current positions (see the module docstring)
    hi = np.concatenate([hi, np.arange(n)])
    hj = np.concatenate([hj, np.arange(n)])
    hv = np.concatenate([hv, EPS * np.maximum(dg, scale)])
    # constraint rows: Re(c d) = Re(c) dx - Im(c) dy
    m = len(R)
    lv = loc[vv[R]]
    cc = np.where(used[R], coef[R], 0)
    ok = lv >= 0
    rr = np.repeat(np.arange(m), 4).reshape(m, 4)[ok]
    C = sp.csr_matrix((np.concatenate([cc.real[ok], -cc.imag[ok]]),
                       (np.concatenate([rr, rr]), np.concatenate([2 * lv[ok], 2 * lv[ok] + 1]))),
                      shape=(m, n))
    up = hi <= hj
    bw = int((hj[up] - hi[up]).max()) if up.any() else 0
    ab = np.zeros((bw + 1, n))                    # upper banded storage of H
    np.add.at(ab, (bw + hi[up] - hj[up], hj[up]), hv[up])
    # H is block diagonal, one block per chain (contiguous: chain after chain), so
    # rows that share no trajectory are independent: solve each cluster of
    # linked rows on its own chains.
    agent_of_col = np.repeat(g.vagent[fv], 2)
    starts = np.r_[0, np.nonzero(np.diff(agent_of_col))[0] + 1]
    ends = np.r_[starts[1:], n]
    chain_of_agent = np.full(g.N, -1)
    chain_of_agent[agent_of_col[starts]] = np.arange(len(starts))
    ra = np.where(used[R] & (lv >= 0), g.vagent[vv[R]], -1)        # (m, 4) agents with free vertices
    rk, ck = np.nonzero(ra >= 0)
    inc = sp.csr_matrix((np.ones(len(rk)), (rk, m + chain_of_agent[ra[rk, ck]])),
                        shape=(m + len(starts), m + len(starts)))
    _, label = connected_components(inc, directed=False)
    label = label[:m]
    x = np.zeros(n)
    rounds = 0
    order = np.argsort(label, kind="stable")
    bounds = np.r_[0, np.nonzero(np.diff(label[order]))[0] + 1, m]
    for b0, b1 in zip(bounds[:-1], bounds[1:]):
        rows_c = order[b0:b1]
        chains = np.unique(chain_of_agent[ra[rows_c][ra[rows_c] >= 0]])
        cols_c = np.concatenate([np.arange(starts[q], ends[q]) for q in chains])
        Cc = C[rows_c][:, cols_c]
        Z = cho_solve_banded((cholesky_banded(ab[:, cols_c]), False), Cc.T.toarray())  # H^-1 C^T
        # the Schur complement C H^-1 C^T.  (Sparse-times-dense on purpose: a
        # dense product of such small matrices goes to multithreaded BLAS, which
        # was ~100x slower on a loaded 2-core machine.)
        S = np.asarray(Cc @ Z)
        S = (S + S.T) / 2
        cap = MU_CAP * max_move / np.maximum(np.diag(S), 1e-300)
        mu, k = _dual_qp(S, h[R][rows_c], cap)
        rounds = max(rounds, k)
        x[cols_c] += Z @ mu
    d = np.zeros(V, complex)
    d[fv] = x[0::2] + 1j * x[1::2]
    return d, movable, {"rows": m, "unknowns": n, "qp_rounds": rounds}


# ---------------------------------------------------------------------------
# the iteration
# ---------------------------------------------------------------------------

def avoid_collisions(graph: MotionGraph, positions=None, threshold: float = 0.5, obstacles=(),
                     held=None, hold: str = "trajectory", max_iterations: int = 5000,
                     max_seconds: float = 60.0, patience: int = 200, margin: float = PUSH_MARGIN,
                     max_move: float | None = None, max_rows: int = MAX_ROWS,
                     clearance: float = 0.0, progress=None) -> CollisionResult:
    """§6.1: iterate constrained passes until every pair keeps `threshold` metres at
    every time and no trajectory point is inside an obstacle.

    graph      : MotionGraph (gives trajectories, times and ids).
    positions  : (V,) complex or (T, N, 2) edited positions (default graph.pos).
    threshold  : metres; 0 disables the pair test (obstacles only).
    obstacles  : Obstacle objects or dicts (obstacles.obstacle_from_dict).
    held       : extra vertex indices kept fixed, e.g. ``list(editor.fixed)``;
                 see `default_held` for `hold`.
    clearance  : metres every trajectory point keeps from the obstacles (0: only
                 outside them).
    max_iterations, max_seconds, patience : when to give up (module docstring);
                 patience 0 never declares a stall.
    max_move, max_rows : per-pass bounds (module docstring); max_move defaults
                 to the threshold.
    margin     : metres beyond the boundary a pulled point is put.
    progress   : callable(stage, iteration, info) called after each detection
                 with stage 'collisions' and info {pairs, penetrations,
                 violation, seconds}; returning False cancels.

    A held vertex inside an obstacle cannot be moved out: StvizError naming the
    agent, sample and obstacle.  Returns a CollisionResult (the best state met,
    by remaining count and then total violation, if the run stops early).

    >>> res = avoid_collisions(g, ed.positions, threshold=0.5, held=list(ed.fixed))
    >>> res.converged, res.iterations, res.remaining
    """
    t_start = _time.perf_counter()
    g = graph
    if not isinstance(g, MotionGraph):
        raise StvizError(f"avoid_collisions needs a MotionGraph, got {type(g).__name__}")
    if not (np.isfinite(threshold) and threshold >= 0):
        raise StvizError(f"threshold must be >= 0 metres, got {threshold}")
    if int(max_rows) != max_rows or max_rows < 1:
        raise StvizError(f"max_rows must be an integer >= 1, got {max_rows}")
    for name, val in (("max_iterations", max_iterations), ("patience", patience)):
        if int(val) != val or val < 0:
            raise StvizError(f"{name} must be an integer >= 0, got {val}")
    if not (max_seconds > 0):
        raise StvizError(f"max_seconds must be > 0, got {max_seconds}")
    if not (np.isfinite(clearance) and clearance >= 0):
        raise StvizError(f"clearance must be >= 0 metres, got {clearance}")
    if max_move is None:
        max_move = threshold if threshold > 0 else 1.0
    if not (np.isfinite(max_move) and max_move > 0):
        raise StvizError(f"max_move must be > 0 metres, got {max_move}")
    z = as_vertex_positions(g, positions)
    obstacles = as_obstacles(obstacles)
    held_mask = default_held(g, hold, () if held is None else held)
    for ob in obstacles:
        hv = np.nonzero(held_mask)[0]
        inside = hv[ob.contains(z[hv])]
        if len(inside):
            v = int(inside[0])
            raise StvizError(
                f"agent {g.ids[g.vagent[v]]} at sample {g.vsample[v]} (frame "
                f"{g.sample_frames[g.vsample[v]] + g.motion.frame0}) is held (pinned, or a "
                f"trajectory's first/last vertex) but lies inside obstacle {ob.name!r}")
    with single_threaded_blas():
        return _iterate(g, z, threshold, obstacles, held_mask, max_iterations, max_seconds,
                        patience, margin, max_move, max_rows, clearance, progress, t_start)


def _iterate(g, z, threshold, obstacles, held_mask, max_iterations, max_seconds, patience,
             margin, max_move, max_rows, clearance, progress, t_start):
    tr = Trajectories(g)
    history, t_detect, t_solve = [], 0.0, 0.0
    best = None
    last_gain = 0
    reason = "max_iterations"
    it = 0
    while True:
        t0 = _time.perf_counter()
        found = find_contacts(tr, z, threshold, obstacles, margin=margin, clearance=clearance)
        t_detect += _time.perf_counter() - t0
        viol = _violation(found, threshold)
        m = found.n_contacts
        history.append({"pairs": found.n_pairs, "penetrations": found.n_obstacle, "violation": viol})
        score = (m, viol)
        if best is None or score < best[0]:
            if best is None or viol < best[0][1] * (1 - 1e-3) or m < best[0][0]:
                last_gain = it
            best = (score, z.copy(), found.contacts())
        if progress is not None:
            info = {"pairs": found.n_pairs, "penetrations": found.n_obstacle, "violation": viol,
                    "seconds": _time.perf_counter() - t_start}
            if progress("collisions", it, info) is False:
                reason = "cancelled"
                break
        if m == 0:
            reason = "resolved"
            break
        if it >= max_iterations:
            reason = "max_iterations"
            break
        if _time.perf_counter() - t_start >= max_seconds:
            reason = "max_seconds"
            break
        if it - last_gain >= patience > 0:
            reason = "stalled"
            break
        t0 = _time.perf_counter()
        d, movable, info = _solve_pass(tr, z, held_mask, found, max_move, max_rows)
        t_solve += _time.perf_counter() - t0
        history[-1].update(info)
        if not (movable & ~found.guard).any():
            reason = "stuck"
            break
        z = z + d
        it += 1
    _, z_best, found_best = best
    remaining = contacts_list(g, found_best, obstacles)
    return CollisionResult(z_best, not remaining, reason, it, _time.perf_counter() - t_start,
                           remaining, float(threshold), history,
                           {"detect_s": t_detect, "solve_s": t_solve})


def as_vertex_positions(g: MotionGraph, positions) -> np.ndarray:
    """(V,) complex from (V,) complex, (V, 2) float or (T, N, 2) float positions."""
    if positions is None:
        return g.pos.copy()
    p = np.asarray(positions)
    if p.shape == (g.V,) and np.iscomplexobj(p):
        z = p.astype(complex)
    elif p.shape == (g.T, g.N, 2):
        z = p[g.vsample, g.vagent, 0] + 1j * p[g.vsample, g.vagent, 1]
    elif p.shape == (g.V, 2):
        z = p[:, 0] + 1j * p[:, 1]
    else:
        raise StvizError(f"positions must be (V,) complex, (V, 2) or (T, N, 2) = "
                         f"({g.T}, {g.N}, 2) for this graph, got shape {p.shape}")
    if not np.isfinite(z).all():
        v = int(np.nonzero(~np.isfinite(z))[0][0])
        raise StvizError(f"positions: agent {g.ids[g.vagent[v]]} at sample {g.vsample[v]} "
                         f"is not finite")
    return z.copy()
