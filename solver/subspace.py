"""§4 on large graphs: a space-time subspace for the drag preview, and the
coarse level of the exact solver.

The subspace is spanned by quadratic B-splines: tensor products of uniform
quadratic B-splines in (x, y) (spacing H metres, in the frame of each plane's
centroid, one set per connected piece) and in the plane index (spacing tau).
They are C1 in space and in time, which the energies need: E_S, E_T and E_ST
are squared Laplacian-type residuals (fourth order); these splines
reproduce every affine field (why not C0 blends of similarity transforms,
and how far the preview is from the exact solve: docs/design.md).

Point constraints d_K = t_K enter by elimination in the subspace too:
    d = P~ a + Phi t_K,     P~ = P - Phi P[K]      (P~ vanishes on K)
where Phi (V, m) holds, per constrained vertex v, its local response phi_v
(phi_v(v) = 1, zero at the other constrained vertices and beyond R graph
hops, energy-minimal in between: the spike a single pinned or dragged vertex
makes, which no smooth basis has).  The reduced matrix P~^H L P~ is a
low-rank update of the per-graph P^H L P, so a new constraint set costs one
sparse factorization of a k x k matrix (k ~ 2600 at 100k vertices, ~5600 at
1M) per step.

The same factorization is the coarse solve of the exact solver: two-grid
preconditioned CG (linsolve.pcg) with per-individual (trajectory) block
solves as smoother and P~ (A~)^-1 P~^H as coarse correction.
"""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp
from .superlu import splu  # noqa: F401  (the factors: subspace_base)

from .subspace_base import _PermutedLU, _factor  # noqa: F401  (one way: subspace_base imports nothing of this module)

# Subspace resolution in units of the graph's length scale (median formation
# edge) and in planes.  Measured on 1000 x 100 (100k vertices): tau = 2 gives
# 4093 columns, preview 0.63 % RMS off the exact solve, 27/22 PCG iterations;
# tau = 3 gives 2586 columns, 0.70 %, 30/22 (the cheaper per move and per
# constraint set).
SPACING = 6.0
TAU = 3.0
# Patch radius (graph hops) of a constraint's local response.
PATCH_HOPS = 2
# At most about this many subspace columns (estimated): the reduced
# factorization is per constraint set and its solve is per move.  Larger
# graphs get a coarser spacing: 10 000 x 100 about 8 m, 5616 columns, PCG
# 60/41 iterations (at 11 m and 4374 columns: 103/58).
MAX_COLUMNS = 8000


def spacing_for(graph, spacing: float, tau: float, max_columns: int | None = None) -> float:
    """The spline spacing: `spacing`, widened until the estimated number of
    columns (nodes per plane x knots, per connected piece) is at most max_columns
    (default MAX_COLUMNS)."""
    max_columns = MAX_COLUMNS if max_columns is None else max_columns
    g = graph
    comp = g.component.astype(np.int64)
    key = comp * g.T + g.vsample
    _, inv = np.unique(key, return_inverse=True)
    inv = np.asarray(inv).ravel()
    n = inv.max() + 1
    cnt = np.bincount(inv)
    cen = (np.bincount(inv, g.pos.real) + 1j * np.bincount(inv, g.pos.imag)) / cnt
    z = g.pos - cen[inv]
    span = []
    for part in (z.real, z.imag):
        lo = np.full(n, np.inf)
        hi = np.full(n, -np.inf)
        np.minimum.at(lo, inv, part)
        np.maximum.at(hi, inv, part)
        span.append(hi - lo)
    piece = np.zeros(n, np.int64)
    piece[inv] = comp
    planes = np.bincount(piece)

    def estimate(H):
        per_plane = (span[0] / H + 3) * (span[1] / H + 3)
        widest = np.zeros(len(planes))
        np.maximum.at(widest, piece, per_plane)
        return float(np.sum(widest * (planes / tau + 2)))

    H = spacing
    for _ in range(4):
        k = estimate(H)
        if k <= max_columns:
            break
        H *= np.sqrt(k / max_columns)
    return H


# From this many vertices the real and imaginary halves of a lift or projection
# run on two threads (scipy's sparse products release the GIL; measured 1.3-1.8x
# on the 2-core machine) in float32: the preview's vector work at 1M vertices,
# and at 100k (1000 x 100: 22.3 -> 17.3 ms per preview, the same 0.47 % deviation).
PARALLEL_ABOVE = 50_000
_pool = None
_pool_lock = threading.Lock()


def _worker():
    global _pool
    with _pool_lock:                     # one pool, whichever thread asks first
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="stviz-solver")
    return _pool


def matvec(L: sp.csr_matrix, x: np.ndarray) -> np.ndarray:
    """L @ x; on large graphs the two halves of L's rows on two threads (scipy's
    csr kernel on row ranges of the same arrays: no copy of L)."""
    n = L.shape[0]
    if n < PARALLEL_ABOVE or not sp.isspmatrix_csr(L) or L.dtype != x.dtype:
        return L @ x
    try:
        from scipy.sparse import _sparsetools
    except ImportError:  # pragma: no cover - scipy's internal module moved
        return L @ x
    y = np.zeros(n, dtype=x.dtype)
    h = n // 2
    ip = L.indptr

    def rows(r0, r1):
        _sparsetools.csr_matvec(r1 - r0, L.shape[1], ip[r0:r1 + 1], L.indices, L.data, x, y[r0:r1])
    job = _worker().submit(rows, h, n)
    rows(0, h)
    job.result()
    return y


def _both32(M, y):
    """As `_both` with a float32 copy of M and float32 halves (the preview's products
    on large graphs: 8 bytes per nonzero read instead of 12; the preview is an
    approximation, its relative rounding 1e-7)."""
    yr = y.real.astype(np.float32)
    yi = y.imag.astype(np.float32)
    im = _worker().submit(M.dot, yi)
    out = np.empty(M.shape[0], complex)
    out.real = M @ yr
    out.imag = im.result()
    return out


def _both(M, y):
    """M @ y for complex y and real M: the two halves, in parallel on large graphs."""
    if M.shape[0] + M.shape[1] < PARALLEL_ABOVE:
        return M @ y.real + 1j * (M @ y.imag)
    im = _worker().submit(M.dot, np.ascontiguousarray(y.imag))
    re = M @ y.real
    out = re + 1j * im.result()
    return out


def unique_rows(a: np.ndarray):
    """np.unique(a, axis=0, return_inverse=True) for an (n, c) int array, through
    one int64 key a row where the columns' ranges allow (the same rows in the
    same lexicographic order, and the same inverse; np.unique's axis=0 sorts
    void rows, 8 of 13 s of the subspace at 240k vertices)."""
    a = np.asarray(a)
    if len(a) == 0 or a.ndim != 2:
        u, inv = np.unique(a, axis=0, return_inverse=True)
        return u, np.asarray(inv).ravel()
    lo = a.min(axis=0)
    span = a.max(axis=0) - lo + 1
    if float(np.prod(span.astype(float))) >= 2.0 ** 62:
        u, inv = np.unique(a, axis=0, return_inverse=True)
        return u, np.asarray(inv).ravel()
    key = np.zeros(len(a), np.int64)
    for c in range(a.shape[1]):
        key = key * int(span[c]) + (a[:, c] - lo[c])
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    return a[first], np.asarray(inv).ravel()


def _plane_nodes(comp, ix, iy, t):
    """The plane nodes of the spatial B-splines: each vertex's 9 nodes are
    (comp, ix + a, iy + b, t) for a, b in -1, 0, 1 (ix, iy its middle node).
    Returns (nodes (n, 4) int64, the distinct rows in lexicographic order, and
    col (V, 9): each vertex's nodes' indices, a-major then b) -- what
    unique_rows gives on the (9V, 4) rows, found from one int64 key per vertex:
    in a mixed-radix key of (comp, x, y, t) the 9 nodes are the vertex's key
    plus 9 fixed offsets, so only the distinct vertex keys are sorted."""
    cols = [np.asarray(comp, np.int64), np.asarray(ix, np.int64) - 1, np.asarray(iy, np.int64) - 1,
            np.asarray(t, np.int64)]
    lo = [int(c.min()) for c in cols]
    span = [int(c.max()) - l + 1 for c, l in zip(cols, lo)]
    span[1] += 2                                     # the nodes reach 2 beyond the lowest
    span[2] += 2
    if float(np.prod(np.array(span, float))) >= 2.0 ** 62:    # pragma: no cover - huge coordinates
        rows = np.repeat(np.arange(len(cols[0])), 9)
        nodes = np.stack([cols[0][rows], np.repeat(np.stack([cols[1] + a for a in range(3)], 1), 3, 1).ravel(),
                          np.tile(np.stack([cols[2] + b for b in range(3)], 1), (1, 3)).ravel(), cols[3][rows]], 1)
        u, inv = unique_rows(nodes)
        return u, inv.reshape(-1, 9)
    key = np.zeros(len(cols[0]), np.int64)
    for c, l, n in zip(cols, lo, span):
        key = key * n + (c - l)
    base, inv = np.unique(key, return_inverse=True)
    sy, st = span[2] * span[3], span[3]
    off = np.array([a * sy + b * st for a in range(3) for b in range(3)], np.int64)
    cand = (base[:, None] + off[None, :])
    nodes_key = np.unique(cand)
    col = np.searchsorted(nodes_key, cand)[np.asarray(inv).ravel()]
    nodes = np.empty((len(nodes_key), 4), np.int64)
    k = nodes_key
    for c in (3, 2, 1, 0):
        nodes[:, c] = k % span[c] + lo[c]
        k = k // span[c]
    return nodes, col


def _quadratic_bspline(u: np.ndarray):
    """Uniform quadratic B-spline at coordinates u: (n, 3) node indices and weights."""
    i = np.floor(u + 0.5).astype(np.int64)
    f = u - i
    w = np.stack([0.5 * (0.5 - f) ** 2, 0.75 - f * f, 0.5 * (0.5 + f) ** 2], 1)
    return np.stack([i - 1, i, i + 1], 1), w


class Subspace:
    """The B-spline basis P (V, k) of a graph, stored factored as P = Ps @ Pt:
    Ps (V x plane nodes, 9 per row) interpolates within a plane, Pt (plane nodes
    x k, 3 per row) along time; real, columns of unit norm.

    graph : MotionGraph; spacing : H in metres; tau : in planes.
    Attributes: k, col_piece (k,) connected piece of each column.
    """

    def __init__(self, graph, spacing: float, tau: float):
        g = graph
        V = g.V
        comp = g.component.astype(np.int64)
        key = comp * g.T + g.vsample
        _, inv = np.unique(key, return_inverse=True)
        inv = np.asarray(inv).ravel()
        cnt = np.bincount(inv)
        cen = (np.bincount(inv, g.pos.real) + 1j * np.bincount(inv, g.pos.imag)) / cnt
        z = g.pos - cen[inv]
        ix, wx = _quadratic_bspline(z.real / spacing)
        iy, wy = _quadratic_bspline(z.imag / spacing)
        plane_nodes, col = _plane_nodes(comp, ix[:, 1], iy[:, 1], g.vsample)
        w = (wx[:, :, None] * wy[:, None, :]).ravel()
        self.Ps = sp.csr_matrix((w, col.ravel(), np.arange(0, 9 * V + 1, 9)), shape=(V, len(plane_nodes)))
        it, wt = _quadratic_bspline(plane_nodes[:, 3] / tau)
        n = len(plane_nodes)
        knots = np.stack([np.repeat(plane_nodes[:, 0], 3), np.repeat(plane_nodes[:, 1], 3),
                          np.repeat(plane_nodes[:, 2], 3), it.ravel()], 1)
        uk, kcol = unique_rows(knots)
        Pt = sp.csr_matrix((wt.ravel(), (np.repeat(np.arange(n), 3), np.asarray(kcol).ravel())),
                           shape=(n, len(uk)))
        nrm2 = np.asarray(Pt.multiply((self.Ps.T @ self.Ps) @ Pt).sum(0)).ravel()
        keep = np.nonzero(nrm2 > 1e-12)[0]
        self.Pt = (Pt[:, keep] @ sp.diags(1 / np.sqrt(nrm2[keep]))).tocsr()
        self.Pt.sort_indices()     # canonical once: shared by threads (subspace_base)
        self.col_piece = uk[keep, 0]
        self.PsT = self.Ps.T.tocsr()
        self.PtT = self.Pt.T.tocsr()
        self.k = self.Pt.shape[1]
        self.V = V
        # float32 copies for the preview's per-move products on large graphs
        self.fast = V >= PARALLEL_ABOVE
        if self.fast:
            self.Ps32 = self.Ps.astype(np.float32)
            self.PsT32 = self.PsT.astype(np.float32)

    def lift(self, a: np.ndarray) -> np.ndarray:
        """P a (V,) for a (k,) complex (P is real: both parts on the real matrix)."""
        return _both(self.Ps, self.Pt @ a)

    def project(self, b: np.ndarray) -> np.ndarray:
        """P^T b (k,) for b (V,) complex."""
        return self.PtT @ _both(self.PsT, b)

    def rows(self, vertices: np.ndarray) -> sp.csr_matrix:
        """P[vertices] as a (m, k) real csr matrix."""
        return (self.Ps[vertices] @ self.Pt).tocsr()

    def galerkin(self, L: sp.spmatrix, chunk: int = 200_000) -> sp.csr_matrix:
        """P^T L P (k, k) for Hermitian L, by row chunks of L (L P whole would not
        fit at 1M vertices).  Only L's upper triangle U' (the diagonal halved,
        L = U' + U'^H) is multiplied -- half the products' work: with
        Z = Pt^T (Ps^T U' Ps)^T Pt, P^T L P = Z^T + conj(Z), Hermitian exactly."""
        return galerkin_product(self.Ps, self.Pt, L, chunk)


def galerkin_product(Ps, Pt, L, chunk: int = 200_000) -> sp.csr_matrix:
    """(Ps Pt)^T L (Ps Pt) for real Ps (V, n), Pt (n, k) and Hermitian L (V, V):
    Subspace.galerkin (see there)."""
    L = sp.csr_matrix(L)
    if not L.has_sorted_indices:
        L = L.sorted_indices()
    V = L.shape[0]
    Ps = sp.csr_matrix(Ps)
    ip, ind, dat = L.indptr, L.indices, L.data
    Y = None
    for s in range(0, V, chunk):
        t = min(s + chunk, V)
        a, b = int(ip[s]), int(ip[t])
        r = np.repeat(np.arange(s, t, dtype=ind.dtype), np.diff(ip[s:t + 1]))
        ci = ind[a:b]
        up = ci >= r
        x = dat[a:b][up]
        on = ci[up] == r[up]
        x[on] = x[on] / 2                                     # the diagonal, half in U', half in U'^H
        cnt = np.bincount(r[up] - s, minlength=t - s)
        cu = ci[up]
        hi = int(cu.max()) + 1 if len(cu) else t          # U' reaches columns s..hi-1 only (so
        U = sp.csr_matrix((x, cu - s, np.r_[0, np.cumsum(cnt)]), shape=(t - s, hi - s))
        del r, ci, up, x, on, cu
        blk = (U @ Ps[s:hi]).T @ Ps[s:t]                      # only those rows of Ps are made
        #                                                       complex): (Ps[e]^T U'[e] Ps)^T
        del U
        Y = blk if Y is None else Y + blk
        del blk
    if Y is None:
        return sp.csr_matrix((Pt.shape[1], Pt.shape[1]), dtype=complex)
    Z = (Pt.T.tocsr() @ Y.tocsr() @ Pt).tocsr()
    del Y
    return (Z.T + Z.conj()).tocsr()


#: up to this many constrained vertices Reduced keeps A~^-1 of their columns
#: (one back-substitution each, once per constraint set); beyond, solve() does
#: one back-substitution per call instead
Y_MAX_COLUMNS = 256
class Reduced:
    """One step's reduced system for one constraint set.

    sub : Subspace; Ac : P^T L P of the step (per graph); L : the step's matrix
    (V, V); K : (m,) fixed vertices; Phi : iterative.local_responses of K; spring : (V,)
    spring weights (0 where none) added to L; cols : subspace columns used.

    solve(b, dK) -> (V,) displacement minimizing d^H (L+S) d - 2 Re(b^H d) over
    d = P~ a + Phi dK;  coarse(r) -> P~ A~^-1 P~^H r (the PCG coarse correction).
    """

    def __init__(self, sub: Subspace, Ac, L, K, Phi, spring, cols, rows=None, base=None,
                 solved=None):
        self.sub, self.K, self.Phi = sub, K, Phi
        self.cols = cols
        self.PhiH = Phi.conj().T.tocsr()
        Pt = sub.Pt[:, cols].tocsr()
        self._Pt, self._PtT = Pt, Pt.T.tocsr()
        self.PK = (sub.Ps[K] @ Pt).tocsr()
        self.PKT = self.PK.T.tocsr()
        sv = np.nonzero(spring)[0]
        Ls = L + sp.diags(spring) if len(sv) else L
        LPhi = (Ls @ Phi).tocsc()
        C = (self._PtT @ (sub.PsT @ LPhi)).tocsr()              # P^T L Phi
        D = (self.PhiH @ LPhi).toarray()                        # Phi^H L Phi
        self._C, self._D = C, D
        # the anchor springs B holds that A~ has not (pieces held by constraints)
        removed = None
        from . import subspace_base as W
        if base is not None:
            av = base.anchors
            on = np.ones(len(av), bool) if solved is None else np.asarray(solved)[av]
            removed = av[on & (np.asarray(spring)[av] != base.weight)]
            rank = 2 * len(K) + len(removed)
            sa = np.asarray(spring)[av]
            # (springs off the anchors, or of another weight: the per-set factor)
            if len(K) > Y_MAX_COLUMNS or rank > W.WOODBURY_MAX_RANK or len(sv) > np.count_nonzero(sa) \
                    or rank > W.WOODBURY_MAX_FRACTION * len(cols) \
                    or np.any((sa != 0) & (sa != base.weight)):
                base = None
        if base is not None:
            # A~ = B + U W U^H: U = [P_K^T, P^T L Phi, P_X^T] (X: the removed anchors),
            # W = [[D, -I, 0], [-I, 0, 0], [0, 0, -s I]], W^-1 = [[0, -I, 0], [-I, -D, 0], [0, 0, -I/s]]
            m, q = len(K), len(removed)
            PX = (sub.Ps[removed] @ Pt).tocsr()
            U = sp.hstack([self.PKT, C, PX.T]).tocsc()
            Winv = np.zeros((2 * m + q, 2 * m + q), complex)
            Winv[:m, m:2 * m] = -np.eye(m)
            Winv[m:2 * m, :m] = -np.eye(m)
            Winv[m:2 * m, m:2 * m] = -D
            Winv[2 * m:, 2 * m:] = -np.eye(q) / base.weight
            Wm = np.zeros_like(Winv)
            Wm[:m, :m] = D
            Wm[:m, m:2 * m] = -np.eye(m)
            Wm[m:2 * m, :m] = -np.eye(m)
            Wm[2 * m:, 2 * m:] = -base.weight * np.eye(q)
            self.lu = W.Woodbury(base, cols, U, Wm, Winv)
            if not self.lu.ok:
                base = None
        if base is not None:
            # A~^-1 (P^T L Phi - P_K^T D) = A~^-1 U E, E = [-D; I; 0]
            self.Y = None
            if m:
                E = np.zeros((2 * m + q, m), complex)
                E[:m] = -D
                E[m:2 * m] = np.eye(m)
                self.Y = self.lu.correct(self.lu.Z @ E)
        if base is None:
            A = Ac[cols][:, cols]
            if len(sv):                                           # springs: P^T S P (few rows)
                PS = (sub.Ps[sv] @ Pt).tocsr()
                A = A + PS.T @ sp.diags(spring[sv]) @ PS
            CPK = (C @ self.PK).tocsr()
            A = A - CPK - CPK.conj().T + self.PKT @ sp.csr_matrix(D) @ self.PK
            self.lu = _factor(A, getattr(sub, "nd", False))       # P~^H (L + S) P~
            # the constrained vertices' response A~^-1 (P^T L Phi - P_K^T D): kept as a dense
            # (columns, m) block for a few constraints; for many (a plane of pins: m ~ 1000s)
            # its m back-substitutions cost far more than one per move, so then only
            # C and D are kept and solve() folds C dK - P_K^T D dK into its one solve
            self.Y = None
            if len(K) and len(K) <= Y_MAX_COLUMNS:
                self.Y = self.lu.solve(C.toarray() - self.PKT @ D)
        # general rows (Lagrange multipliers in the subspace): rows = (Gamma (V, r), ...)
        self.G = None
        if rows is not None and rows.shape[1]:
            Gr = self.project(rows)                              # P~^H Gamma (k, r)
            self.Zg = self.lu.solve(Gr)
            self.G = (rows, Gr, np.linalg.inv((Gr.conj().T @ self.Zg).real))

    def _lift_basis(self, a, fast=False):
        if fast and self.sub.fast:
            return _both32(self.sub.Ps32, self._Pt @ a)
        return _both(self.sub.Ps, self._Pt @ a)

    def lift(self, a, dK, fast=False):
        """P~ a + Phi dK (fast: the preview's float32 products on large graphs)."""
        return self._lift_basis(a, fast) + self.Phi @ (dK - self.PK @ a)

    def project(self, b, fast=False):
        """P~^H b for b (V,) or (V, r) (fast: float32 products, see lift)."""
        Ps = self.sub.PsT
        if fast and self.sub.fast and not sp.issparse(b):
            return self._PtT @ _both32(self.sub.PsT32, b) - self.PKT @ (self.PhiH @ b)
        if sp.issparse(b):
            b = sp.csc_matrix(b)
            y = (Ps @ b.real + 1j * (Ps @ b.imag)).toarray()
            return self._PtT @ y - self.PKT @ (self.PhiH @ b).toarray()
        return self._PtT @ _both(Ps, b) - self.PKT @ (self.PhiH @ b)

    def solve(self, b, dK, h=None, fast=False):
        """Reduced minimizer; with general rows Re(Gamma^H d) = h.  fast: the
        preview's float32 products on large graphs."""
        rhs = None
        a = np.zeros(self.lu.shape[0], complex)
        if len(dK) and self.Y is not None:
            a = -(self.Y @ dK)
        elif len(dK):
            rhs = -(self._C @ dK - self.PKT @ (self._D @ dK))
        if b is not None and np.any(b):
            pb = self.project(b, fast)
            rhs = pb if rhs is None else rhs + pb
        if rhs is not None:
            a = a + self.lu.solve(rhs)
        if self.G is not None:
            rows, Gr, Sinv = self.G
            d0 = self.lift(a, dK, fast)
            lam = Sinv @ (h - (rows.conj().T @ d0).real)
            a = a + self.Zg @ lam
        return self.lift(a, dK, fast)

    def coarse(self, r):
        """P~ (P~^H L P~)^-1 P~^H r: zero on K."""
        a = self.lu.solve(self.project(r))
        return self._lift_basis(a) - self.Phi @ (self.PK @ a)


class TrajectorySubspace(Subspace):
    """A basis that follows each trajectory's life: per individual, uniform
    quadratic B-splines in the plane index (spacing tau planes), complex
    coefficients (a translation of that individual varying smoothly in time).
    Unlike the space-time B-splines it needs no spatial frame, so entrances,
    exits, sparse planes and lone individuals cost it nothing; it has about
    V / tau + 2 N columns.  Stored as Ps = P (V, k), Pt = identity, so it
    serves wherever a Subspace does.
    """

    def __init__(self, graph, tau: float):
        g = graph
        V = g.V
        it, wt = _quadratic_bspline(g.vsample / tau)
        rows = np.repeat(np.arange(V), 3)
        keys = np.stack([np.repeat(g.vagent, 3), it.ravel()], 1)
        uk, col = unique_rows(keys)
        col = np.asarray(col).ravel()
        P = sp.csc_matrix((wt.ravel(), (rows, col)), shape=(V, len(uk)))
        nrm2 = np.asarray(P.multiply(P).sum(0)).ravel()
        keep = np.nonzero(nrm2 > 1e-12)[0]
        P = (P[:, keep] @ sp.diags(1 / np.sqrt(nrm2[keep]))).tocsr()
        k = P.shape[1]
        comp = np.zeros(len(uk), np.int64)
        comp[col] = g.component[rows]
        self.col_piece = comp[keep]
        self.Ps, self.PsT = P, P.T.tocsr()
        self.Pt = sp.identity(k, format="csr")
        self.PtT = self.Pt
        self.k, self.V = k, V
        self.nd = True
        self.fast = V >= PARALLEL_ABOVE
        if self.fast:
            self.Ps32 = self.Ps.astype(np.float32)
            self.PsT32 = self.PsT.astype(np.float32)


def similarity_columns(graph) -> tuple[sp.csr_matrix, np.ndarray]:
    """Per individual, the real fields x - cx and y - cy over its whole life (c: its
    mean position): with complex coefficients they add each trajectory's own
    rotation, scale and shear about its centre.  On real crowds the lowest modes
    of L_FF are exactly these: individuals in sparse planes (2-11 people) each
    turning or scaling as a whole at almost no energy (measured: eigenvalues
    1e-8 of a mean diagonal 5, fit by per-individual similarities to 0.08 %).
    Returns (Q (V, q) real with unit columns, the piece of each column)."""
    g = graph
    V = g.V
    cnt = np.bincount(g.vagent, minlength=g.N).astype(float)
    cx = np.bincount(g.vagent, g.pos.real, minlength=g.N) / np.maximum(cnt, 1)
    cy = np.bincount(g.vagent, g.pos.imag, minlength=g.N) / np.maximum(cnt, 1)
    dx = g.pos.real - cx[g.vagent]
    dy = g.pos.imag - cy[g.vagent]
    rows = np.r_[np.arange(V), np.arange(V)]
    cols = np.r_[2 * g.vagent, 2 * g.vagent + 1]
    Q = sp.csc_matrix((np.r_[dx, dy], (rows, cols)), shape=(V, 2 * g.N))
    nrm2 = np.asarray(Q.multiply(Q).sum(0)).ravel()
    scale = np.bincount(g.vagent, np.abs(g.pos) ** 2, minlength=g.N)
    keep = np.nonzero(nrm2 > 1e-12 * (1 + np.repeat(scale, 2)))[0]
    Q = (Q[:, keep] @ sp.diags(1 / np.sqrt(nrm2[keep]))).tocsr()
    piece = np.zeros(g.N, np.int64)
    piece[g.vagent] = g.component
    return Q, piece[keep // 2]


def augmented(sub: Subspace, Q: sp.spmatrix, q_piece: np.ndarray) -> Subspace:
    """`sub` with the columns Q (V, q) added: Ps' = [Ps | Q], Pt' = diag(Pt, I)."""
    out = object.__new__(type(sub))
    out.__dict__.update(sub.__dict__)
    q = Q.shape[1]
    out.Ps = sp.hstack([sub.Ps, Q]).tocsr()
    out.Pt = sp.block_diag([sub.Pt, sp.identity(q)]).tocsr()
    out.PsT, out.PtT = out.Ps.T.tocsr(), out.Pt.T.tocsr()
    out.col_piece = np.r_[sub.col_piece, q_piece]
    out.k = out.Pt.shape[1]
    if out.fast:
        out.Ps32 = out.Ps.astype(np.float32)
        out.PsT32 = out.PsT.astype(np.float32)
    return out


# The trajectory basis's knot spacing in planes (x11: tau 3 and 6 gave 1.32 and
# 1.35 % RMS, 31k and 20k columns).
TRAJECTORY_TAU = 6.0


def trajectory_basis(graph, tau: float | None = None) -> Subspace:
    """TrajectorySubspace (spacing `tau`, default TRAJECTORY_TAU) plus each
    individual's similarity columns: the banded strategy's optional preview
    basis (edit/banded.py PREVIEW = "trajectory")."""
    sub = TrajectorySubspace(graph, TRAJECTORY_TAU if tau is None else tau)
    return augmented(sub, *similarity_columns(graph))
