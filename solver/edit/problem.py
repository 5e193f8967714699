"""The energies of §4 on one graph, built once per graph (the "precompute" half).

Step 1 (§4.1, Eq. 4): E1 = E_S + alpha E_T + beta E_ST.
Step 2 (§4.2, Eq. 9):  E2 = E_SC + alpha' E_T + beta' E_ST, with E_SC (Eq. 10)
measuring each spatial edge against a rigid fit (Eq. 8) of the original
triangle to step 1's result.

Both are quadratic forms in the displacement d = z' - z (complex, one per
vertex): E = d^H L d - 2 Re(d^H b) + const, so L1 and L2 are (V, V) complex
Hermitian PSD sparse matrices of one shared pattern.  E_T, E_ST and E_SC are
divided by l^2, the mean |uv|^2 + |vw|^2 of the spatial features, so every
weight is dimensionless like E_S.

A Problem never changes after it is built; the pieces only some strategies need
(the anchor-spring factorization of the direct strategy, the B-spline subspace
of the iterative one) are built on first use, once, under a lock, so threads
may share a Problem.

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> p = Problem(MotionGraph(two_rows()))
>>> p.L1.shape == (p.V, p.V), abs(p.energy(np.zeros(p.V, complex), 1)) < 1e-12
(True, True)
"""
from __future__ import annotations

import threading

import numpy as np
import scipy.sparse as sp

from ..errors import StvizError
from ..features import (RotationFit, feature_terms, g_length, spatial_features, spatiotemporal_features,
                        temporal_features)
from ..gram import gram_apply, gram_matrices
from ..graph_runs import trim_heap
from ..linsolve import Factored
from .. import subspace


#: graphs of at least this many vertices build their independent parts two at a
#: time (a worker thread: numpy lets go of the interpreter lock in its loops)
PARALLEL_VERTICES = 50_000


def _pool(V: int):
    """A one-worker thread pool for a graph of V vertices, or None below
    PARALLEL_VERTICES (or on one core)."""
    import os
    if V < PARALLEL_VERTICES or (os.cpu_count() or 1) < 2:
        return None
    from concurrent.futures import ThreadPoolExecutor
    return ThreadPoolExecutor(1)


class _Done:
    """fn(*args) already run, read as a future's result()."""

    def __init__(self, fn, *args):
        self._value = fn(*args)

    def result(self):
        return self._value


def _later(pool, fn, *args):
    """fn(*args) in the pool's worker, or now without one."""
    return pool.submit(fn, *args) if pool is not None else _Done(fn, *args)


def _l2(g, fS) -> float:
    """l^2: the mean |uv|^2 + |vw|^2 of the spatial features (spatial_features
    keeps them), else twice the graph's length scale squared; 1 if not positive."""
    if len(fS):
        p = g.pos
        d2 = fS.spread if fS.spread is not None else (np.abs(p[fS.u] - p[fS.v]) ** 2
                                                      + np.abs(p[fS.w] - p[fS.v]) ** 2)
        l2 = float(np.mean(d2))
    else:
        l2 = 2 * g_length(g) ** 2
    return l2 if l2 > 0 else 1.0


def spring_scale(L) -> float:
    """The anchor springs' stiffness: the mean diagonal of L (1 if that is not positive)."""
    dg = L.diagonal().real
    return float(dg.mean()) if dg.size and dg.mean() > 0 else 1.0


class Problem:
    """Energies of one graph under given weights.

    graph : MotionGraph (its `version` when built is kept: a Problem is for that
        version only); alpha, beta : E_T, E_ST weights of step 1 (Eq. 4);
    alpha2, beta2 : alpha', beta' of step 2 (Eq. 9); scale_compensation : run
        step 2; temporal_c : optional (K,) complex local coordinates replacing
        those of the temporal features (§5's stitching blends them).
    Attributes: L1, L2 (V, V) sparse; fit (Eq. 8 fits and Eq. 10's rhs map);
    l2 (m^2); b_extra {1, 2: (V,) complex or None}: -alpha A_T^H A_T z0 / l2 when
    the temporal features are overridden; rest_T: |A_T z0|^2 / l2.
    """

    def __init__(self, graph, alpha=1.0, beta=1.0, alpha2=None, beta2=None,
                 scale_compensation=True, temporal_c=None):
        g = graph
        self.graph, self.version, self.V = g, g.version, g.V
        self.alpha, self.beta = float(alpha), float(beta)
        self.alpha2 = self.alpha if alpha2 is None else float(alpha2)
        self.beta2 = self.beta if beta2 is None else float(beta2)
        self.scale_compensation = bool(scale_compensation)
        pool = _pool(g.V)
        try:
            self._build(g, pool, temporal_c)
        finally:
            if pool is not None:
                pool.shutdown()
        self._lock = threading.Lock()
        self._base = None
        self._sub = None

    def _build(self, g, pool, temporal_c):
        """The features, l2, the Eq. 8 fits and the energies; with a pool, the
        fits (which read only the spatial features) beside the temporal and
        spatiotemporal features, both done before the energies begin (their
        pattern pass is the open's peak of memory)."""
        fS = spatial_features(g)
        self.l2 = l2 = _l2(g, fS)
        # Eq. 8 fits, one per triangle, and Eq. 10's rhs (before the energies, so
        # that the features can go once the energies' values are summed)
        fit = _later(pool, RotationFit, fS, g.pos, l2)
        fT, fST = temporal_features(g), spatiotemporal_features(g)
        self.fit = fit.result()
        del fit
        if temporal_c is not None:
            temporal_c = np.asarray(temporal_c, complex)
            if temporal_c.shape != (len(fT),):
                raise StvizError(f"temporal_c must have {len(fT)} entries (one per temporal "
                                 f"feature), got {temporal_c.shape}")
            fT.c = temporal_c.copy()
            fT.degenerate = np.zeros(len(fT), bool)
        trim_heap()                        # the features' freed temporaries (graph_runs.trim_heap)
        a1, a2, b1, b2 = self.alpha, self.alpha2, self.beta, self.beta2
        self.rest_T = 0.0
        self.b_extra = {1: None, 2: None}
        if temporal_c is not None:           # the original is not at rest (§5)
            GTz = gram_apply(*feature_terms(fT), g.V, g.pos)
            self.rest_T = float(np.vdot(g.pos, GTz).real) / l2
            self.b_extra = {1: -a1 * GTz / l2, 2: -a2 * GTz / l2}
        feats = {"S": fS, "T": fT, "ST": fST}
        del fS, fT, fST
        trim_heap()
        # quadratic forms A^H A from the features' triplets into one shared pattern
        # (no feature matrix is formed: at 1M vertices those peaked at 6 GB); each
        # feature family is let go once its last energy is summed (memory at 1M)
        self.L1, self.L2 = gram_matrices(
            # E_S (Eq. 5), with E_SC's edge rows (Eq. 10) on the same features
            [lambda: (*feature_terms(feats["S"], lazy=True), (1.0, 0.0), (0.0, 1.0 / l2)),
             lambda: (*feature_terms(feats["T"], lazy=True), (a1 / l2, a2 / l2)),     # E_T, Eq. 6
             lambda: (*feature_terms(feats["ST"], lazy=True), (b1 / l2, b2 / l2))],   # E_ST, Eq. 7
            g.V, release=lambda i: feats.pop({0: "S", 1: "T", 2: "ST"}.get(i), None))
        # L1: Eq. 4;  L2: Eq. 9.
        self.anchors = self._anchors()
        trim_heap()                        # the assembly's freed temporaries (graph_runs.trim_heap)

    def steps(self):
        """The steps solved: ((1, L1), (2, L2)), or only step 1 without scale compensation."""
        return ((1, self.L1), (2, self.L2)) if self.scale_compensation else ((1, self.L1),)

    def matrix(self, step: int):
        return self.L1 if step == 1 else self.L2

    def rhs(self, step: int):
        """The constant part of a step's right-hand side b (V,) complex."""
        b = self.b_extra[step]
        return b if b is not None else np.zeros(self.V, complex)

    def _anchors(self):
        """Two far-apart vertices per piece: (a, b), each (n_components,) int --
        a the piece's smallest-x vertex (the lowest index among ties), b the
        farthest from a (the highest index among ties)."""
        g = self.graph
        comp, z = g.component, g.pos
        C = int(comp.max()) + 1 if len(comp) else 0
        x = z.real
        lo = np.full(C, np.inf)
        np.minimum.at(lo, comp, x)
        at = np.nonzero(x == lo[comp])[0]
        a = np.full(C, len(z), np.int64)
        np.minimum.at(a, comp[at], at)                  # min-x vertex of each piece
        far = np.abs(z - z[a][comp])
        hi = np.full(C, -np.inf)
        np.maximum.at(hi, comp, far)
        at = np.nonzero(far == hi[comp])[0]
        b = np.full(C, -1, np.int64)
        np.maximum.at(b, comp[at], at)                  # and the farthest from it
        return a, b

    def base(self) -> dict:
        """step -> (Factored(L + sA * anchor springs), sA), factored once per graph."""
        with self._lock:
            if self._base is None:
                a, b = self.anchors
                anchor = np.zeros(self.V)
                anchor[a] = 1
                anchor[b] = 1
                base = {}
                for s, L in self.steps():
                    sA = spring_scale(L)
                    # both steps' matrices have one pattern: one ordering
                    fac = Factored(L + sp.diags(sA * anchor), perm=base[1][0].perm if s == 2 else None)
                    base[s] = (fac, sA)
                self._base = base
            return self._base

    def subspace(self, kind: str = "bspline"):
        """(Subspace, {step: P^H L P}, vertex adjacency with the diagonal), once per
        graph and kind: "bspline" (space-time B-splines, subspace.Subspace) or
        "trajectory" (per-trajectory splines and similarity modes, edit/banded.py)."""
        with self._lock:
            if self._sub is None:
                self._sub = {}
            if kind not in self._sub:
                g = self.graph
                if kind == "trajectory":
                    sub = subspace.trajectory_basis(g)
                else:
                    H = subspace.spacing_for(g, subspace.SPACING * g_length(g), subspace.TAU)
                    sub = subspace.Subspace(g, H, subspace.TAU)
                Ac = {1: sub.galerkin(self.L1), 2: sub.galerkin(self.L2)}
                e = np.vstack([g.formation_edges, g.motion_edges])
                adj = sp.coo_matrix((np.ones(len(e), np.int8), (e[:, 0], e[:, 1])), shape=(g.V, g.V))
                adj = (adj + adj.T + sp.eye(g.V, dtype=np.int8)).tocsr()
                self._sub[kind] = (sub, Ac, adj)
                trim_heap()
            return self._sub[kind]

    def energy(self, d, step: int = 1, rotations=None) -> float:
        """E1 (Eq. 4) or E2 (Eq. 9) of displacement d (V,) complex.  E2 measures the
        spatial edges against the Eq. 8 fits `rotations` (Eq. 10:
        |u' - v' - r (u - v)|^2); without them, against the original's (r = 1)."""
        if step not in (1, 2):
            raise StvizError(f"energy: step must be 1 or 2, got {step!r}")
        L, extra = self.matrix(step), self.b_extra[step]
        a = self.alpha if step == 1 else self.alpha2
        e = float(np.vdot(d, L @ d).real) + a * self.rest_T      # the original not at rest (§5)
        if extra is not None:
            e -= 2 * float(np.vdot(d, extra).real)
        if step == 2 and rotations is not None:
            r = rotations
            e += float(-2 * np.vdot(d, self.fit.rhs_of(r)).real
                       + np.sum(self.fit.edge_norm2 * np.abs(r - 1) ** 2) / self.l2)
        return float(e)
