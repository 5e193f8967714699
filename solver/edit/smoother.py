"""The smoother of the iterative strategy's two-grid PCG (iterative.py): exact
solves of each individual's trajectory block of L_FF + S.

Laid end to end in individual-major order (each individual's vertices in time
order, `MotionGraph.agent_vertices`), the trajectory blocks form one banded
Hermitian matrix (bandwidth 2: the temporal features couple t-2..t+2), so
the whole smoother is one LAPACK banded Cholesky factorization (pbtrf,
scipy.linalg.cholesky_banded), O(V).  The band of L's trajectory blocks is
taken from L once per graph and step (kept on the Problem); a constraint set
only clears its constrained and unsolved vertices' rows (identity there, as
they are not unknowns) and adds the anchor springs, then factors.  A general
sparse LU of the same blocks (linsolve.Factored with MMD, used before) cost
1.4 of the 2.4 s of a new constraint set at 240k vertices.

A (numerically) singular block -- an individual alone in every plane it
crosses, whose trajectory only the temporal terms hold -- fails the factor
or its check; then, as linsolve.Factored does, the factor is of the matrix plus
MU times its (floored) diagonal, and PCG recovers the exact solution.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, cho_solve_banded, cholesky_banded

from ..linsolve import MU


def trajectory_band(problem, L):
    """(order, band, bw) of L's trajectory blocks: order (V,) the vertices
    individual-major, band (bw + 1, V) complex the upper band in LAPACK's
    storage (band[bw + i - j, j] = L[order[i], order[j]], i <= j), kept on the
    problem per step matrix (built once, under the problem's lock)."""
    with problem._lock:
        cache = problem.__dict__.setdefault("_trajectory_bands", {})
        step = 1 if L is problem.L1 else 2
        if step not in cache:
            cache[step] = _band(problem.graph, L)
        return cache[step]


def _band(g, L):
    order = np.asarray(g.agent_vertices, np.int64)
    pos = np.empty(g.V, np.int64)
    pos[order] = np.arange(g.V)
    L = L.tocsr()
    parts = []
    for r0 in range(0, g.V, 250_000):           # by row blocks: no nnz-long temporaries (1M: 0.6 GB)
        r1 = min(r0 + 250_000, g.V)
        a, b = L.indptr[r0], L.indptr[r1]
        rows = np.repeat(np.arange(r0, r1), np.diff(L.indptr[r0:r1 + 1]))
        cols = L.indices[a:b]
        keep = g.vagent[rows] == g.vagent[cols]
        pi, pj, val = pos[rows[keep]], pos[cols[keep]], L.data[a:b][keep]
        up = pi <= pj
        parts.append((pi[up], pj[up], val[up]))
        del rows, cols, keep, pi, pj, val, up
    pi, pj, val = (np.concatenate([q[k] for q in parts]) for k in range(3))
    del parts
    bw = int((pj - pi).max()) if len(pi) else 0
    band = np.zeros((bw + 1, g.V), complex)
    band[bw + pi - pj, pj] = val
    return order, band, bw


def band_matvec(band, bw, x):
    """A x for the Hermitian matrix whose upper band is `band` (LAPACK storage)."""
    y = band[bw] * x
    for d in range(1, bw + 1):
        a = band[bw - d, d:]                       # entries (p, p + d)
        y[:-d] += a * x[d:]
        y[d:] += np.conj(a) * x[:-d]
    return y


# A constraint set factors anew at most this many individuals' blocks (the
# others are the per-graph factor's); beyond, the whole band is factored.
PATCH_MAX_BLOCKS = 2000


def trajectory_factor(problem, L):
    """(the banded Cholesky factor of L's trajectory blocks, each individual's first
    position in the band order (N + 1,)), or None where a block is (numerically)
    singular: kept on the problem per step matrix.  A constraint set then
    refactors only its individuals' blocks (at 1M vertices the whole factor and
    its check cost 0.5 s per step and set)."""
    order, band0, bw = trajectory_band(problem, L)
    with problem._lock:
        cache = problem.__dict__.setdefault("_trajectory_factors", {})
        step = 1 if L is problem.L1 else 2
        if step not in cache:
            ag = problem.graph.vagent[order]
            starts = np.r_[0, np.nonzero(np.diff(ag))[0] + 1, len(order)]
            probe = object.__new__(TrajectorySmoother)
            probe.bw = bw
            cb = probe._factor(band0)
            cache[step] = None if cb is None else (cb, starts)
        return cache[step]


class TrajectorySmoother:
    """Exact solves of the trajectory blocks of L_FF + diag(sw) (identity on the
    vertices that are not free): `_direct(r)`, as linsolve.Factored's.

    problem : Problem; L : its step matrix; free : (V,) bool; sw : (V,) spring
    weights (0 where none)."""

    def __init__(self, problem, L, free, sw):
        order, band0, bw = trajectory_band(problem, L)
        self.order, self.bw = order, bw
        fixed = ~np.asarray(free, bool)[order]
        swo = np.asarray(sw, float)[order]
        self.regularized = False
        self.cb = self._patched(problem, L, band0, fixed, swo)
        if self.cb is not None:
            return
        band = band0.copy()
        band[:, fixed] = 0                            # columns of the fixed ...
        for d in range(1, bw + 1):                    # ... and their rows (p, p + d)
            band[bw - d, d:][fixed[:-d]] = 0
        band[bw, fixed] = 1.0
        band[bw, ~fixed] += np.asarray(sw, float)[order][~fixed]
        self.regularized = False
        self.cb = self._factor(band)
        if self.cb is None:
            dg = band[bw].real
            scale = dg.mean() if dg.size and dg.mean() > 0 else 1.0
            band[bw] += MU * np.maximum(dg, 1e-3 * scale)
            self.regularized = True
            self.cb = cholesky_banded(band, lower=False, check_finite=False)

    def _patched(self, problem, L, band0, fixed, swo):
        """The factor of the per-graph band (trajectory_factor) with the blocks of
        the individuals this set changes (a fixed vertex or a spring) factored
        anew; None where the per-graph factor is regularized or too many change.
        The blocks do not couple, so a block's factor is the band factor's slice."""
        base = trajectory_factor(problem, L)
        if base is None:
            return None
        cb0, starts = base
        bw = self.bw
        touched = np.nonzero(fixed | (swo != 0))[0]
        blk = np.unique(np.searchsorted(starts, touched, side="right") - 1)
        if len(blk) > PATCH_MAX_BLOCKS:
            return None
        cb = cb0.copy()
        for b in blk:
            s, e = int(starts[b]), int(starts[b + 1])
            band = band0[:, s:e].copy()
            fx = fixed[s:e]
            band[:, fx] = 0
            for d in range(1, bw + 1):
                band[bw - d, d:][fx[:-d]] = 0
            band[bw, fx] = 1.0
            band[bw, ~fx] += swo[s:e][~fx]
            f = self._factor(band)
            if f is None:
                return None
            cb[:, s:e] = f
        return cb

    def _factor(self, band):
        """The banded Cholesky factor, or None if it fails or its solve is off
        (a numerically singular block), checked as linsolve.Factored checks."""
        try:
            cb = cholesky_banded(band, lower=False, check_finite=False)
        except LinAlgError:
            return None
        x = np.random.default_rng(0).standard_normal(band.shape[1]) + 0j
        y = cho_solve_banded((cb, False), band_matvec(band, self.bw, x), check_finite=False)
        err = np.linalg.norm(y - x) / max(np.linalg.norm(x), 1e-300)
        return cb if np.isfinite(err) and err < 1e-6 else None

    def _direct(self, r):
        x = np.empty(len(r), complex)
        x[self.order] = cho_solve_banded((self.cb, False), np.asarray(r, complex)[self.order],
                                         check_finite=False)
        return x
