"""One cluster of the piece-by-piece Schur strategy (pieces.py): the pieces a
general row joins, their constraint rows, and per step Z = L_A^-1 Gamma with
the LU of the Schur complement (issue 17).

Z is held as its distinct columns (`ZStep`): a point's x and y rows are one
column L_A^-1 e_v times 1 and 1j, kept per problem by the PieceCache, so a new
set of one more point solves that point's column only, together with
whatever else its step solves (a step-2 right-hand side, a gesture's
responses: one multi-column back-substitution per piece).
"""
from __future__ import annotations

import threading
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lu_factor, lu_solve

from .diagnose import raise_conflict


class Cluster:
    """One cluster's prepared rows: pieces, its vertices, and per step
    (Z = L_A^-1 Gamma_c (n, r), the LU of the Schur complement).

    verts : (n,) its vertices (piece after piece); span : {piece: (start, stop)};
    rows : (r,) its rows' indices in the layout; m : rows that are constraints
    (the rest cancel anchor springs); K_at : (k,) cluster-local index of each of
    its point-constrained vertices; spring : (n,) bool anchors whose springs stay.
    """

    def __init__(self, cache, pieces, rows, cols, labels, n_points, spring_pieces):
        pr = cache.problem
        g = pr.graph
        a, b = pr.anchors
        self.pieces = list(pieces)
        self.verts = np.concatenate([cache.vertices(p) for p in self.pieces])
        n = len(self.verts)
        self.span, start = {}, 0
        for p in self.pieces:
            stop = start + cache.ptr[p + 1] - cache.ptr[p]
            self.span[p] = (start, stop)
            start = stop
        where = lambda v: self.span[int(g.component[v])][0] + cache.local[v]
        anc = []
        for p in self.pieces:
            if p not in spring_pieces:
                for v in sorted({int(a[p]), int(b[p])}):
                    anc += [(np.array([v]), np.array([1.0 + 0j])), (np.array([v]), np.array([1j]))]
        allc = list(cols) + anc
        self.rows, self.m = np.asarray(rows, np.int64), len(cols)
        r_i = np.concatenate([[where(u) for u in vv] for vv, _ in allc]).astype(np.int64) if allc else []
        r_j = np.concatenate([np.full(len(vv), j) for j, (vv, _) in enumerate(allc)]) if allc else []
        r_x = np.concatenate([cc for _, cc in allc]) if allc else []
        Gam = sp.csc_matrix((r_x, (r_i, r_j)), shape=(n, len(allc)))
        self.GamH = Gam.conj().T.tocsr()
        self.on = np.unique(self.GamH.indices)                           # the vertices Gamma touches
        self.spring = np.zeros(n, bool)
        for p in spring_pieces:
            self.spring[[where(int(a[p])), where(int(b[p]))]] = True
        self.K_at = np.array([where(int(vv[0])) for vv, _ in cols[:n_points:2]], np.int64)
        self.groups = np.concatenate([cache.groups(p) for p in self.pieces])
        fits = [cache.fit_of(p) for p in self.pieces]          # (a piece's fits touch only it)
        if len(fits) == 1:
            self.Gf, self.Y = fits[0]
        else:
            self.Gf = sp.block_diag([f[0] for f in fits], format="csr")
            self.Y = sp.block_diag([f[1] for f in fits], format="csr")
        fit = pr.fit
        self.x0 = fit.x0[self.groups]
        self.y0 = fit.y0[self.verts]
        self.steps = {}
        self._allc, self._Gam, self._labels, self._n_points = allc, Gam, labels, n_points
        self._n_anc = len(anc)
        self._lock = threading.Lock()
        self.step(cache, 1)             # (step 2 on its first use: its columns join that solve's)

    def step(self, cache, s, extra=None):
        """(Step s's Schur data, L_A^-1 extra), made on first use.

        Z = L_A^-1 Gamma is held as its distinct columns (`ZStep`): each point
        vertex's kept column L_A^-1 e_v (on its piece: its x and y rows are
        the same column times 1 and 1j) and one column per general row, so a
        new set of one more point solves that point's column only.  The
        columns not kept by the cache are solved together with extra's columns
        (n, k) (a step-2 right-hand side and the gesture's responses), one
        back-substitution per piece."""
        with self._lock:
            got = self.steps.get(s)
        if got is not None:
            return got, (None if extra is None else self.raw(cache, s, extra))
        g = cache.problem.graph
        allc, n = self._allc, len(self.verts)
        singles = sorted({int(vv[0]) for vv, _ in allc if len(vv) == 1})
        general = [j for j, (vv, _) in enumerate(allc) if len(vv) != 1]
        with cache.lock:
            kept = cache.columns[s]
            missing = [v for v in singles if v not in kept]
        k_extra = 0 if extra is None else extra.shape[1]
        B = np.zeros((n, k_extra + len(general) + len(missing)), complex)
        if k_extra:
            B[:, :k_extra] = extra
        for c, j in enumerate(general):
            vv, cc = allc[j]
            for p in {int(g.component[u]) for u in vv}:
                on = g.component[vv] == p
                np.add.at(B[:, k_extra + c], self.span[p][0] + cache.local[vv[on]], cc[on])
        for c, v in enumerate(missing):
            B[self.span[int(g.component[v])][0] + cache.local[v], k_extra + len(general) + c] = 1
        X = self.raw(cache, s, B) if B.shape[1] else B
        got = {}
        for c, v in enumerate(missing):
            i0, i1 = self.span[int(g.component[v])]
            got[v] = np.ascontiguousarray(X[i0:i1, k_extra + len(general) + c])
        for v, col in got.items():
            cache.keep_column(v, s, col)
        cols, where = [], {}
        for v in singles:
            where[v] = len(cols)
            cols.append((*self.span[int(g.component[v])], got[v] if v in got else cache.column(v, s)))
        cidx = np.zeros(len(allc), np.int64)
        f = np.ones(len(allc), complex)
        for j, (vv, cc) in enumerate(allc):
            if len(vv) == 1:
                cidx[j], f[j] = where[int(vv[0])], cc[0]
        for c, j in enumerate(general):
            cidx[j] = len(cols)
            cols.append((0, n, np.ascontiguousarray(X[:, k_extra + c])))
        Fm = np.zeros((len(cols), len(allc)), complex)      # Z = Zc Fm
        Fm[cidx, np.arange(len(allc))] = f
        Zc = np.zeros((n, len(cols)), complex, order="F")
        for c, (i0, i1, col) in enumerate(cols):
            Zc[i0:i1, c] = col
        on = self.on
        Km = ((self.GamH[:, on] @ Zc[on]) @ Fm).real
        Km = (Km + Km.T) / 2
        Km[self.m:, self.m:] -= np.eye(self._n_anc) / cache.sA[s]        # cancel the springs
        try:
            lu = lu_factor(Km, check_finite=True) if len(Km) else None
        except (np.linalg.LinAlgError, ValueError):
            raise_conflict(self._Gam.toarray()[:, :self.m], self._labels, self._n_points)
        with self._lock:
            st = self.steps.setdefault(s, ZStep(Zc, Fm, lu))
        return st, (None if extra is None else X[:, :k_extra])

    def raw(self, cache, s, B):
        """L_A^-1 B piece by piece (B (n,) or (n, k) on the cluster's vertices)."""
        X = np.zeros(B.shape, complex)
        for p in self.pieces:
            i0, i1 = self.span[p]
            if np.any(B[i0:i1]):
                X[i0:i1] = cache.factor(p, s).solve(np.ascontiguousarray(B[i0:i1]))
        return X

    def correct(self, st, y, e):
        """y + Z S^-1 e in place (y (n,) or (n, k), e (r,) or (r, k)): the Schur
        correction of step data st (`ZStep`)."""
        if st.lu is not None:
            y += st.Zc @ (st.Fm @ lu_solve(st.lu, e))
        return y

    def entries(self) -> int:
        """Complex entries held (both steps' Z columns)."""
        with self._lock:
            return sum(st.Zc.size for st in self.steps.values())

    def solve_step(self, cache, s, b, h, dK, tau, extra=None):
        """d on the cluster's vertices for step s: rhs b (n,), row values h (m,),
        point targets dK (k,) and the spring prior translation tau (n,); with
        extra (n, k), (d, L_A^-1 extra) from the same back-substitution."""
        rhs = b + cache.sA[s] * self.spring * tau if self.spring.any() else b
        cols = rhs[:, None] if extra is None else np.column_stack([rhs, extra])
        st, X = self.step(cache, s, cols)
        x = X[:, 0].copy()
        r = -(self.GamH @ x).real
        r[:self.m] += h
        self.correct(st, x, r)
        x[self.K_at] = dK                         # point constraints hold exactly
        return x if extra is None else (x, X[:, 1:])


class ZStep(NamedTuple):
    """One step of a Cluster: Z = L_A^-1 Gamma as its distinct columns and a map.

    Zc : (n, columns) complex, column-major; Fm : (columns, rows) complex,
    Z = Zc Fm; lu : the LU of the Schur complement Re(Gamma^H Z) (springs
    cancelled), or None without rows."""
    Zc: np.ndarray
    Fm: np.ndarray
    lu: object
