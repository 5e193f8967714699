"""Paper §3: the formation edges of every plane -- a Delaunay triangulation of
each time plane (of each group's part of it) -- for a whole graph at once.

`plane_topology` is the per-plane construction (scipy's Qhull on one plane,
with the degenerate planes' fallbacks).  Called once per plane it costs about
0.5 ms of Python and Qhull set-up, whatever the plane's size: 45 000 planes of
a 1M-vertex real crowd took 46 s.  `formation` gives the same result with one
Qhull call per ~CHUNK_POINTS vertices:

1. every plane ("cell": a plane, or a group's part of it) is centred and
   scaled to unit size as `plane_topology` does, and the cells are laid out
   side by side, CELL_SPACING apart, and triangulated together (one Qhull call);
2. each cell's triangles from that call are a candidate, checked in one
   vectorised pass over all cells to be that cell's own Delaunay triangulation:
   every triangle counter-clockwise (with a margin; `plane_topology` drops
   slivers), each edge in at most two triangles and opposite ways, the edges in
   one triangle forming a single strictly convex counter-clockwise loop through
   all-but-interior points, every point used, and every interior edge locally
   Delaunay by an in-circle test with a margin.  The once-used edges bound the
   triangles; with all triangles positive and that boundary a convex loop, the
   triangles tile the loop's polygon exactly once (each point is covered as
   often as the loop winds around it), and a tiling whose interior edges are
   all strictly locally Delaunay is the (unique) Delaunay triangulation;
3. cells that fail any check (a neighbour cell's points in a thin hull
   triangle's circumcircle, near-cocircular or near-collinear points) and the
   degenerate cells (coincident points, collinear planes, fewer than three
   people) are computed by `plane_topology`, one by one.

So `formation` returns `plane_topology`'s edges and chains exactly, and its
triangles as a set (a checked cell's triangles counter-clockwise, in the order
of their smallest vertex; `plane_topology`'s own cells in Qhull's order).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay, QhullError

# Graphs with fewer cells than this and fewer vertices than BATCH_VERTICES are
# built plane by plane (the old order of their triangles, bit for bit); the
# batch pays from a few hundred planes on, or on large planes (Qhull took
# 17.8 s for the 100 planes of 10 000 x 100).
BATCH_CELLS = 256
BATCH_VERTICES = 20_000
# Margins of the checks, in a cell's unit coordinates: twice a triangle's area,
# sin of a hull turn, an in-circle determinant relative to its magnitude.
AREA_MARGIN = 1e-9
TURN_MARGIN = 1e-9
INCIRCLE_MARGIN = 1e-10
# A cell whose principal extents are closer than this ratio to a row is left to
# plane_topology (which decides row or not at 1e-9).
FLAT_MARGIN = 1e-6
# Cells per GEOS call once a whole-graph call has failed on some cell.
GEOS_CHUNK = 64
# Threads of the GEOS triangulation (shapely releases the interpreter lock in
# GEOS), from GEOS_THREAD_VERTICES vertices on.  One: on the shared 2-core
# machine two threads cost 10-30 % more CPU (4.5 -> 5.1 s at 1M real-structured,
# 11.4 -> 12.8-14.4 s for the whole 10 000 x 100 graph) and gave no measurable
# wall gain under load; 2 is for a machine measured idle to gain from it.
GEOS_THREADS = 1
GEOS_THREAD_VERTICES = 50_000


def _unique_points(p: np.ndarray, tol: float):
    """Group coincident points: returns (rep, uniq) where rep[i] is the index in p
    of the representative of point i and uniq the representatives' indices."""
    key = np.round(p / tol).astype(np.int64)
    key -= key.min(axis=0)
    # one int64 per point, ordered as the rows (x key, then y key): np.unique on
    # it gives what np.unique(key, axis=0) gives, several times faster
    key = key[:, 0] * (int(key[:, 1].max()) + 1) + key[:, 1]
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    rep = first[inv.ravel()]
    return rep, np.sort(first)


def plane_topology(p: np.ndarray, tol: float = 1e-9):
    """Formation edges and triangles of one time plane.

    p : (n, 2) float array of positions present in the plane.
    Returns (edges (e, 2) int, triangles (t, 3) int, chains (c, 3) int) with
    local indices; edges have i < j.  `chains` are consecutive triples along a
    collinear plane (spatial features of a row), empty otherwise.

    The plane is centred (on its bounding box) before anything is decided, so
    the topology depends only on where people are relative to each other, not
    on where the data sits: with UTM-sized coordinates (x ~ 5e5, y ~ 4e6 m)
    Delaunay on absolute coordinates changed 1 120 of 2 934 triangles of
    students001.

    Degenerate planes never raise: fewer than 3 distinct points, collinear
    points and coincident points fall back to nearest-neighbour edges, and a
    coincident point is joined to the one it coincides with.
    """
    n = len(p)
    none = np.zeros((0, 2), int), np.zeros((0, 3), int), np.zeros((0, 3), int)
    if n < 2:
        return none
    p = np.asarray(p, float)
    p = p - (p.min(axis=0) + p.max(axis=0)) / 2
    scale = max(np.ptp(p, axis=0).max(), 1.0)
    rep, uniq = _unique_points(p, tol * scale)
    dup = np.nonzero(rep != np.arange(n))[0]
    dup_edges = np.stack([np.minimum(dup, rep[dup]), np.maximum(dup, rep[dup])], axis=1)
    q = p[uniq]
    edges = np.zeros((0, 2), int)
    tris, chains = np.zeros((0, 3), int), np.zeros((0, 3), int)
    if len(q) == 2:
        edges = uniq[None, :]
    elif len(q) >= 3:
        c = q - q.mean(axis=0)
        sv = np.linalg.svd(c, compute_uv=False)
        flat = sv[1] <= 1e-9 * sv[0]
        if not flat:
            try:
                simp = Delaunay(c).simplices
                # drop slivers Qhull may report with zero area
                a = c[simp]
                e1, e2 = a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]
                area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
                simp = simp[area > 1e-12 * scale * scale]
                tris = uniq[simp]
                e = np.vstack([simp[:, [0, 1]], simp[:, [1, 2]], simp[:, [2, 0]]])
                edges = uniq[np.sort(e, axis=1)]
                if len(simp) == 0:
                    flat = True
            except QhullError:
                flat = True
        if flat:  # a row: chain neighbours along the principal axis
            _, _, vt = np.linalg.svd(c, full_matrices=False)
            order = uniq[np.argsort(c @ vt[0])]
            edges = np.stack([order[:-1], order[1:]], axis=1)
            chains = np.stack([order[:-2], order[1:-1], order[2:]], axis=1) if len(order) >= 3 else chains
            tris = np.zeros((0, 3), int)
    allv = np.vstack([edges.reshape(-1, 2), dup_edges]).astype(int)
    allv = np.sort(allv, axis=1)
    if len(allv):                     # unique rows, in row order, through one int64 key each
        k = np.unique(allv[:, 0] * n + allv[:, 1])
        allv = np.stack([k // n, k % n], axis=1)
    return allv, np.asarray(tris, int).reshape(-1, 3), np.asarray(chains, int).reshape(-1, 3)


def _centred(x, y, ptr, cid):
    """Each cell centred on its bounding box and its scale, as plane_topology
    computes them (the same floating-point operations): (xc, yc, scale (C,))."""
    st = ptr[:-1]
    cx = (np.minimum.reduceat(x, st) + np.maximum.reduceat(x, st)) / 2
    cy = (np.minimum.reduceat(y, st) + np.maximum.reduceat(y, st)) / 2
    xc, yc = x - cx[cid], y - cy[cid]
    sx = np.maximum.reduceat(xc, st) - np.minimum.reduceat(xc, st)
    sy = np.maximum.reduceat(yc, st) - np.minimum.reduceat(yc, st)
    return xc, yc, np.maximum(np.maximum(sx, sy), 1.0)


def _simple(xc, yc, scale, ptr, cid, tol=1e-9):
    """(C,) bool: cells of at least three points, none coincident (plane_topology's
    rounding), not within FLAT_MARGIN of a row."""
    n = np.diff(ptr)
    t = tol * scale[cid]
    kx, ky = np.round(xc / t).astype(np.int64), np.round(yc / t).astype(np.int64)
    ok = n >= 3
    ok[_coincident_cells(cid, kx, ky)] = False
    C = len(n)
    nn = np.maximum(n, 1)
    mx, my = np.bincount(cid, xc, C) / nn, np.bincount(cid, yc, C) / nn
    dx, dy = xc - mx[cid], yc - my[cid]
    sxx, syy, sxy = np.bincount(cid, dx * dx, C), np.bincount(cid, dy * dy, C), np.bincount(cid, dx * dy, C)
    half = (sxx + syy) / 2
    rad = np.hypot((sxx - syy) / 2, sxy)
    lo, hi = half - rad, half + rad               # eigenvalues: squared singular values
    ok &= lo > (FLAT_MARGIN ** 2) * hi
    return ok


def _coincident_cells(cid, kx, ky):
    """The cells holding two points of one rounded position (kx, ky): one sort
    of a wrapping int64 hash of (cid, kx, ky), then the exact comparison
    (np.lexsort) among the points whose hash is not alone -- every true pair
    shares its hash, so these are exactly the cells a lexsort of all points
    finds."""
    with np.errstate(over="ignore"):
        h = (cid * np.int64(-7046029254386353131) + kx) * np.int64(-4658895280553007687) + ky
    hs = np.sort(h)
    rep = hs[1:] == hs[:-1]
    if not rep.any():
        return np.zeros(0, np.int64)
    sub = np.nonzero(np.isin(h, hs[1:][rep]))[0]
    c, x, y = cid[sub], kx[sub], ky[sub]
    o = np.lexsort((y, x, c))
    same = (c[o][1:] == c[o][:-1]) & (x[o][1:] == x[o][:-1]) & (y[o][1:] == y[o][:-1])
    return c[o][1:][same]


def _candidate_triangles(ux, uy, ptr, cells, threads: int | None = None):
    """Candidate triangles (m, 3) of the cells `cells` (element indices): GEOS's
    Delaunay triangulation of each cell (shapely.delaunay_triangles over an
    array of multipoints, one C loop), each point carrying its element index as
    its z coordinate, which GEOS keeps.  None without shapely.

    Beyond GEOS_THREAD_VERTICES vertices the cells are cut into `threads`
    (GEOS_THREADS) consecutive runs of about equal vertex counts, triangulated
    in as many threads (shapely lets go of the interpreter lock inside GEOS)
    and joined in cell order: the same array as one call.

    GEOS's incremental triangulator can fail on a cell (LocateFailureException:
    a rotated regular grid of people, near-cocircular points); the cells are
    then triangulated GEOS_CHUNK at a time, a failing chunk cell by cell, and a
    failing cell gives no candidate, so the checks send it to plane_topology
    (Qhull), as any cell that fails them."""
    try:
        import shapely
    except ImportError:                                  # pragma: no cover - shapely comes with pedpy
        return None
    cells = np.asarray(cells, np.int64)
    threads = GEOS_THREADS if threads is None else int(threads)
    cnt = ptr[cells + 1] - ptr[cells]
    total = int(cnt.sum())
    if threads <= 1 or total < GEOS_THREAD_VERTICES or len(cells) < 2:
        return _triangulated(shapely, ux, uy, ptr, cells)
    cut = np.searchsorted(np.cumsum(cnt), total * np.arange(1, threads) / threads)
    parts = [c for c in np.split(cells, np.unique(np.clip(cut + 1, 1, len(cells) - 1))) if len(c)]
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(len(parts)) as ex:
        out = list(ex.map(lambda c: _triangulated(shapely, ux, uy, ptr, c), parts))
    return np.vstack(out)


def _triangulated(shapely, ux, uy, ptr, cells):
    """_candidate_triangles of `cells` in one thread: one GEOS call, else by
    chunks, else cell by cell."""
    try:
        return _geos_triangles(shapely, ux, uy, ptr, cells)
    except shapely.errors.GEOSException:
        pass
    out = []
    for c0 in range(0, len(cells), GEOS_CHUNK):
        chunk = cells[c0:c0 + GEOS_CHUNK]
        try:
            out.append(_geos_triangles(shapely, ux, uy, ptr, chunk))
        except shapely.errors.GEOSException:
            for k in chunk:
                try:
                    out.append(_geos_triangles(shapely, ux, uy, ptr, chunk[chunk == k]))
                except shapely.errors.GEOSException:
                    pass                                 # no candidate: plane_topology's
    return np.vstack(out) if out else np.zeros((0, 3), np.int64)


def _geos_triangles(shapely, ux, uy, ptr, cells):
    """_candidate_triangles of `cells` in one GEOS call (raises GEOSException)."""
    cnt = ptr[cells + 1] - ptr[cells]
    idx = np.repeat(ptr[cells] - np.cumsum(cnt) + cnt, cnt) + np.arange(int(cnt.sum()))
    pts = shapely.multipoints(np.stack([ux[idx], uy[idx], idx.astype(float)], axis=1),
                              indices=np.repeat(np.arange(len(cells)), cnt))
    tri = shapely.delaunay_triangles(pts)
    del pts
    co = shapely.get_coordinates(tri, include_z=True)[:, 2]
    return co.reshape(-1, 4)[:, :3].astype(np.int64)     # closed rings: a, b, c, a


def _cross(ux, uy, a, b, c):
    return (ux[b] - ux[a]) * (uy[c] - uy[a]) - (uy[b] - uy[a]) * (ux[c] - ux[a])


def _incircle_legal(ux, uy, a, b, c, d):
    """(k,) bool: d strictly outside the circle through the counter-clockwise
    a, b, c, by more than INCIRCLE_MARGIN of the determinant's magnitude."""
    adx, ady, bdx, bdy = ux[a] - ux[d], uy[a] - uy[d], ux[b] - ux[d], uy[b] - uy[d]
    cdx, cdy = ux[c] - ux[d], uy[c] - uy[d]
    al, bl, cl = adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy
    det = adx * (bdy * cl - cdy * bl) - ady * (bdx * cl - cdx * bl) + al * (bdx * cdy - bdy * cdx)
    mag = (np.abs(adx) * (np.abs(bdy) * cl + np.abs(cdy) * bl) + np.abs(ady) * (np.abs(bdx) * cl + np.abs(cdx) * bl)
           + al * (np.abs(bdx * cdy) + np.abs(bdy * cdx)))
    return det < -INCIRCLE_MARGIN * mag


def _check(ux, uy, tri, cid, n_elem, C):
    """(C,) bool: cells whose candidate triangles `tri` (counter-clockwise, each
    within a cell) fail any of the checks of the module's step 2."""
    if not len(tri):                            # no candidate: every candidate cell fails
        return np.ones(C, bool)
    bad = np.zeros(C, bool)
    tc = cid[tri[:, 0]]
    bad[tc[_cross(ux, uy, tri[:, 0], tri[:, 1], tri[:, 2]) <= AREA_MARGIN]] = True
    fr, to, ap = tri.ravel(), tri[:, [1, 2, 0]].ravel(), tri[:, [2, 0, 1]].ravel()
    key = np.minimum(fr, to) * n_elem + np.maximum(fr, to)
    o = np.argsort(key, kind="stable")
    ks = key[o]
    start = np.r_[True, ks[1:] != ks[:-1]]
    gid = np.cumsum(start) - 1
    cnt = np.bincount(gid)
    mult = cnt[gid]
    bad[cid[fr[o][mult > 2]]] = True
    # interior edges: consecutive pairs, opposite ways, locally Delaunay
    i = o[start & (mult == 2)]
    j = o[np.r_[start[1:], True] & (mult == 2)]
    wrong = (fr[i] != to[j]) | ~_incircle_legal(ux, uy, fr[i], to[i], ap[i], ap[j])
    bad[cid[fr[i][wrong]]] = True
    # boundary: one strictly convex counter-clockwise loop
    b = o[mult == 1]
    bf, bt = fr[b], to[b]
    outd, ind = np.bincount(bf, minlength=n_elem), np.bincount(bt, minlength=n_elem)
    bad[cid[bf[(outd[bf] != 1) | (ind[bf] != 1)]]] = True
    nxt = np.full(n_elem, -1, np.int64)
    nxt[bf] = bt
    c2 = nxt[bt]
    okn = c2 >= 0
    bad[cid[bf[~okn]]] = True
    bf, bt, c2 = bf[okn], bt[okn], c2[okn]
    e1x, e1y = ux[bt] - ux[bf], uy[bt] - uy[bf]
    e2x, e2y = ux[c2] - ux[bt], uy[c2] - uy[bt]
    cr, dt = e1x * e2y - e1y * e2x, e1x * e2x + e1y * e2y
    bad[cid[bf[cr <= TURN_MARGIN * np.hypot(e1x, e1y) * np.hypot(e2x, e2y)]]] = True
    turn = np.bincount(cid[bf], np.arctan2(cr, dt), C)
    # every point a vertex of the cell's triangles
    used = np.zeros(n_elem, bool)
    used[tri.ravel()] = True
    has = np.bincount(cid, minlength=C) > 0
    bad |= has & (np.bincount(cid, ~used, C) > 0)
    bad |= has & (np.abs(turn - 2 * np.pi) > 1e-6)
    return bad


def _per_cell(x, y, ptr, cells, tol=1e-9):
    """plane_topology of each cell in `cells`: (edges, tris, chains) lists in
    element indices, with the cell of each edge."""
    E, Ec, T, Tc, H, Hc = [], [], [], [], [], []
    for k in cells:
        a, b = ptr[k], ptr[k + 1]
        e, tr, ch = plane_topology(np.stack([x[a:b], y[a:b]], axis=1), tol)
        E.append(e + a), Ec.append(np.full(len(e), k))
        T.append(tr + a), Tc.append(np.full(len(tr), k))
        H.append(ch + a), Hc.append(np.full(len(ch), k))
    return E, Ec, T, Tc, H, Hc


def formation(x, y, ptr, batch_cells: int | None = None):
    """The Delaunay topology of every cell: cell k holds the points
    x[ptr[k]:ptr[k+1]], y[...] (its vertices in increasing order).

    Returns (edges (E, 2), triangles (K, 3), chains (H, 3)) in element indices:
    edges sorted by cell then (i, j), i < j, as plane_topology gives each cell's
    in turn; chains in cell order; triangles in cell order (see the module)."""
    ptr = np.asarray(ptr, np.int64)
    C, n = len(ptr) - 1, np.diff(ptr)
    batch_cells = BATCH_CELLS if batch_cells is None else batch_cells
    x, y = np.asarray(x, float), np.asarray(y, float)
    nonempty = np.nonzero(n > 0)[0]
    if (C < batch_cells and len(x) < BATCH_VERTICES) or not len(x):
        return _assemble(*_per_cell(x, y, ptr, nonempty), C)
    cid = np.repeat(np.arange(C), n)
    xc, yc, scale = _centred_sparse(x, y, ptr, cid, nonempty)
    simple = _simple(xc, yc, scale, ptr, cid)
    ux, uy = xc / scale[cid], yc / scale[cid]
    cand = np.nonzero(simple)[0]
    tri = _candidate_triangles(ux, uy, ptr, cand)
    if tri is None:
        return _assemble(*_per_cell(x, y, ptr, nonempty), C)
    flip = _cross(ux, uy, tri[:, 0], tri[:, 1], tri[:, 2]) < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    bad = _check(ux, uy, tri, cid, len(x), C)
    good = simple & ~bad
    tri = tri[good[cid[tri[:, 0]]]]
    # a checked cell's triangles: counter-clockwise from the smallest vertex, sorted
    r = np.argmin(tri, axis=1)
    tri = np.take_along_axis(tri, (r[:, None] + np.arange(3)[None, :]) % 3, axis=1)
    tri = tri[_row_order(tri, len(x))]
    e = np.sort(np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    e = np.sort(e[:, 0] * len(x) + e[:, 1])
    e = e[np.r_[True, e[1:] != e[:-1]]] if len(e) else e
    e = np.stack([e // len(x), e % len(x)], axis=1)
    pair = np.nonzero(n == 2)[0]
    E = [e, np.stack([ptr[pair], ptr[pair] + 1], axis=1)]
    Ec = [cid[e[:, 0]], pair]
    T, Tc = [tri], [cid[tri[:, 0]]]
    rest = np.nonzero((n >= 3) & ~good)[0]
    E2, Ec2, T2, Tc2, H, Hc = _per_cell(x, y, ptr, rest)
    return _assemble(E + E2, Ec + Ec2, T + T2, Tc + Tc2, H, Hc, C)


def _centred_sparse(x, y, ptr, cid, nonempty):
    """_centred with empty cells (reduceat needs non-empty segments)."""
    C = len(ptr) - 1
    sub = np.r_[ptr[nonempty], ptr[-1]]
    inv = np.full(C, -1, np.int64)
    inv[nonempty] = np.arange(len(nonempty))
    xc, yc, s = _centred(x, y, sub, inv[cid])
    scale = np.ones(C)
    scale[nonempty] = s
    return xc, yc, scale


def _assemble(E, Ec, T, Tc, H, Hc, C):
    """Concatenate per-part results in cell order (stable: each cell's rows keep
    their order; edges are sorted within a cell)."""
    def cat(parts, cells, width):
        if not parts:
            return np.zeros((0, width), np.int64)
        a = np.vstack([np.asarray(p, np.int64).reshape(-1, width) for p in parts])
        c = np.concatenate([np.asarray(q, np.int64) for q in cells]) if cells else np.zeros(0, np.int64)
        return a[np.argsort(c, kind="stable")] if len(a) else a
    edges = cat(E, Ec, 2)
    if len(edges):
        edges = edges[_row_order(edges, int(edges.max()) + 1)]   # element order = cell order
    return edges, cat(T, Tc, 3), cat(H, Hc, 3)


def _row_order(a, n):
    """np.lexsort of the rows of `a` ((k, 2) or (k, 3), entries in 0..n-1; first
    column first), through one int64 key a row where it fits: a stable
    argsort of the key orders as the lexsort does."""
    w = a.shape[1]
    if not len(a) or n ** w >= 2 ** 63:
        return np.lexsort(a.T[::-1])
    key = a[:, 0].astype(np.int64)
    for j in range(1, w):
        key *= n
        key += a[:, j]
    return np.argsort(key, kind="stable")
