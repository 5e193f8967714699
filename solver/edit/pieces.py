"""The Schur strategy piece by piece: large graphs made of many connected pieces
(real crowds where people come and go, issue 17).

The energies of §4 couple only vertices of one connected piece: L1 (Eq. 4) and
L2 (Eq. 9) are block-diagonal by piece, the anchor springs of direct.py are
diagonal, and the Eq. 8 fits are per triangle, inside a plane of one piece.
So the KKT system of a constraint set splits into *clusters*: the pieces a
general row joins (most clusters are one piece).  Each cluster c is solved
on its own, with per-piece factors of L_A = L + sA S (direct.py's anchors):

    step 1 (Eq. 4):  x1 = L_A^-1 (b1 + sA S tau)
                     (Gamma_c^H L_A^-1 Gamma_c) lambda1 = h_c - Re(Gamma_c^H x1)
                     d1 = x1 + Z1 lambda1,   Z1 = L_A^-1 Gamma_c
    fits   (Eq. 8):  r = the rigid fit of each triangle of c to z + d1
    step 2 (Eq. 9, 10):  the same with L2 and b2 = B^H ((r - 1) e) / l2

the exact answer of the whole graph (the same as direct.py's, which factors
the whole graph at once).  A drag move changes the targets of one cluster:
the others keep their answer, cached on the problem by their rows and values,
and the moved cluster costs back-substitutions on its own pieces only.  A new
constraint set keeps each vertex's column L_A^-1 e_v (on its piece) and each
unchanged cluster's Schur complement, so it solves only what is new, in one
multi-column back-substitution per piece and step.

One big piece (a crowd that never empties, issue 17): a piece of more than
BLOCK_ABOVE vertices is factored by dense blocks of planes (blockfactor.py),
and a cluster of more than PREVIEW_ABOVE previews a drag (gesture.py) whose
responses are solved with the exact answer the drag starts from; that answer
(the base) and the gesture are kept per problem, so the first move, and a
move on a Prepared made later (or in a worker: Session.drag_ahead), solves
nothing.  Measured (100 892-vertex piece, loaded 2-core machine, CPU): new
41-point set 1.48 s -> 0.79 s, first move 0.77 s -> 12 ms, exact after
release 0.2 -> 0.54 s (the next gesture prepared with it), the first set on
the piece (its factors) 37 s -> 6.9 s.

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> from solver.edit import Constraints, Problem, direct
>>> g = MotionGraph(two_rows()); p = Problem(g)
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(9, "drag", g.pos[9] + 1)
>>> prep = prepare(p, c)
>>> sol, ref = prep.solve(prep.targets(c)), direct.DirectPrepared(p, c, prep.layout)
>>> bool(abs(sol.d - ref.solve(ref.targets(c)).d).max() < 1e-9), prep.mode
(True, 'schur')
"""
from __future__ import annotations

import threading
import time
import weakref
from collections import OrderedDict

import numpy as np
import scipy.sparse as sp

from ..errors import Cancelled, StvizError
from ..linsolve import Factored
from .blockfactor import BlockFactor
from .cluster import Cluster
from .gesture import Gesture
from .prepared import Prepared, Solution, layout_for
from .problem import spring_scale

# Kept per problem, the oldest dropped first: columns L_A^-1 e_v per step (each
# on its own piece), solved clusters (structure and values -> both steps'
# answers) and prepared clusters (their Z, both steps), each at most this many
# and within this many complex entries (16 bytes each: 256 MB a budget; a
# cluster that is a whole 100k-vertex crowd has Z of 100k x 90 a step).
KEEP_COLUMNS = 512
KEEP_SOLUTIONS = 64
KEEP_CLUSTERS = 64
KEEP_ENTRIES = 16_000_000
# Gestures kept per problem (gesture.py; about ten complex vectors of the cluster
# each), and as many clusters' last exact answers (their bases).
KEEP_GESTURES = 4
# A cluster of more vertices than this previews a drag (gesture.py) instead of
# solving exactly at every move (the 11 465-vertex pieces of real-structured
# x17 solve exactly in 11 ms of CPU a move; a 100k-vertex piece took 0.59 s).
PREVIEW_ABOVE = 30000
# Pieces whose planes hold at most this many vertices are factored in time order.
BAND_PLANE = 200
# Such a piece of more vertices than this is factored by blocks of planes
# (blockfactor.py: dense Cholesky blocks, BLAS-3 solves of many columns at once).
BLOCK_ABOVE = 20000

_CACHES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_CACHES_LOCK = threading.Lock()


def time_band(graph, vs):
    """A fill-reducing order of the piece `vs` (sorted vertices) when its planes are
    small: plane after plane (the front holds about two planes, banded.py; on
    real-structured pieces less fill than nested dissection and MMD, and the
    fastest factorization: 0.33 s against 0.79 s and 0.35 s, 9.7k vertices);
    None (Factored's own ordering) when a plane holds more than BAND_PLANE."""
    n = np.bincount(graph.vsample[vs])
    if not len(n) or n.max() > BAND_PLANE:
        return None
    return np.lexsort((graph.vagent[vs], graph.vsample[vs])).astype(np.int64)


def cache_of(problem) -> "PieceCache":
    """The problem's per-piece factors, kept columns and solved clusters (made once)."""
    with _CACHES_LOCK:
        c = _CACHES.get(problem)
        if c is None:
            c = _CACHES[problem] = PieceCache(problem)
        return c


def kept_keys(problem):
    """(the keys of the solved clusters, the keys of the gestures) the problem's
    piece cache holds now, as frozensets; None when it has none (nothing is
    built).  A move that adds neither solved nothing and made no gesture."""
    with _CACHES_LOCK:
        c = _CACHES.get(problem)
    if c is None:
        return None
    with c.lock:
        return frozenset(c.solutions), frozenset(c.gestures)


def _put(d: OrderedDict, key, value, cap: int, size):
    """d[key] = value as the newest; the oldest dropped past `cap` items or past
    KEEP_ENTRIES of size(item) (the newest always stays)."""
    d.pop(key, None)
    d[key] = value
    total = sum(size(x) for x in d.values())
    while len(d) > 1 and (len(d) > cap or total > KEEP_ENTRIES):
        total -= size(d.popitem(last=False)[1])


class PieceCache:
    """Per-piece parts of one Problem, built on first use (its dicts under one
    lock, held for look-ups only; a piece's factor under a lock of its own).

    order, ptr : the vertices of piece p are order[ptr[p]:ptr[p+1]] (sorted);
    local : (V,) each vertex's index within its piece; sA : {step: spring stiffness};
    rest : the Eq. 8 fits of the original (zero displacement), per triangle group;
    group_ptr, group_order : the fit groups of each piece, likewise.
    """

    def __init__(self, problem):
        g = problem.graph
        self._problem = weakref.ref(problem)      # (held weakly: the cache must not keep it alive)
        comp = g.component
        self.order = np.argsort(comp, kind="stable")
        self.ptr = np.searchsorted(comp[self.order], np.arange(g.n_components + 1))
        self.local = np.empty(g.V, np.int64)
        self.local[self.order] = np.arange(g.V) - self.ptr[comp[self.order]]
        self.sA = {s: spring_scale(L) for s, L in problem.steps()}
        fit = problem.fit
        Gf = fit.Gf
        first = Gf.indices[Gf.indptr[:-1]] if Gf.shape[0] else np.zeros(0, np.int64)
        gp = comp[first]
        self.group_order = np.argsort(gp, kind="stable")
        self.group_ptr = np.searchsorted(gp[self.group_order], np.arange(g.n_components + 1))
        self.rest = fit.rotations(np.zeros(g.V, complex), displacement=True)
        self.lock = threading.Lock()
        self.factors = {}                                   # (piece, step) -> its factor
        self.matrices = {}                                  # (piece, step) -> L on the piece
        self.fits = {}                                      # piece -> its (Gf, Y)
        self._making = {}                                   # (piece, step) -> its lock
        self.columns = {s: OrderedDict() for s, _ in problem.steps()}
        self.solutions = OrderedDict()
        self.clusters = OrderedDict()
        self.gestures = OrderedDict()                      # (cluster key, base values key, point) -> Gesture
        self.bases = OrderedDict()                         # cluster key -> its last exact answer

    @property
    def problem(self):
        return self._problem()

    def vertices(self, p: int) -> np.ndarray:
        return self.order[self.ptr[p]:self.ptr[p + 1]]

    def groups(self, p: int) -> np.ndarray:
        return self.group_order[self.group_ptr[p]:self.group_ptr[p + 1]]

    def matrix(self, p: int, s: int):
        """L of step s on piece p (piece-local, CSR; kept)."""
        with self.lock:
            L = self.matrices.get((p, s))
        if L is None:
            vs = self.vertices(p)
            L = self.problem.matrix(s)[vs][:, vs].tocsr()
            with self.lock:
                L = self.matrices.setdefault((p, s), L)
        return L

    def fit_of(self, p: int):
        """(Gf, Y) of the Eq. 8 fits restricted to piece p: its fit groups x its
        vertices and back (CSR; kept)."""
        with self.lock:
            got = self.fits.get(p)
        if got is None:
            fit, vs, gr = self.problem.fit, self.vertices(p), self.groups(p)
            got = (fit.Gf[gr][:, vs].tocsr(), fit.Y[vs][:, gr].tocsr())
            with self.lock:
                got = self.fits.setdefault(p, got)
        return got

    def factor(self, p: int, s: int):
        """The factor of L_A of piece p, step s: L + sA on the piece's two anchors
        (blockfactor.BlockFactor in time order for a piece of more than
        BLOCK_ABOVE vertices with small planes, else linsolve.Factored).
        (Made under the piece's own lock: a thread needing another piece, or
        only kept values, does not wait for it.)"""
        with self.lock:
            f = self.factors.get((p, s))
            if f is not None:
                return f
            one = self._making.setdefault((p, s), threading.Lock())
        with one:
            with self.lock:
                f = self.factors.get((p, s))
                other = self.factors.get((p, 3 - s))
            if f is None:
                pr = self.problem
                vs = self.vertices(p)
                L = self.matrix(p, s)
                a, b = pr.anchors
                anchor = np.zeros(len(vs))
                anchor[self.local[[a[p], b[p]]]] = 1
                perm = other.perm if other is not None else time_band(pr.graph, vs)
                M = (L + sp.diags(self.sA[s] * anchor)).tocsc()
                if perm is not None and len(vs) > BLOCK_ABOVE:
                    f = BlockFactor.of(M, perm)
                if f is None:
                    f = Factored(M, perm=perm)
                with self.lock:
                    self.factors[(p, s)] = f
            return f

    def column(self, v: int, s: int) -> np.ndarray:
        """L_A^-1 e_v on v's piece (piece-local), solved once and kept."""
        return self.columns_of([v], s)[0]

    def keep_column(self, v: int, s: int, col: np.ndarray) -> None:
        """Keep column(v, s) = col (the oldest dropped past KEEP_COLUMNS or KEEP_ENTRIES)."""
        with self.lock:
            _put(self.columns[s], int(v), col, KEEP_COLUMNS, len)

    def columns_of(self, vs, s: int) -> list:
        """column(v, s) of each v in vs: those not kept solved together, piece
        by piece (one multi-column back-substitution each), and kept."""
        out = [None] * len(vs)
        todo = {}
        with self.lock:
            kept = self.columns[s]
            for i, v in enumerate(vs):
                col = kept.get(int(v))
                if col is not None:
                    kept.move_to_end(int(v))
                    out[i] = col
                else:
                    todo.setdefault(int(self.problem.graph.component[v]), []).append(i)
        for p, idx in todo.items():
            verts = sorted({int(vs[i]) for i in idx})
            E = np.zeros((self.ptr[p + 1] - self.ptr[p], len(verts)), complex)
            E[self.local[verts], np.arange(len(verts))] = 1
            X = self.factor(p, s).solve(E)
            got = {v: np.ascontiguousarray(X[:, j]) for j, v in enumerate(verts)}
            for v, col in got.items():
                self.keep_column(v, s, col)
            for i in idx:
                out[i] = got[int(vs[i])]
        return out


class PiecewisePrepared(Prepared):
    """direct.py's Schur complements, cluster by cluster (see the module)."""
    mode = "schur"
    previews = True           # solve(preview=True) may answer by gesture.py's preview

    def __init__(self, problem, constraints, layout):
        super().__init__(problem, constraints, layout)
        g = problem.graph
        cache = self.cache = cache_of(problem)
        lay = layout
        comp = g.component
        solved = [int(p) for p in np.nonzero(lay.solve)[0]]
        # clusters: the solved pieces joined by general rows (union-find)
        parent = {p: p for p in solved}

        def root(p):
            while parent[p] != p:
                parent[p] = parent[parent[p]]
                p = parent[p]
            return p
        for vv, _ in lay.general_cols:
            ps = sorted({int(comp[u]) for u in vv})
            for q in ps[1:]:
                parent[root(q)] = root(ps[0])
        members = {}
        for p in solved:
            members.setdefault(root(p), []).append(p)
        row_of = {}                                        # piece -> its rows
        for j, (vv, _) in enumerate(lay.cols):
            row_of.setdefault(int(comp[vv[0]]), []).append(j)
        self.spring_pieces = {p for p in solved if lay.nfixed[p] < 2}
        kinds = constraints.kinds()
        self._drag = {}           # cluster key -> the index of its one dragged point (if one)
        self.clusters = []
        for ps in members.values():
            ps = sorted(ps)
            rows = sorted(j for p in ps for j in row_of.get(p, []))
            pts = [j for j in rows if j < lay.n_points]
            gen = [j for j in rows if j >= lay.n_points]
            cols = [lay.cols[j] for j in pts + gen]
            springs = sorted(p for p in ps if p in self.spring_pieces)
            key = (tuple(ps), tuple(springs),
                   tuple((lay.cols[j][0].tobytes(), lay.cols[j][1].tobytes()) for j in pts + gen))
            with cache.lock:
                cl = cache.clusters.get(key)
            if cl is None:
                cl = Cluster(cache, ps, pts + gen, cols, [lay.labels[j] for j in pts + gen],
                             len(pts), set(springs))
            with cache.lock:
                _put(cache.clusters, key, cl, KEEP_CLUSTERS, Cluster.entries)
            kpos = np.searchsorted(lay.K, [int(lay.cols[j][0][0]) for j in pts[::2]]).astype(np.int64)
            self.clusters.append((key, cl, kpos))
            drags = [i for i, j in enumerate(pts[::2]) if kinds.get(int(lay.cols[j][0][0])) == "drag"]
            if len(drags) == 1:
                self._drag[key] = drags[0]

    def _values(self, key, cl, kpos, targets, spring):
        """(the cache key of cluster `cl`'s answer: its structure and values, h, dK, tau)."""
        h = targets.h[cl.rows]
        dK = targets.dK[kpos]
        tau = targets.prior_translation(self.problem.graph, spring)[cl.verts] if cl.spring.any() \
            else np.zeros(len(cl.verts), complex)
        return (key, h.tobytes(), dK.tobytes(), tau[cl.spring].tobytes()), h, dK, tau

    def _solve_cluster(self, key, cl, vkey, h, dK, tau):
        """(d1, d, r) of one cluster: both steps on its pieces (kept per problem).
        A cluster that previews (gestures_on) with one dragged point also gets
        that point's Gesture around this answer, its step-2 responses solved in
        the same back-substitution as step 2 (kept per problem), so the drag's
        first move costs no solve."""
        pr, cache = self.problem, self.cache
        q = self._drag.get(key)
        if q is not None and not (pr.scale_compensation and self.gestures_on(cl)):
            q = None
        with cache.lock:
            got = cache.solutions.get(vkey)
            if got is not None:
                cache.solutions.move_to_end(vkey)
            have = q is None or (key, vkey, q) in cache.gestures
        if got is not None:
            if not have:                      # (solved before as a pin, say: its gesture now)
                ge = Gesture(cache, cl, (got[0], got[1], dK), q)
                with cache.lock:
                    _put(cache.gestures, (key, vkey, q), ge, KEEP_GESTURES, lambda x: 1)
            return got
        b1 = pr.rhs(1)[cl.verts]
        d1 = cl.solve_step(cache, 1, b1, h, dK, tau)                # step 1, Eq. 4
        r = None
        d = d1
        if pr.scale_compensation:
            x = cl.Gf @ d1 + cl.x0                                   # Eq. 8 on G'
            ax = np.abs(x)
            ok = ax > 1e-300
            r = np.where(ok, x / np.where(ok, ax, 1), 1.0)
            b2 = cl.Y @ r - cl.y0                                    # Eq. 10: (r - 1)(u - v)
            if pr.b_extra[2] is not None:
                b2 = b2 + pr.b_extra[2][cl.verts]
            if q is None:
                d = cl.solve_step(cache, 2, b2, h, dK, tau)          # step 2, Eq. 9
            else:
                W, U, x0, Yd = Gesture.responses(cache, cl, d1, q)
                d, raw = cl.solve_step(cache, 2, b2, h, dK, tau, extra=Yd)
                ge = Gesture(cache, cl, (d1, d, dK), q, pre=(W, U, x0, Yd, raw))
                with cache.lock:
                    _put(cache.gestures, (key, vkey, q), ge, KEEP_GESTURES, lambda x: 1)
        got = (d1, d, r)
        with cache.lock:
            _put(cache.solutions, vkey, got, KEEP_SOLUTIONS,
                 lambda x: sum(len(a) for a in x if a is not None))
        return got

    @staticmethod
    def gestures_on(cl) -> bool:
        """Cluster `cl` previews a drag (gesture.py): more than PREVIEW_ABOVE
        vertices, point constraints only, no springs."""
        return len(cl.verts) > PREVIEW_ABOVE and not cl.spring.any() and cl.m == 2 * len(cl.K_at)

    def _preview_cluster(self, key, cl, vkey, dK):
        """(d1, d, r) of gesture.py's preview of cluster `cl`, or None where it does
        not apply (small, general rows or springs, no exact answer yet, or more
        than one point moved since)."""
        if not self.gestures_on(cl):
            return None
        with self.cache.lock:     # (any Prepared's: a drag prepared ahead in a worker, say)
            base = self.cache.bases.get(key)
        if base is None or base[0] == vkey:
            return None
        moved = np.nonzero(dK != base[1])[0]
        if len(moved) != 1:
            return None
        q = int(moved[0])
        gkey = (key, base[0], q)
        cache = self.cache
        with cache.lock:
            ge = cache.gestures.get(gkey)
            if ge is not None:
                cache.gestures.move_to_end(gkey)
        if ge is None:
            ge = Gesture(cache, cl, (base[2], base[3], base[1]), q)
            with cache.lock:
                _put(cache.gestures, gkey, ge, KEEP_GESTURES, lambda x: 1)
        return ge.preview(dK)

    def solve(self, targets, preview=False, warm=None, callback=None) -> Solution:
        """Both steps, cluster by cluster (a cluster whose rows and values were
        solved before, on this problem, is not solved again, and the last answer
        assembled here is rewritten only where a cluster's values changed).
        Exact, but with preview=True a cluster of more than PREVIEW_ABOVE
        vertices whose only change since its last exact answer is one point's
        target gets gesture.py's preview (info["preview"] True then; warm is
        ignored; see Prepared.solve)."""
        pr, g = self.problem, self.problem.graph
        t = time.perf_counter()
        spring = np.zeros(g.V, bool)
        a, b = pr.anchors
        for p in self.spring_pieces:
            spring[[a[p], b[p]]] = True
        sc = pr.scale_compensation
        vals = [self._values(key, cl, kpos, targets, spring) for key, cl, kpos in self.clusters]
        with self._lock:
            last = getattr(self, "_last", None)
        if last is None:
            d1 = np.zeros(g.V, complex)
            d = np.zeros(g.V, complex) if sc else d1
            r = self.cache.rest.copy() if sc else None
            old = [None] * len(vals)
        else:
            old, d1, d, r = last[0], last[1].copy(), last[2].copy() if sc else None, \
                last[3].copy() if sc else None
            d = d if sc else d1
        keys, previewed = [], False
        for (key, cl, kpos), (vkey, h, dK, tau), was in zip(self.clusters, vals, old):
            got = self._preview_cluster(key, cl, vkey, dK) if preview and sc else None
            keys.append(vkey if got is None else ("preview",) + vkey)
            if keys[-1] == was:
                continue
            if got is None:
                got = self._solve_cluster(key, cl, vkey, h, dK, tau)
                if self.gestures_on(cl):
                    with self.cache.lock:      # (values key, dK, d1, d)
                        _put(self.cache.bases, key, (vkey, dK, got[0], got[1]), KEEP_GESTURES, lambda x: 1)
            previewed |= keys[-1][0] == "preview"
            c1, c2, cr = got
            d1[cl.verts] = c1
            if sc:
                d[cl.verts] = c2
                r[cl.groups] = cr
        targets.finish(g, self.layout, d1)                   # translated pieces move rigidly
        if d is not d1:
            targets.finish(g, self.layout, d)
        with self._lock:          # the next solve copies these (a Solution is not written to)
            self._last = (keys, d1, d if sc else None, r)
        if not np.all(np.isfinite(d)):
            raise StvizError("the constraints give no finite solution: "
                             + "; ".join(sorted(set(self.layout.labels))[:3] or ["(none)"]))
        info = {"step1_s": time.perf_counter() - t, "preview": previewed}
        if not previewed:
            info["converged"] = True
        if not preview and callback is not None and callback(0, 0.0):
            raise Cancelled("the exact solve was cancelled")
        return Solution(d1, d, r, info)


def prepare(problem, constraints, layout=None) -> PiecewisePrepared:
    """Factor `constraints`' structure on `problem` cluster by cluster.
    (layout: `prepared.layout_for(problem, constraints)` if already made.)"""
    return PiecewisePrepared(problem, constraints, layout or layout_for(problem, constraints))
