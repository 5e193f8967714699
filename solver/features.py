"""Paper §4: local triangle features and the quadratic energies built from them.

A 2D point is a complex number and R (a 90-degree turn) is multiplication by
1j, so Eq. 1 reads  v = u + c (w - u)  with one complex local coordinate
c = c_x + i c_y.  Every residual of Eq. 3, (1-c) u' + c w' - v', is then
complex-linear in the positions, and each energy is |A z|^2 for a sparse
complex matrix A with one row per feature.  We solve for the displacement
d = z' - z; the original graph has zero residual, so E(z + d) = |A d|^2.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .graph import MotionGraph
from .gram import _index_type, gram_apply, gram_matrices  # noqa: F401  (re-exported)

# A feature whose ends u, w coincide has no local frame (Eq. 1 divides by
# w - u).  When v coincides with them too (a person standing still) it keeps v
# at the midpoint of u and w: that row annihilates the original, so it is
# similarity-invariant like the others.  When v is elsewhere (someone back at
# the same spot at t-1 and t+1 but not at t; a neighbour now where I stood a
# sample ago) the midpoint form would hold the offset v - (u + w)/2 fixed in
# world orientation -- not rotation-invariant: every constraint moved by one
# rigid motion left the result 5.2 mm off rigid on biwi_hotel, 8 cm in a
# synthetic case.  Such a feature takes its frame from the next sample along
# the same stencil instead (see _widen: v relative to where the trajectory is
# two samples away), which is rotation-covariant and still says where v is;
# where there is none, it keeps only what it can say without a frame: u and w
# stay together (row (d_u - d_w)/2, "returning").
DEGENERATE_TOL = 1e-9
# A feature whose ends nearly coincide has a large |c| and would dominate the
# energy; its row is scaled down so no coefficient exceeds C_MAX (any weight
# keeps a feature similarity-invariant).
C_MAX = 10.0


@dataclass
class Features:
    """Triples (u, v, w) of vertex indices with local coordinates c.

    u, v, w : (K,) int; c : (K,) complex (Eq. 1-2); weight : (K,) float;
    degenerate : (K,) bool (u and w coincide: midpoint form); tri : (K,) int
    triangle index or -1; returning : (K,) bool (degenerate with v elsewhere:
    the row keeps u and w together and says nothing of v); spread : (K,)
    |uv|^2 + |vw|^2 of the original (spatial features; else None).
    """
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray
    c: np.ndarray
    weight: np.ndarray
    degenerate: np.ndarray
    tri: np.ndarray
    returning: np.ndarray | None = None
    spread: np.ndarray | None = None

    def __post_init__(self):
        if self.returning is None:
            self.returning = np.zeros(len(self.v), bool)

    def __len__(self):
        return len(self.v)


def _frames(pos, u, v, w):
    """Eq. 1 and what its tests need, from one gather of each end: (c,
    degenerate, |v - u|, |v - w|)."""
    pu, pv = pos[u], pos[v]
    vu = pv - pu
    wu = pos[w] - pu
    del pu
    pv -= pos[w]                                   # v - w, in place
    a_u, a_w = np.abs(vu), np.abs(pv)
    del pv
    tol = np.maximum(a_u, a_w)
    tol += 1.0
    tol *= DEGENERATE_TOL
    degenerate = np.abs(wu) <= tol
    del tol
    if degenerate.any():
        c = np.where(degenerate, 0.5, vu / np.where(degenerate, 1.0, wu))
    else:
        c = np.divide(vu, wu, out=vu)
    return c, degenerate, a_u, a_w


def local_coordinates(pos, u, v, w):
    """Eq. 1: c with v = u + c (w - u); degenerate where |w - u| has no scale."""
    c, degenerate, _, _ = _frames(pos, u, v, w)
    return c, degenerate


def off_midpoint(pos, u, v, w):
    """(K,) bool: u and w coincide (no local frame) but v is elsewhere."""
    scale = np.maximum(np.abs(pos[v] - pos[u]), np.abs(pos[v] - pos[w]))
    tol = DEGENERATE_TOL * (1.0 + scale)
    return (np.abs(pos[w] - pos[u]) <= tol) & (np.abs(pos[v] - (pos[u] + pos[w]) / 2) > tol)


def _off_midpoint_of(pos, u, v, w, degenerate):
    """off_midpoint, evaluated only where `degenerate` (local_coordinates'; the
    first half of off_midpoint's test is that one): the same (K,) bool."""
    out = np.zeros(len(v), bool)
    k = np.nonzero(degenerate)[0]
    if len(k):
        out[k] = off_midpoint(pos, u[k], v[k], w[k])
    return out


def _widen(pos, u, v, w, candidates):
    """Replace the ends of off-midpoint features (see the note on DEGENERATE_TOL)
    by the first of `candidates` -- (K,) arrays (u', w'), -1 where there is none
    -- whose ends do not coincide.  Returns new (u, w)."""
    u, w = u.copy(), w.copy()
    bad = off_midpoint(pos, u, v, w)
    for cu, cw in candidates:
        k = np.nonzero(bad & (cu >= 0) & (cw >= 0))[0]
        if not len(k):
            continue
        a, b = cu[k], cw[k]
        scale = np.maximum(np.abs(pos[v[k]] - pos[a]), np.abs(pos[v[k]] - pos[b]))
        fine = np.abs(pos[b] - pos[a]) > DEGENERATE_TOL * (1.0 + scale)
        k = k[fine]
        u[k], w[k] = a[fine], b[fine]
        bad[k] = False
    return u, w


def make_features(pos, u, v, w, weight=None, tri=None, frames=None):
    """Features (u, v, w) with their local coordinates; frames: _frames' (c,
    degenerate, ...) of these triples, when the caller has them."""
    u, v, w = (np.asarray(a, dtype=np.int64) for a in (u, v, w))
    c, deg = (frames if frames is not None else _frames(pos, u, v, w))[:2]
    returning = _off_midpoint_of(pos, u, v, w, deg)
    if weight is None:
        weight = np.ones(len(v))
    ac = np.abs(c)
    big = ac > C_MAX
    if big.any():
        weight = np.where(big, weight * (C_MAX / np.where(big, ac, 1.0)) ** 2, weight)
    del ac
    if tri is None:
        tri = np.full(len(v), -1)
    return Features(u, v, w, c, np.asarray(weight, float), deg, np.asarray(tri), returning)


def spatial_features(g: MotionGraph) -> Features:
    """Three features per plane triangle, kept where both edges at v are formation
    edges (Eq. 5), plus consecutive triples along collinear planes.  Weight of
    Eq. 5: 1 / (|uv|^2 + |vw|^2), with the denominator floored so two people on
    one spot do not give an infinite weight."""
    tr = g.triangles
    k = len(tr)
    u = np.concatenate([tr[:, 0], tr[:, 1], tr[:, 2]])
    v = np.concatenate([tr[:, 1], tr[:, 2], tr[:, 0]])
    w = np.concatenate([tr[:, 2], tr[:, 0], tr[:, 1]])
    tri = np.tile(np.arange(k), 3)
    # every triangle edge is a formation edge unless the user removed edges or
    # pruned long ones (the triangles' edges are each plane's formation edges)
    if len(u) and (getattr(g, "_removed", True) or getattr(g, "prune_factor", 1.0) is not None):
        E = g.formation_edges
        code = np.sort(np.minimum(E[:, 0], E[:, 1]).astype(np.int64) * g.V + np.maximum(E[:, 0], E[:, 1]))

        def has(a, b):
            q = np.minimum(a, b).astype(np.int64) * g.V + np.maximum(a, b)
            if not len(code):
                return np.zeros(len(q), bool)
            i = np.minimum(np.searchsorted(code, q), len(code) - 1)
            return code[i] == q
        h01, h12, h20 = has(tr[:, 0], tr[:, 1]), has(tr[:, 1], tr[:, 2]), has(tr[:, 2], tr[:, 0])
        keep = np.concatenate([h01 & h12, h12 & h20, h20 & h01])    # both edges at v
        u, v, w, tri = u[keep], v[keep], w[keep], tri[keep]
    ch = g.chains
    if len(ch):
        u = np.concatenate([u, ch[:, 0]])
        v = np.concatenate([v, ch[:, 1]])
        w = np.concatenate([w, ch[:, 2]])
        tri = np.concatenate([tri, np.full(len(ch), -1)])
    fr = _frames(g.pos, u, v, w)
    d2 = fr[2] ** 2 + fr[3] ** 2                       # |uv|^2 + |vw|^2
    floor = (1e-2 * g_length(g)) ** 2
    f = make_features(g.pos, u, v, w, 1.0 / np.maximum(d2, floor), tri, frames=fr)
    f.spread = d2
    return f


def temporal_features(g: MotionGraph) -> Features:
    """(v_{t-1}, v_t, v_{t+1}) for each interior sample of each trajectory (Eq. 6).
    Where v_{t-1} and v_{t+1} coincide but v_t is elsewhere, the frame comes from
    v_{t+2} or v_{t-2} (see the note on DEGENERATE_TOL)."""
    prv, nxt = g.pred, g.succ
    v = np.nonzero((prv >= 0) & (nxt >= 0))[0]          # in (plane, individual) order
    u, w = prv[v], nxt[v]
    fr = _frames(g.pos, u, v, w)
    if len(v) and _off_midpoint_of(g.pos, u, v, w, fr[1]).any():
        before, after = prv[u], nxt[w]                    # planes t - 2 and t + 2, -1 if absent
        u, w = _widen(g.pos, u, v, w, [(u, after), (before, w), (before, after)])
        fr = None
    return make_features(g.pos, u, v, w, frames=fr)


def spatiotemporal_features(g: MotionGraph) -> Features:
    """For each vertex v_t with a predecessor v_{t-1} and each formation
    neighbour w_t: the wedge at v_t between the formation edge v_t w_t and the
    motion edge v_t v_{t-1} (Eq. 7: v' joined to u' by a formation edge and
    to w' by a motion edge).  u = w_t, v = v_t, w = v_{t-1}."""
    prev = np.full(g.V, -1)
    me = g.motion_edges
    prev[me[:, 1]] = me[:, 0]
    E = g.formation_edges
    v = np.concatenate([E[:, 0], E[:, 1]])
    u = np.concatenate([E[:, 1], E[:, 0]])
    w = prev[v]
    ok = w >= 0
    u, v, w = u[ok], v[ok], w[ok]
    fr = _frames(g.pos, u, v, w)
    if len(v) and _off_midpoint_of(g.pos, u, v, w, fr[1]).any():
        # the neighbour stands where v stood a sample ago: the motion edge further back
        w2 = np.where(w >= 0, prev[w], -1)
        w3 = np.where(w2 >= 0, prev[w2], -1)
        u, w = _widen(g.pos, u, v, w, [(u, w2), (u, w3)])
        fr = None
    return make_features(g.pos, u, v, w, frames=fr)


def g_length(g: MotionGraph) -> float:
    """A length scale of the graph: median formation edge (or motion edge), metres."""
    for e in (g.formation_edges, g.motion_edges):
        if len(e):
            m = float(np.median(np.abs(g.pos[e[:, 0]] - g.pos[e[:, 1]])))
            if m > 0:
                return m
    return 1.0


def feature_matrix(f: Features, V: int) -> sp.csr_matrix:
    """Rows r = (1-c) d_u + c d_w - d_v (Eq. 2-3), times sqrt(weight).
    Degenerate rows: r = (d_u + d_w)/2 - d_v; returning ones r = (d_u - d_w)/2."""
    c = np.where(f.degenerate, 0.5, f.c)
    s = np.sqrt(f.weight)
    k = len(f)
    rows = np.repeat(np.arange(k), 3)
    cols = np.stack([f.u, f.w, f.v], axis=1).ravel()
    ret = f.returning
    cu = np.where(ret, 0.5, 1 - c)
    cw = np.where(ret, -0.5, c)
    cv = np.where(ret, 0.0, -1.0)
    vals = (np.stack([cu, cw, cv], axis=1) * s[:, None]).ravel()
    return sp.csr_matrix((vals.astype(complex), (rows, cols)), shape=(k, V))


def edge_matrix(f: Features, V: int) -> sp.csr_matrix:
    """Eq. 10: two rows per spatial feature, d_u - d_v and d_w - d_v."""
    k = len(f)
    rows = np.repeat(np.arange(2 * k), 2)
    cols = np.stack([np.r_[f.u, f.w], np.r_[f.v, f.v]], axis=1).ravel()
    vals = np.tile([1.0, -1.0], 2 * k)
    return sp.csr_matrix((vals.astype(complex), (rows, cols)), shape=(2 * k, V))


def fit_rotations(groups: np.ndarray, centered: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Eq. 8 (as in Igarashi et al. 2005): the rigid copy of each original
    triangle that best fits its deformed version, returned as its rotation.

    groups : (K, 3) vertex indices; centered : (K, 3) complex original vertices
    minus their centroid; p1 : (V,) complex intermediate positions.
    Returns (K,) unit complex r: the fitted triangle is  c1 + r * centered,
    c1 the deformed centroid.  (The least-squares similarity fit of Eq. 8,
    rescaled to the original size about its centroid, is exactly this
    rotation + translation fit.)
    """
    b = p1[groups]
    # Both point sets centred: sum conj(a - ca) b would equal sum conj(a - ca)(b - cb)
    # exactly, but in floating point sum (a - ca) is ~1e-16 |a| rather than 0, and
    # times |b| ~ 4e6 (UTM coordinates) it turned a no-op edit into a 0.58 mm move.
    b = b - b.mean(axis=1, keepdims=True)
    x = (np.conj(centered[:, 0]) * b[:, 0] + np.conj(centered[:, 1]) * b[:, 1]
         + np.conj(centered[:, 2]) * b[:, 2])
    ax = np.abs(x)
    return np.where(ax > 1e-300, x / np.where(ax > 1e-300, ax, 1.0), 1.0)


def feature_terms(f: Features, lazy: bool = False):
    """Eq. 2-3 rows of a feature family, (1-c) d_u + c d_w - d_v times sqrt(weight)
    (the rows of `feature_matrix`): (columns [u, w, v], coefficients).  lazy: the
    coefficients as a callable that makes them (gram_matrices' pattern pass needs
    only the columns)."""
    def coefs():                                       # v's coefficient is real
        c = np.where(f.degenerate, 0.5, f.c) if f.degenerate.any() else f.c
        s = np.sqrt(f.weight)
        ret = f.returning                              # as in feature_matrix: (d_u - d_w)/2
        if not ret.any():
            return [(1 - c) * s, c * s, -s]
        return [np.where(ret, 0.5, 1 - c) * s, np.where(ret, -0.5, c) * s, np.where(ret, 0.0, -1.0) * s]
    return [f.u, f.w, f.v], (coefs if lazy else coefs())


def edge_terms(f: Features, lazy: bool = False):
    """Eq. 10 rows of the spatial features, d_u - d_v and d_w - d_v (real
    coefficients; lazy: as a callable, see feature_terms)."""
    def coefs():
        one = np.ones(2 * len(f))
        return [one, -one]
    return [np.r_[f.u, f.w], np.r_[f.v, f.v]], (coefs if lazy else coefs())


def _unique_rows(trip, V):
    """np.unique(trip, axis=0, return_inverse=True) for rows of vertex indices
    below V, through one int64 key a row (the same order, several times faster)."""
    if V ** 3 < 2 ** 63:
        key = (trip[:, 0] * V + trip[:, 1]) * V + trip[:, 2]
        _, first, of = np.unique(key, return_index=True, return_inverse=True)
        return trip[first], np.asarray(of).ravel()
    groups, of = np.unique(trip, axis=0, return_inverse=True)
    return groups, np.asarray(of).ravel()


def _unique_keys(key, tri):
    """np.unique(key, return_inverse=True) for the features' triple keys, sorting
    one key per triangle rather than per feature: the features of one triangle
    (tri >= 0) share its vertices, so its key.  Checked; where it does not hold
    (or no feature has a triangle), the plain np.unique."""
    has = tri >= 0
    if not has.any():
        uk, of = np.unique(key, return_inverse=True)
        return uk, np.asarray(of).ravel()
    t = tri[has]
    kt = key[has]
    tk = np.empty(int(t.max()) + 1, np.int64)
    used = np.zeros(len(tk), bool)
    tk[t] = kt
    used[t] = True
    if not np.array_equal(tk[t], kt):                 # two triples under one triangle index
        uk, of = np.unique(key, return_inverse=True)
        return uk, np.asarray(of).ravel()
    del kt
    ut = np.nonzero(used)[0]
    rest = np.nonzero(~has)[0]
    uk, inv = np.unique(np.concatenate([tk[ut], key[rest]]), return_inverse=True)
    inv = np.asarray(inv).ravel()
    at = np.empty(len(tk), inv.dtype)
    at[ut] = inv[:len(ut)]
    of = np.empty(len(key), inv.dtype)
    of[has] = at[t]
    of[rest] = inv[len(ut):]
    return uk, of


class RotationFit:
    """Eq. 8 and Eq. 10 as two sparse maps, for the per-move step 2.

    Groups are the distinct triangles of the spatial features (the three
    features of a triangle share one fit).  For positions z (V,) complex:
    x = Gf @ z is each group's cross-covariance sum conj(a - ca) b, the fitted
    rotation is r = x / |x| (Eq. 8, as in `fit_rotations`), and Eq. 10's
    right-hand side B^H ((r - 1) e) / l2 is  Y @ r - y0.
    """

    def __init__(self, f: Features, pos: np.ndarray, l2: float):
        V = len(pos)
        # each feature's sorted triple (lo < mid < hi) and its group, through one
        # int64 key a triple (_unique_rows' order) without (K, 3) arrays
        lo = np.minimum(np.minimum(f.u, f.v), f.w)
        mid = np.maximum(np.minimum(f.u, f.v), np.minimum(np.maximum(f.u, f.v), f.w))
        if len(lo) and V ** 3 < 2 ** 63:
            hi = np.maximum(np.maximum(f.u, f.v), f.w)
            key = (lo * V + mid) * V + hi
            del hi
            uk, of = _unique_keys(key, f.tri)
            del key
            groups = np.stack([uk // (V * V), (uk // V) % V, uk % V], axis=1)
            del uk
        elif len(lo):
            trip = np.sort(np.stack([f.u, f.v, f.w], axis=1), axis=1)
            groups, of = _unique_rows(trip, V)
            del trip
        else:
            groups, of = np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
        of = np.asarray(of).ravel()
        ng = len(groups)
        cen = pos[groups] - pos[groups].mean(axis=1, keepdims=True)
        self.n_groups = ng
        # sum conj(a - ca)(b - cb): the deformed points centred too (as in
        # fit_rotations: sum(a - ca) is ~1e-16 |a|, not 0, and times |b| in UTM
        # coordinates it moved a no-op edit): coefficients conj(a_i - ca) - s/3
        sc = np.conj(cen).sum(axis=1, keepdims=True)
        # a group's row holds its three vertices, ascending (lo < mid < hi): the
        # csr arrays are the groups themselves (what scipy's COO conversion gives)
        distinct = bool(np.all((groups[:, 0] < groups[:, 1]) & (groups[:, 1] < groups[:, 2])))
        it = _index_type(max(3 * ng, V))
        if distinct:
            ptr3 = np.arange(0, 3 * ng + 1, 3, dtype=it)
            self.Gf = sp.csr_matrix(((np.conj(cen) - sc / 3).ravel(), groups.ravel().astype(it), ptr3),
                                    shape=(ng, V))
        else:                                          # a repeated vertex: COO sums it
            self.Gf = sp.csr_matrix(((np.conj(cen) - sc / 3).ravel(),
                                     (np.repeat(np.arange(ng), 3), groups.ravel())), shape=(ng, V))
        self.x0 = self.Gf @ pos                        # the original's own covariances
        # Y[:, g] = B^H of the group's feature edges times their original vectors
        # (Eq. 10): +e at u (w), -e at v; at most 3 vertices per group, so the
        # values are accumulated per (group, corner) without a large COO
        eu = pos[f.u] - pos[f.v]                       # the features' edges u - v and w - v
        ew = pos[f.w] - pos[f.v]
        vals_re = np.zeros(3 * ng)
        vals_im = np.zeros(3 * ng)
        for a, e in ((f.u, eu), (f.w, ew), (f.v, None)):
            # a's corner in its sorted group (lo < mid < hi): how many corners lie below it
            k = 3 * of + (a > lo) + (a > mid)
            if e is None:                              # -e at v, for both edges
                e = -(eu + ew)
            vals_re += np.bincount(k, e.real, 3 * ng)
            vals_im += np.bincount(k, e.imag, 3 * ng)
            del k, e
        del lo, mid
        vals = (vals_re + 1j * vals_im) / l2
        del vals_re, vals_im
        if distinct:                                   # column g: the group's vertices, ascending
            self.Y = sp.csc_matrix((vals, groups.ravel().astype(it), ptr3), shape=(V, ng)).tocsr()
        else:
            self.Y = sp.csr_matrix((vals, (groups.ravel(), np.repeat(np.arange(ng), 3))),
                                   shape=(V, ng))
        del vals
        # |(r - 1) e|^2 summed per group (Eq. 10's constant term): sum of the |e|^2
        self.edge_norm2 = (np.bincount(of, eu.real ** 2 + eu.imag ** 2, ng)
                           + np.bincount(of, ew.real ** 2 + ew.imag ** 2, ng))
        del eu, ew
        self.y0 = np.asarray(self.Y.sum(axis=1)).ravel()

    def rotations(self, z: np.ndarray, displacement: bool = False) -> np.ndarray:
        """Eq. 8: (n_groups,) unit complex rotation of each group fitted to z (or
        to the original plus z, displacement=True)."""
        x = self.Gf @ z
        if displacement:
            x += self.x0
        ax = np.abs(x)
        ok = ax > 1e-300
        np.divide(x, ax, out=x, where=ok)
        x[~ok] = 1.0
        return x

    def rhs(self, z: np.ndarray) -> np.ndarray:
        """Eq. 10's right-hand side for step 2 given step 1's positions z."""
        return self.rhs_of(self.rotations(z))

    def rhs_of(self, r: np.ndarray) -> np.ndarray:
        """Eq. 10's right-hand side B^H ((r - 1) e) / l2 for fitted rotations r."""
        return self.Y @ r - self.y0
