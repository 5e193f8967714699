"""Paper §4: two-step editing of a group motion graph under constraints.

Step 1 (§4.1, Eq. 4): minimize E1 = E_S + alpha E_T + beta E_ST.
Step 2 (§4.2, Eq. 8-10): fit a rigid copy of every original spatial feature
to the intermediate graph, then minimize E2 = E_SC + alpha' E_T + beta' E_ST.

Both steps are solved for the displacement d = z' - z (complex, one unknown
per vertex) under hard constraints:

* point constraints (pin, drag) fix a vertex; they are eliminated (fixed
  degrees of freedom), which is exactly equivalent to Lagrange multipliers;
* every other linear constraint (velocity, relative position, line, the
  collision constraints of §6) is a real row Re(g^H z) = c and enters through
  Lagrange multipliers, solved by the Schur complement of the factored free
  block - the KKT system of the paper, block-eliminated.

Pieces of the graph: a connected piece no constraint touches stays exactly
where it is; a piece with a single point constraint and nothing else
translates rigidly (step 1 would leave its rotation and scale free).

Factorization: each step's matrix is factored once per graph, made
non-singular by springs on two far-apart "anchor" vertices of every piece;
for a piece held at two or more points the springs are cancelled exactly by
extra multiplier columns, so the result is the exact constrained minimum.  A
piece with fewer point constraints than that (only a line or velocity
constraint, say) keeps its springs: it stays as close to where it was as the
constraints allow.

Drag session (precompute/solve split): the factorizations depend only on
*which* vertices and rows are constrained, so changing a drag target or a
constraint's right-hand side re-solves both steps without refactoring.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lu_factor, lu_solve

from .errors import StvizError
from .validate import check_number, check_point
from .features import (edge_matrix, feature_matrix, fit_rotations, g_length,
                       spatial_features, spatiotemporal_features, temporal_features)
from .graph import MotionGraph
from ._threads import single_threaded_blas
from .linsolve import BlockJacobiCG, Factored

# Above this many vertices the sparse factor would not fit a workstation
# (fill grows like V^(4/3) on wide planes): solve by block-Jacobi CG instead.
DIRECT_LIMIT = 40000
# With more point constraints than this, eliminating them and refactoring the
# free block is cheaper than one back-substitution per constrained vertex (and
# above DIRECT_LIMIT, where every solve is iterative, elimination is always used).
ELIMINATE_ABOVE = 24


@dataclass
class LinearConstraint:
    """Rows Re(sum_k coeffs[j, k] * z[vertices[k]]) = rhs[j] on positions z."""
    label: str
    vertices: np.ndarray   # (k,) int
    coeffs: np.ndarray     # (m, k) complex
    rhs: np.ndarray        # (m,) float
    edit: dict             # how to say it again (for the edit list)

    def key(self):
        return (self.label, self.vertices.tobytes(), self.coeffs.tobytes())


def _complex_rows(a, rhs):
    """sum a_k z_k = rhs (complex) as two real rows."""
    a = np.asarray(a, complex)
    return np.stack([a, -1j * a]), np.array([complex(rhs).real, complex(rhs).imag])


class Editor:
    """Edit a MotionGraph with pins, drags and general linear constraints.

    >>> from solver import MotionGraph
    >>> from solver.synth import two_rows
    >>> graph = MotionGraph(two_rows())
    >>> ed = Editor(graph, alpha=1.0, beta=1.0)
    >>> ed.pin(0, 0); ed.drag(0, graph.T - 1, (4.0, 2.0))
    >>> P = ed.solve()          # (T, N, 2), NaN where absent
    >>> P.shape, round(float(ed.constraint_residual()), 12)
    ((4, 5, 2), 0.0)

    alpha, beta   : weights of E_T and E_ST in step 1 (Eq. 4);
    alpha2, beta2 : alpha', beta' of step 2 (Eq. 9), default alpha, beta;
    scale_compensation : run step 2 (default True);
    temporal_c : optional (K,) complex local coordinates replacing those of the
        temporal features (order of `features.temporal_features(graph)`), as
        §5's stitching blends them; the original then no longer has zero
        energy, so only pieces touched by a constraint move.
    E_T, E_ST and E_SC are divided by l^2, the mean |uv|^2 + |vw|^2 of the
    spatial features, so all weights are dimensionless like Eq. 5's E_S.
    """

    def __init__(self, graph: MotionGraph, alpha: float = 1.0, beta: float = 1.0,
                 alpha2: float | None = None, beta2: float | None = None,
                 scale_compensation: bool = True, temporal_c=None):
        if not isinstance(graph, MotionGraph):
            raise StvizError(f"Editor needs a MotionGraph, got {type(graph).__name__}")
        alpha2 = alpha if alpha2 is None else alpha2
        beta2 = beta if beta2 is None else beta2
        for name, val in (("alpha", alpha), ("beta", beta), ("alpha2", alpha2), ("beta2", beta2)):
            check_number(val, name, lo=0)
        self.graph = graph
        self.alpha, self.beta, self.alpha2, self.beta2 = map(float, (alpha, beta, alpha2, beta2))
        self.scale_compensation = bool(scale_compensation)
        self.temporal_c = None if temporal_c is None else np.asarray(temporal_c, complex)
        self.fixed: dict[int, complex] = {}
        self.kind: dict[int, str] = {}
        self.general: list[LinearConstraint] = []
        self._history: list = []
        self._future: list = []
        self._graph_version = None
        self._key = None
        self.d = np.zeros(graph.V, complex)
        self.d1 = np.zeros(graph.V, complex)
        self.stats = {}

    # -- energies ------------------------------------------------------------
    def _build_energies(self):
        g = self.graph
        self.fS = spatial_features(g)
        self.fT = temporal_features(g)
        self.fST = spatiotemporal_features(g)
        if self.temporal_c is not None:
            if self.temporal_c.shape != (len(self.fT),):
                raise StvizError(f"temporal_c must have {len(self.fT)} entries (one per temporal "
                                 f"feature), got {self.temporal_c.shape}")
            self.fT.c = self.temporal_c.copy()
            self.fT.degenerate = np.zeros(len(self.fT), bool)
        if len(self.fS):
            p = g.pos
            l2 = float(np.mean(np.abs(p[self.fS.u] - p[self.fS.v]) ** 2 +
                               np.abs(p[self.fS.w] - p[self.fS.v]) ** 2))
        else:
            l2 = 2 * g_length(g) ** 2
        self.l2 = l2 if l2 > 0 else 1.0
        V = g.V
        self.A_S = feature_matrix(self.fS, V)                                   # Eq. 5
        self.A_T = feature_matrix(self.fT, V)                                   # Eq. 6
        self.A_ST = feature_matrix(self.fST, V)                                 # Eq. 7
        self.B = edge_matrix(self.fS, V)                                        # Eq. 10
        H = lambda A: (A.conj().T @ A).tocsr()
        L_T, L_ST = H(self.A_T) / self.l2, H(self.A_ST) / self.l2
        self.L1 = (H(self.A_S) + self.alpha * L_T + self.beta * L_ST).tocsr()       # Eq. 4
        self.L2 = (H(self.B) / self.l2 + self.alpha2 * L_T + self.beta2 * L_ST).tocsr()  # Eq. 9
        # Eq. 8 groups: each spatial feature is fitted with the three vertices of its
        # triangle (the same fit for the triangle's three features)
        trip = np.sort(np.stack([self.fS.u, self.fS.v, self.fS.w], axis=1), axis=1)
        self.fit_groups, self.fit_of_feature = np.unique(trip, axis=0, return_inverse=True) \
            if len(trip) else (np.zeros((0, 3), int), np.zeros(0, int))
        self.fit_of_feature = np.asarray(self.fit_of_feature).ravel()
        P = g.pos
        grp = P[self.fit_groups]
        self.fit_centered = grp - grp.mean(axis=1, keepdims=True)
        S = self.fS
        self.edge_vectors = np.concatenate([P[S.u] - P[S.v], P[S.w] - P[S.v]])
        self.edge_fit = np.concatenate([self.fit_of_feature, self.fit_of_feature])
        self.BH_l2 = (self.B.conj().T / self.l2).tocsr()
        # the original's residual under overridden temporal features: rhs -A^H A z0
        if self.temporal_c is not None:
            AtAz = -(self.A_T.conj().T @ (self.A_T @ g.pos)) / self.l2
            self._b_extra = {1: self.alpha * AtAz, 2: self.alpha2 * AtAz}
        else:
            self._b_extra = {1: None, 2: None}
        self._graph_version = g.version
        self._key = None

    # -- history ---------------------------------------------------------------
    def _snapshot(self):
        return (dict(self.fixed), dict(self.kind), list(self.general))

    def _push(self):
        self._history.append(self._snapshot())
        self._future.clear()

    def checkpoint(self):
        """Start a new undo step (e.g. at the start of a drag gesture)."""
        self._push()

    @property
    def history_depth(self) -> int:
        """Number of undo steps held: `undo()` can be called this many times.  A
        caller grouping several calls into one gesture undoes the difference."""
        return len(self._history)

    def undo(self) -> bool:
        """Take back the last constraint change; False if there is none."""
        if not self._history:
            return False
        self._future.append(self._snapshot())
        self.fixed, self.kind, self.general = self._history.pop()
        return True

    def redo(self) -> bool:
        if not self._future:
            return False
        self._history.append(self._snapshot())
        self.fixed, self.kind, self.general = self._future.pop()
        return True

    # -- constraints -------------------------------------------------------------
    def _v(self, agent, sample):
        return self.graph.vertex(agent, sample)

    def pin(self, agent, sample, at=None):
        """Hold individual `agent` at plane `sample` at `at` (default: its original position)."""
        v = self._v(agent, sample)
        target = self.graph.pos[v] if at is None else check_point(at, f"pin target of agent {agent}")
        self._push()
        self.fixed[v] = complex(target)
        self.kind[v] = "pin"

    def drag(self, agent, sample, xy):
        """Move individual `agent` at plane `sample` to `xy`.  Dragging a vertex that is
        already constrained only changes its target (the factorization is reused)."""
        v = self._v(agent, sample)
        target = check_point(xy, f"drag target of agent {agent}")
        if self.kind.get(v) == "drag":  # a gesture in progress: one history entry
            self.fixed[v] = target
            return
        self._push()
        self.fixed[v] = target
        self.kind[v] = "drag"

    def release(self, agent, sample):
        """Remove the pin or drag on a vertex."""
        v = self._v(agent, sample)
        if v in self.fixed:
            self._push()
            del self.fixed[v]
            del self.kind[v]

    def clear(self, history: bool = True):
        """Remove every constraint (history=False: not an undo step of its own)."""
        if history:
            self._push()
        self.fixed, self.kind, self.general = {}, {}, []

    def pinned(self) -> list[int]:
        """Vertices held by a pin."""
        return [v for v, k in self.kind.items() if k == "pin"]

    def dragged(self) -> list[int]:
        """Vertices held by a drag."""
        return [v for v, k in self.kind.items() if k == "drag"]

    def constrained(self) -> set[int]:
        """Vertices held by a point constraint (pin or drag)."""
        return set(self.fixed)

    @property
    def n_constraints(self) -> int:
        """Point constraints plus general linear constraints."""
        return len(self.fixed) + len(self.general)

    def _add_general(self, label, verts, coeffs, rhs, edit):
        verts = np.asarray(verts, np.int64)
        coeffs = np.atleast_2d(np.asarray(coeffs, complex))
        rhs = np.atleast_1d(np.asarray(rhs, float))
        if not (np.all(np.isfinite(coeffs)) and np.all(np.isfinite(rhs))):
            raise StvizError(f"{label}: coefficients and right-hand side must be finite")
        # terms on one vertex add up; a row whose terms cancel constrains nothing
        uniq, inv = np.unique(verts, return_inverse=True)
        merged = np.zeros((coeffs.shape[0], len(uniq)), complex)
        for j, k in enumerate(np.asarray(inv).ravel()):
            merged[:, k] += coeffs[:, j]
        scale = np.abs(coeffs).max(axis=1)
        dead = np.abs(merged).max(axis=1) <= 1e-12 * np.maximum(scale, 1e-300)
        if dead.any():
            raise StvizError(f"{label}: its terms cancel (every coefficient sums to zero), "
                             f"so it constrains nothing; name two different vertices")
        verts, coeffs = uniq, merged
        key = (label, verts.tobytes(), coeffs.tobytes())
        for c in self.general:
            if c.key() == key:
                raise StvizError(f"{label} is given twice")
        self._push()
        self.general.append(LinearConstraint(label, verts, coeffs, rhs, edit))

    def constrain_velocity(self, agent, sample, velocity):
        """Individual's velocity (m/s) at a plane: (v_{s+1} - v_s) / dt = velocity
        (backward difference at the last sample)."""
        g = self.graph
        vel = check_point(velocity, f"velocity of agent {agent}")
        s = int(sample)
        a, b = (s, s + 1)
        i = g.motion.index_of(agent)
        if s + 1 >= g.T or g.vid[s + 1, i] < 0:
            a, b = s - 1, s
        va, vb = self._v(agent, a), self._v(agent, b)
        rows, rhs = _complex_rows([-1 / g.dt, 1 / g.dt], vel)
        self._add_general(f"velocity of agent {agent} at sample {s}", [va, vb], rows, rhs,
                          {"op": "velocity", "agent": agent, "sample": s, "velocity": [vel.real, vel.imag]})

    def constrain_relative(self, agent, other, sample, offset=None):
        """Position of `agent` relative to `other` at a plane: v_a - v_b = offset
        (default: the original offset)."""
        va, vb = self._v(agent, sample), self._v(other, sample)
        if va == vb:
            raise StvizError(f"relative position of agent {agent} to itself at sample {sample}: "
                             f"name two different individuals")
        off = self.graph.pos[va] - self.graph.pos[vb] if offset is None else \
            check_point(offset, f"offset of agent {agent} from {other}")
        rows, rhs = _complex_rows([1, -1], off)
        self._add_general(f"relative position of agent {agent} to {other} at sample {sample}",
                          [va, vb], rows, rhs,
                          {"op": "relative", "agent": agent, "other": other, "sample": int(sample),
                           "offset": [off.real, off.imag]})

    def constrain_line(self, agent, sample, point, direction):
        """Keep a vertex on the line through `point` along `direction`."""
        v = self._v(agent, sample)
        p = check_point(point, "line point")
        dvec = check_point(direction, "line direction")
        if abs(dvec) == 0:
            raise StvizError(f"line direction for agent {agent} must be non-zero")
        n = 1j * dvec / abs(dvec)
        self._add_general(f"line constraint on agent {agent} at sample {sample}", [v],
                          [[np.conj(n)]], [(np.conj(n) * p).real],
                          {"op": "line", "agent": agent, "sample": int(sample),
                           "point": [p.real, p.imag], "direction": [dvec.real, dvec.imag]})

    def constrain_linear(self, terms, rhs, label="linear constraint", real=False):
        """General constraint: sum of coeff * position over terms (agent, sample, coeff) = rhs.
        Complex coefficients act on x + iy; with real=True only the real part is constrained."""
        verts = [self._v(a, s) for a, s, _ in terms]
        coef = np.array([complex(c) for _, _, c in terms])
        if real:
            rows, r = coef[None, :], [complex(rhs).real]
        else:
            rows, r = _complex_rows(coef, rhs)
        self._add_general(label, verts, rows, r,
                          {"op": "linear", "terms": [[a, s, [complex(c).real, complex(c).imag]] for a, s, c in terms],
                           "rhs": [complex(rhs).real, complex(rhs).imag], "real": bool(real)})

    # -- the edit list -----------------------------------------------------------
    def edits(self) -> list[dict]:
        """The constraints as a list of plain dicts, by agent id (for saving)."""
        g = self.graph
        out = []
        for v, t in self.fixed.items():
            out.append({"op": self.kind[v], "agent": g.ids[g.vagent[v]], "sample": int(g.vsample[v]),
                        "at": [t.real, t.imag]})
        out += [copy.deepcopy(c.edit) for c in self.general]
        return out

    # -- solving -------------------------------------------------------------------
    def _pieces(self):
        """Classify the graph's connected pieces by the constraints that touch them."""
        g = self.graph
        comp = g.component
        fixed_v = np.array(sorted(self.fixed), np.int64)
        nfixed = np.bincount(comp[fixed_v], minlength=g.n_components)
        has_gen = np.zeros(g.n_components, bool)
        for c in self.general:
            has_gen[comp[c.vertices]] = True
        translate = (nfixed == 1) & ~has_gen
        solve = ((nfixed > 0) | has_gen) & ~translate
        self._translate_vertex = {int(comp[v]): int(v) for v in fixed_v if translate[comp[v]]}
        self._solve_comps = solve
        self._nfixed = nfixed
        return fixed_v, solve, nfixed

    def _rows(self, values_only=False):
        """All constraints as real rows Re(gamma_j^H d) = h_j on the displacement d.
        Returns (columns gamma, labels, h), or only h (cheap: per drag move)."""
        g = self.graph
        cols, labels, h = [], [], []
        for v in sorted(self.fixed):
            if not self._solve_comps[g.component[v]]:
                continue
            dv = self.fixed[v] - g.pos[v]
            h += [dv.real, dv.imag]
            if not values_only:
                cols += [(np.array([v]), np.array([1.0 + 0j])), (np.array([v]), np.array([1j]))]
                lab = f"{self.kind[v]} of agent {g.ids[g.vagent[v]]} at sample {g.vsample[v]}"
                labels += [lab, lab]
        for c in self.general:
            h += list(c.rhs - (c.coeffs @ g.pos[c.vertices]).real)
            if not values_only:
                for j in range(c.coeffs.shape[0]):
                    cols.append((c.vertices, np.conj(c.coeffs[j])))
                    labels.append(c.label)
        if values_only:
            return np.array(h, float)
        return cols, labels, np.array(h, float)

    def _anchors(self):
        """Two far-apart vertices per piece; the base matrices hold them with springs."""
        g = self.graph
        comp, z = g.component, g.pos
        order = np.lexsort((z.real, comp))
        first = np.r_[0, np.nonzero(np.diff(comp[order]))[0] + 1]
        a = order[first]                                    # min-x vertex of each piece
        far = np.abs(z - z[a][comp])
        order2 = np.lexsort((far, comp))
        last = np.r_[first[1:] - 1, len(order2) - 1]
        b = order2[last]                                    # farthest from it
        return a, b

    def _build_base(self):
        """Factor each step's matrix once per graph: L + s * (anchor springs)."""
        g = self.graph
        a, b = self._anchor_pairs
        anchor = np.zeros(g.V)
        anchor[a] = 1
        anchor[b] = 1
        self._base = {}
        for s, L in ((1, self.L1), (2, self.L2)):
            if s == 2 and not self.scale_compensation:
                continue
            dg = L.diagonal().real
            sA = float(dg.mean()) if dg.size and dg.mean() > 0 else 1.0
            M = L + sp.diags(sA * anchor)
            fac = Factored(M) if g.V <= DIRECT_LIMIT else BlockJacobiCG(M, g.vsample)
            self._base[s] = (fac, sA)
        self._base_version = g.version

    def _unit_cols(self, cols, V):
        Gam = np.zeros((V, len(cols)), complex)
        for j, (vv, cc) in enumerate(cols):
            np.add.at(Gam[:, j], vv, cc)
        return Gam

    @staticmethod
    def _solve_cols(fac, cols, Gam):
        """L_A^{-1} Gamma, one solve per distinct complex direction (x and y rows of a
        point share one: the y column is 1j times the x column)."""
        Z = np.zeros_like(Gam)
        first = {}
        todo = []
        for j, (vv, cc) in enumerate(cols):
            if len(vv) == 1:
                k = int(vv[0])
                if k in first:
                    continue
                first[k] = j
            todo.append(j)
        if todo:
            unit = Gam[:, todo] / np.array([cols[j][1][0] if len(cols[j][0]) == 1 else 1 for j in todo])
            X = fac.solve(unit)
            for n, j in enumerate(todo):
                vv, cc = cols[j]
                Z[:, j] = X[:, n] * (cc[0] if len(vv) == 1 else 1)
        for j, (vv, cc) in enumerate(cols):
            if len(vv) == 1 and first.get(int(vv[0])) != j:
                src = first[int(vv[0])]
                Z[:, j] = Z[:, src] * (cc[0] / cols[src][1][0])
        return Z

    def _prepare(self):
        g = self.graph
        fixed_v, solve, nfixed = self._pieces()
        cols, labels, h = self._rows()
        for j, (vv, cc) in enumerate(cols):
            if not np.any(cc):
                raise StvizError(f"{labels[j]} has no non-zero coefficient")
        self._h, self._labels = h, labels
        m = len(cols)
        self._steps = {}
        if getattr(self, "_anchor_version", None) != g.version:
            self._anchor_pairs = self._anchors()
            self._anchor_version = g.version
        a, b = self._anchor_pairs
        pieces = np.nonzero(solve)[0]
        # point and general rows must be independent (structural, scale-free test)
        Gc = self._unit_cols(cols, g.V)
        if m:
            nrm = np.linalg.norm(Gc, axis=0)
            Gn = Gc / nrm
            gram = (Gn.conj().T @ Gn).real
            ev = np.linalg.eigvalsh(gram)
            if ev[0] <= 1e-10 * ev[-1]:
                self._raise_conflict(Gn, labels)
        nK = sum(1 for v in self.fixed if solve[g.component[v]])
        if nK > ELIMINATE_ABOVE or g.V > DIRECT_LIMIT:
            self._prepare_elimination(cols[2 * nK:], labels[2 * nK:], fixed_v, solve, nfixed)
            return
        self._mode = "schur"
        if getattr(self, "_base_version", None) != g.version:
            self._build_base()
        # The anchors' springs of a piece pinned at two or more points are cancelled
        # exactly by extra multiplier columns; a piece the constraints leave
        # under-determined (fewer than two point constraints) keeps its springs,
        # which hold it at its nearest rigid placement (the gauge).
        use = pieces[nfixed[pieces] >= 2]
        anc = []
        for p in use:
            for v in sorted({int(a[p]), int(b[p])}):
                anc += [(np.array([v]), np.array([1.0 + 0j])), (np.array([v]), np.array([1j]))]
        allcols = cols + anc
        Gam = np.hstack([Gc, self._unit_cols(anc, g.V)]) if anc else Gc
        steps = {}
        for s, (fac, sA) in self._base.items():
            Z = self._solve_cols(fac, allcols, Gam)                  # L_A^{-1} Gamma
            K = (Gam.conj().T @ Z).real
            K = (K + K.T) / 2
            K[m:, m:] -= np.eye(len(anc)) / sA                       # cancel the springs
            try:
                lu = lu_factor(K, check_finite=True) if len(K) else None
            except (np.linalg.LinAlgError, ValueError):
                self._raise_conflict(Gc, labels)
            steps[s] = (Z, Gam.conj().T.copy(), lu)
        self._steps = steps
        spring = np.zeros(g.V, bool)
        for p in pieces:
            if p not in set(use.tolist()):
                spring[[a[p], b[p]]] = True
        self._spring = spring
        self._key = self._structure_key()

    def _prepare_elimination(self, cols, labels, fixed_v, solve, nfixed):
        """Many point constraints (a pinned plane, a dragged selection): eliminate the
        fixed vertices and factor the free block once per constraint set, instead
        of one back-substitution per fixed vertex.  General rows still enter by
        Lagrange multipliers (Schur complement of the free block)."""
        g = self.graph
        comp = g.component
        a, b = self._anchor_pairs
        in_solve = solve[comp]
        is_fixed = np.zeros(g.V, bool)
        is_fixed[fixed_v] = True
        F = np.nonzero(in_solve & ~is_fixed)[0]
        K = np.array(sorted(v for v in self.fixed if solve[comp[v]]), np.int64)
        spring = np.zeros(g.V, bool)
        for p in np.nonzero(solve & (nfixed < 2))[0]:
            spring[[a[p], b[p]]] = True
        spring &= ~is_fixed
        self._spring = spring
        Gc = self._unit_cols(cols, g.V)
        GF, GK = Gc[F], Gc[K]
        steps = {}
        for s, L in ((1, self.L1), (2, self.L2)):
            if s == 2 and not self.scale_compensation:
                continue
            dg = L.diagonal().real
            sA = float(dg.mean()) if dg.size and dg.mean() > 0 else 1.0
            LF = L[F]
            M = LF[:, F] + sp.diags(sA * spring[F])
            fac = Factored(M) if len(F) <= DIRECT_LIMIT else BlockJacobiCG(M, g.vsample[F])
            Z = fac.solve(GF) if len(cols) else np.zeros((len(F), 0), complex)
            lu = None
            if len(cols):
                Km = (GF.conj().T @ Z).real
                try:
                    lu = lu_factor((Km + Km.T) / 2, check_finite=True)
                except (np.linalg.LinAlgError, ValueError):
                    self._raise_conflict(Gc, labels)
            steps[s] = (fac, LF[:, K].tocsr(), Z, GF.conj().T.copy(), GK.conj().T.copy(), lu, sA)
        self._steps = steps
        self._F, self._K = F, K
        self._warm = {}
        self._mode = "eliminate"
        self._key = self._structure_key()

    def _solve_eliminated(self, s, b):
        g = self.graph
        fac, LFK, Z, GFH, GKH, lu, sA = self._steps[s]
        F, K = self._F, self._K
        comp = g.component
        tau = self._prior_translation()
        dK = np.array([self.fixed[v] for v in K], complex) - g.pos[K]
        rhs = b[F] - LFK @ dK + sA * self._spring[F] * tau[F]
        warm = self._warm.get(s)
        x = fac.solve(rhs, x0=warm)
        self._warm[s] = x
        if lu is not None:
            h = self._h[2 * len(K):]
            r = h - (GKH @ dK).real - (GFH @ x).real
            x = x + Z @ lu_solve(lu, r)
        d = np.zeros(g.V, complex)
        d[F] = x
        d[K] = dK
        for p, v in self._translate_vertex.items():
            d[comp == p] = self.fixed[v] - g.pos[v]
        return d

    def _prior_translation(self):
        """Pieces held by springs stay near their fixed vertex's translation (or put)."""
        g = self.graph
        comp = g.component
        tau = np.zeros(g.V, complex)
        if self._spring.any():
            for p in np.unique(comp[self._spring]):
                fk = [v for v in self.fixed if comp[v] == p]
                if fk:
                    tau[comp == p] = self.fixed[fk[0]] - g.pos[fk[0]]
        return tau

    def _raise_conflict(self, Gam, labels):
        """Name the constraints that are redundant or conflict with each other."""
        K = (Gam.conj().T @ Gam).real
        ev, evec = np.linalg.eigh(K)
        if len(ev) and ev[0] <= 1e-10 * ev[-1]:
            bad = np.argsort(-np.abs(evec[:, 0]))
            names = []
            for i in bad:
                if labels[i] not in names:
                    names.append(labels[i])
                if len(names) == 2:
                    break
            raise StvizError("redundant or conflicting constraints: " + "; ".join(names))
        raise StvizError("the constraints cannot be satisfied together: " + "; ".join(sorted(set(labels))[:3]))

    def _structure_key(self):
        return (self.graph.version, tuple(sorted(self.fixed)), tuple(c.key() for c in self.general),
                self.scale_compensation)

    def _solve_step(self, s, b):
        """Displacement d with L d = b + Gamma lambda under the constraints (b: (V,) complex)."""
        if self._mode == "eliminate":
            return self._solve_eliminated(s, b)
        g = self.graph
        Z, GamH, lu = self._steps[s]
        fac, sA = self._base[s]
        comp = g.component
        if self._spring.any():
            tau = self._prior_translation()
            rhs = b + sA * self._spring * tau
        else:
            rhs = b
        x = fac.solve(rhs) if np.any(rhs) else np.zeros(g.V, complex)
        m = len(self._h)
        r = -(GamH @ x).real
        r[:m] += self._h
        d = x + Z @ lu_solve(lu, r) if len(r) else x
        keep = self._solve_comps[comp]
        d[~keep] = 0
        for v, t in self.fixed.items():        # point constraints hold exactly
            if keep[v]:
                d[v] = t - g.pos[v]
        for p, v in self._translate_vertex.items():
            d[comp == p] = self.fixed[v] - g.pos[v]
        return d

    def solve(self, preview: bool = False) -> np.ndarray:
        """Both steps; returns edited sampled positions shaped (T, N, 2), NaN where absent.

        preview=True asks for the fast approximate solve of a drag in progress
        where the graph has one (large graphs); the exact solve otherwise.
        ``stats['state']`` says which one `positions` holds."""
        with single_threaded_blas():
            out = self._solve()
        self.stats["state"] = "exact"
        self.stats["mode"] = getattr(self, "_mode", None)
        return out

    def _solve(self) -> np.ndarray:
        import time
        t0 = time.perf_counter()
        if self._graph_version != self.graph.version:
            self._build_energies()
        t1 = time.perf_counter()
        prepared = False
        if self._key != self._structure_key():
            self._prepare()
            prepared = True
        t2 = time.perf_counter()
        g = self.graph
        self._h = self._rows(values_only=True)
        b1 = self._b_extra[1] if self._b_extra[1] is not None else np.zeros(g.V, complex)
        d1 = self._solve_step(1, b1)
        self.d1 = d1
        t3 = time.perf_counter()
        if self.scale_compensation:
            r = fit_rotations(self.fit_groups, self.fit_centered, g.pos + d1)   # Eq. 8
            # Eq. 10: the fitted edge is r (u - v) of the original; as a displacement
            # target that is (r - 1)(u - v)
            tgt = (r[self.edge_fit] - 1) * self.edge_vectors
            b2 = self.BH_l2 @ tgt
            if self._b_extra[2] is not None:
                b2 = b2 + self._b_extra[2]
            self.d = self._solve_step(2, b2)
        else:
            self.d = d1
        if not np.all(np.isfinite(self.d)):
            self.d = np.zeros(g.V, complex)
            self.d1 = np.zeros(g.V, complex)
            self._key = None
            raise StvizError("the constraints give no finite solution: "
                             + "; ".join(sorted(set(self._labels))[:3] or ["(none)"]))
        t4 = time.perf_counter()
        self.stats = {"assemble_s": t1 - t0, "factor_s": t2 - t1, "step1_s": t3 - t2,
                      "step2_s": t4 - t3, "refactored": prepared}
        return g.to_array(g.pos + self.d)

    # -- results -----------------------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        """(V,) complex edited positions of the last solve."""
        return self.graph.pos + self.d

    def intermediate(self) -> np.ndarray:
        """Step 1's graph G' of the last solve, (T, N, 2)."""
        return self.graph.to_array(self.graph.pos + self.d1)

    def energy(self, z=None, step: int = 1) -> float:
        """E1 (or E2 with fitted targets from the last solve) of positions z (V,) complex."""
        if self._graph_version != self.graph.version:
            self._build_energies()
        d = (self.positions if z is None else z) - self.graph.pos
        L = self.L1 if step == 1 else self.L2
        return float(np.vdot(d, L @ d).real)

    def constraint_residual(self, z=None) -> float:
        """Largest violation of any constraint (metres or m/s) at positions z."""
        z = self.positions if z is None else z
        r = [abs(z[v] - t) for v, t in self.fixed.items()]
        for c in self.general:
            r += list(np.abs((c.coeffs @ z[c.vertices]).real - c.rhs))
        return float(max(r)) if r else 0.0
