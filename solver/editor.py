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

Large graphs (more than DIRECT_LIMIT vertices; issue 11): no factorization of
the whole graph.  `solve(preview=True)` solves both steps in a space-time
B-spline subspace (subspace.py: Eq. 4 projected, the Eq. 8 fits on the lifted
step-1 graph, Eq. 9-10 projected; point constraints exact), a small solve
plus vector work per move; `solve()` is exact: PCG on the free block to a
relative residual of RTOL, preconditioned by per-trajectory block solves and
the subspace's reduced factorization, warm-started from the preview.
`exact_solution()` computes that answer without touching the shown state (a
window runs it in a thread on release) and `adopt()` shows it if the
constraints have not changed meanwhile.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lu_factor, lu_solve, solve_triangular

from .errors import StvizError
from .validate import check_number, check_point
from .features import (RotationFit, edge_terms, feature_terms, g_length, gram_apply, gram_matrices,
                       spatial_features, spatiotemporal_features, temporal_features)
from .graph import MotionGraph
from ._threads import single_threaded_blas
from .linsolve import Factored, pcg
from . import subspace

# Above this many vertices the sparse factor would not fit a workstation
# (fill grows like V^(4/3) on wide planes; 1000 x 100 with nested dissection:
# 143M nonzeros, 6.2 GB, 140 s): the editor solves in the space-time subspace
# for the preview and by two-level PCG for the exact answer (subspace.py).
DIRECT_LIMIT = 40000
# The exact iterative solve stops at this relative residual.
RTOL = 1e-8
# With more point constraints than this, eliminating them and refactoring the
# free block is cheaper than one back-substitution per constrained vertex (and
# above DIRECT_LIMIT, where every solve is iterative, elimination is always used).
ELIMINATE_ABOVE = 24


@dataclass
class ExactSolution:
    """The exact answer for one constraint set and its targets (`Editor.exact_solution`)."""
    key: tuple
    h: np.ndarray
    d1: np.ndarray
    d: np.ndarray
    info: dict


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
        fS = spatial_features(g)
        fT = temporal_features(g)
        fST = spatiotemporal_features(g)
        if self.temporal_c is not None:
            if self.temporal_c.shape != (len(fT),):
                raise StvizError(f"temporal_c must have {len(fT)} entries (one per temporal "
                                 f"feature), got {self.temporal_c.shape}")
            fT.c = self.temporal_c.copy()
            fT.degenerate = np.zeros(len(fT), bool)
        if len(fS):
            p = g.pos
            l2 = float(np.mean(np.abs(p[fS.u] - p[fS.v]) ** 2 + np.abs(p[fS.w] - p[fS.v]) ** 2))
        else:
            l2 = 2 * g_length(g) ** 2
        self.l2 = l2 if l2 > 0 else 1.0
        V = g.V
        # Eq. 4-7 and 9-10 as quadratic forms A^H A, assembled from the features'
        # triplets into one shared sparsity pattern (no feature matrix is formed:
        # at 1M vertices those and their products peaked at 6 GB)
        l2 = self.l2
        self.L1, self.L2 = gram_matrices(
            [lambda: (*feature_terms(fS), (1.0, 0.0)),                              # Eq. 5
             lambda: (*edge_terms(fS), (0.0, 1.0 / l2)),                            # Eq. 10
             lambda: (*feature_terms(fT), (self.alpha / l2, self.alpha2 / l2)),     # Eq. 6
             lambda: (*feature_terms(fST), (self.beta / l2, self.beta2 / l2))], V)  # Eq. 7
        # L1 = E_S + alpha E_T + beta E_ST (Eq. 4);  L2 = E_SC + alpha' E_T + beta' E_ST (Eq. 9)
        # Eq. 8 fits (one per triangle, shared by its three features) and Eq. 10's
        # right-hand side, as two sparse maps
        self.fit = RotationFit(fS, g.pos, self.l2)
        # the original's residual under overridden temporal features: rhs -A^H A z0
        self._rest_T = 0.0                  # |A_T z0|^2 / l2: nonzero under overridden features
        if self.temporal_c is not None:
            GTz = gram_apply(*feature_terms(fT), V, g.pos)
            self._rest_T = float(np.vdot(g.pos, GTz).real) / l2
            self._b_extra = {1: -self.alpha * GTz / l2, 2: -self.alpha2 * GTz / l2}
        else:
            self._b_extra = {1: None, 2: None}
        self._sub = None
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
        self._v(agent, s)                      # present there (the error names the sample)
        a, b = (s, s + 1)
        i = g.motion.index_of(agent)
        if s + 1 >= g.T or g.vid[s + 1, i] < 0:
            a, b = s - 1, s
            if s < 1 or g.vid[s - 1, i] < 0:
                near = " or ".join(f"sample {k}" for k in (s - 1, s + 1) if 0 <= k < g.T)
                why = f"the agent is not at {near} either" if near else "the graph has one plane"
                raise StvizError(f"velocity of agent {agent} at sample {s}: a velocity needs the "
                                 f"agent at a neighbouring plane, and {why}")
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
            # both steps' matrices have one pattern (features.gram_matrices): one ordering
            fac = Factored(M, perm=self._base[1][0].perm if s == 2 else None)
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
        # point and general rows must be independent (structural, scale-free test,
        # on the vertices the rows touch)
        touched = np.unique(np.concatenate([vv for vv, _ in cols])) if m else np.zeros(0, np.int64)
        Gc = self._unit_cols([(np.searchsorted(touched, vv), cc) for vv, cc in cols], len(touched))
        if m:
            nrm = np.linalg.norm(Gc, axis=0)
            Gn = Gc / nrm
            gram = (Gn.conj().T @ Gn).real
            ev = np.linalg.eigvalsh(gram)
            if ev[0] <= 1e-10 * ev[-1]:
                self._raise_conflict(Gn, labels, 2 * sum(1 for v in self.fixed if solve[g.component[v]]))
        if g.V <= DIRECT_LIMIT:
            Gc = self._unit_cols(cols, g.V)
        nK = sum(1 for v in self.fixed if solve[g.component[v]])
        if g.V > DIRECT_LIMIT:
            self._prepare_iterative(cols[2 * nK:], labels[2 * nK:], fixed_v, solve, nfixed)
            return
        if nK > ELIMINATE_ABOVE:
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
                self._raise_conflict(Gc, labels, 2 * nK)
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
            fac = Factored(M, perm=steps[1][0].perm if s == 2 else None)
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

    def _solve_eliminated(self, s, b, hv):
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
            h = hv[2 * len(K):]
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

    def _raise_conflict(self, Gam, labels, n_points=0):
        """Name the constraints that are redundant or conflict with each other: the
        first column of Gam (in order) that depends on earlier ones, with those it
        depends on.  The first `n_points` columns are point constraints (x and y
        of distinct vertices: orthonormal), so only the others need factoring."""
        G = np.asarray(Gam, complex)
        nrm = np.linalg.norm(G, axis=0)
        G = G / np.where(nrm > 0, nrm, 1.0)
        K = (G.conj().T @ G).real
        p = int(n_points)
        if p and not np.allclose(K[:p, :p], np.eye(p), atol=1e-12):
            p = 0
        # Gram matrix of the other columns with the point directions projected out
        C = K[:p, p:]
        S = K[p:, p:] - C.T @ C
        found = None
        L = np.zeros_like(S)
        for j in range(len(S)):
            y = solve_triangular(L[:j, :j], S[:j, j], lower=True) if j else np.zeros(0)
            dj = S[j, j] - y @ y
            if dj <= 1e-10 * max(K[p + j, p + j], 1e-300):
                coef = solve_triangular(L[:j, :j], y, lower=True, trans="T") if j else np.zeros(0)
                onpts = C[:, j] - C[:, :j] @ coef
                cols = [i for i in range(p) if abs(onpts[i]) > 1e-8] + \
                    [p + i for i in range(j) if abs(coef[i]) > 1e-8] + [p + j]
                found = cols
                break
            L[j, :j] = y
            L[j, j] = np.sqrt(dj)
        if found:
            names = list(dict.fromkeys(labels[i] for i in found))
            if len(names) == 1:
                raise StvizError(f"redundant constraint: {names[0]} repeats itself")
            raise StvizError("redundant or conflicting constraints: " + "; ".join(names))
        raise StvizError("the constraints cannot be satisfied together: "
                         + "; ".join(sorted(set(labels))[:3]))

    def _structure_key(self):
        return (self.graph.version, tuple(sorted(self.fixed)), tuple(c.key() for c in self.general),
                self.scale_compensation)

    def _solve_step(self, s, b, hv):
        """Displacement d with L d = b + Gamma lambda under the constraints (b: (V,) complex;
        hv: the rows' right-hand sides, `_rows(values_only=True)`)."""
        if self._mode == "eliminate":
            return self._solve_eliminated(s, b, hv)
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
        m = len(hv)
        r = -(GamH @ x).real
        r[:m] += hv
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

        preview=False (default): the exact two-step solve of §4 (a direct
        factorization up to DIRECT_LIMIT vertices; beyond, two-level PCG to a
        relative residual of RTOL = 1e-8).  preview=True: on graphs beyond
        DIRECT_LIMIT the drag preview - both steps solved in the space-time
        subspace (subspace.py; per move a small solve plus vector work); on
        smaller graphs the exact solve, which is as fast.
        ``stats['state']`` ('exact' or 'preview') says which one `positions`
        holds, ``stats['mode']`` the solver path ('schur', 'eliminate',
        'iterative')."""
        with single_threaded_blas():
            return self._solve(preview)

    def _ready(self):
        """Energies and the factorizations of the current constraint set; True if
        the constraint set was (re)factored."""
        if self._graph_version != self.graph.version:
            self._build_energies()
        if self._key != self._structure_key():
            self._prepare()
            return True
        return False

    def _solve(self, preview: bool = False) -> np.ndarray:
        import time
        t0 = time.perf_counter()
        if self._graph_version != self.graph.version:
            self._build_energies()
        t1 = time.perf_counter()
        prepared = self._ready()
        t2 = time.perf_counter()
        g = self.graph
        preview = bool(preview) and self._mode == "iterative"
        try:
            d1, d, info = self._compute(self._steps, self._rows(values_only=True), preview)
        except StvizError:
            self.d = np.zeros(g.V, complex)
            self.d1 = np.zeros(g.V, complex)
            raise
        t3 = time.perf_counter()
        self.d1, self.d = d1, d
        if preview:
            self._last_preview = (self._key, d1, d)
        step1 = info.pop("step1_s")
        self._targets = (g.version, info.pop("rotations", None))
        self.stats = {"assemble_s": t1 - t0, "factor_s": t2 - t1, "step1_s": step1,
                      "step2_s": max(t3 - t2 - step1, 0.0), "refactored": prepared,
                      "state": "preview" if preview else "exact", "mode": self._mode, **info}
        return g.to_array(g.pos + self.d)

    def _compute(self, steps, hv, preview):
        """(d1, d, info) for the constraint set prepared in `steps`; mutates nothing
        the caller shares (the exact iterative solve may run in a thread)."""
        import time
        g = self.graph
        t = time.perf_counter()
        b1 = self._b_extra[1] if self._b_extra[1] is not None else np.zeros(g.V, complex)
        info = {}
        if self._mode == "iterative":
            warm = self._warm_start(steps, hv) if not preview else None
            d1, it1 = self._iterative_step(steps, 1, b1, hv, preview, None if warm is None else warm[0])
        else:
            d1, it1 = self._solve_step(1, b1, hv), None
        info["step1_s"] = time.perf_counter() - t
        if self.scale_compensation:
            # Eq. 8 fits on G', then Eq. 10: the fitted edge is r (u - v) of the
            # original; as a displacement target (r - 1)(u - v)
            r = self.fit.rotations(d1, displacement=True)                     # Eq. 8
            info["rotations"] = r
            b2 = self.fit.rhs_of(r)                                            # Eq. 10
            if self._b_extra[2] is not None:
                b2 = b2 + self._b_extra[2]
            if self._mode == "iterative":
                d, it2 = self._iterative_step(steps, 2, b2, hv, preview,
                                              None if preview else warm[1])
            else:
                d, it2 = self._solve_step(2, b2, hv), None
        else:
            d, it2 = d1, None
        if not np.all(np.isfinite(d)):
            self._key = None
            raise StvizError("the constraints give no finite solution: "
                             + "; ".join(sorted(set(self._labels))[:3] or ["(none)"]))
        if self._mode == "iterative" and not preview:
            info["iterations"] = [x[0] for x in (it1, it2) if x is not None]
            info["residual"] = max(x[1] for x in (it1, it2) if x is not None)
        return d1, d, info

    # -- the exact answer in the background -----------------------------------------
    def exact_solution(self) -> "ExactSolution":
        """The exact two-step solve of the current constraints, without changing
        `positions` or `stats` (adopt it with `adopt`).  Safe to run in a worker
        thread while the main thread keeps calling ``solve(preview=True)``: it
        uses the factorizations of the constraint set as it was when called
        (sparse products and NumPy release the GIL; SuperLU's solves hold it
        for a few milliseconds each).  Call `solve` or `solve(preview=True)`
        once first for the current constraint set (that factors it)."""
        with single_threaded_blas():
            self._ready()
            key, steps, hv = self._key, self._steps, self._rows(values_only=True)
            d1, d, info = self._compute(steps, hv, preview=False)
        return ExactSolution(key, hv, d1, d, info)

    def adopt(self, sol: "ExactSolution") -> bool:
        """Show `sol` (from `exact_solution`) if it is still the answer to the current
        constraints (same constraint set and targets); False if they have changed."""
        if sol.key != self._structure_key() or self._key != sol.key:
            return False
        hv = self._rows(values_only=True)
        if hv.shape != sol.h.shape or not np.array_equal(hv, sol.h):
            return False
        self.d1, self.d = sol.d1, sol.d
        info = dict(sol.info)
        self._targets = (self.graph.version, info.pop("rotations", None))
        self.stats = {**self.stats, **info, "state": "exact", "mode": self._mode}
        return True

    # -- large graphs: subspace preview and two-level PCG (subspace.py) ---------------
    def _subspace(self):
        """Per graph: the B-spline subspace, P^H L P of both steps, the hop matrix."""
        if self._sub is None:
            g = self.graph
            H = subspace.spacing_for(g, subspace.SPACING * g_length(g), subspace.TAU)
            sub = subspace.Subspace(g, H, subspace.TAU)
            Ac = {1: sub.galerkin(self.L1), 2: sub.galerkin(self.L2)}
            e = np.vstack([g.formation_edges, g.motion_edges])
            adj = sp.coo_matrix((np.ones(len(e), np.int8), (e[:, 0], e[:, 1])), shape=(g.V, g.V))
            adj = (adj + adj.T + sp.eye(g.V, dtype=np.int8)).tocsr()
            self._sub = (sub, Ac, adj)
        return self._sub

    def _prepare_iterative(self, cols, labels, fixed_v, solve, nfixed):
        """Beyond DIRECT_LIMIT: point constraints eliminated, general rows by Lagrange
        multipliers; per step the reduced system of the subspace (the preview, and
        the PCG's coarse level) and per-individual block factors (the PCG's smoother)."""
        g = self.graph
        comp = g.component
        a, b = self._anchor_pairs
        in_solve = solve[comp]
        K = np.array(sorted(v for v in self.fixed if solve[comp[v]]), np.int64)
        free = in_solve.copy()
        free[K] = False
        spring = np.zeros(g.V, bool)
        for p in np.nonzero(solve & (nfixed < 2))[0]:
            spring[[a[p], b[p]]] = True
        spring &= free
        self._spring = spring
        sub, Ac, adj = self._subspace()
        Phi = subspace.local_responses(self.L1, adj, K, subspace.PATCH_HOPS)
        use = np.nonzero(solve[sub.col_piece])[0]
        Gam = None
        if cols:
            r = np.concatenate([vv for vv, _ in cols])
            c = np.concatenate([np.full(len(vv), j) for j, (vv, _) in enumerate(cols)])
            x = np.concatenate([cc for _, cc in cols])
            Gam = sp.csc_matrix((x, (r, c)), shape=(g.V, len(cols)))
        steps = {"K": K, "free": free, "fixed_idx": np.nonzero(~free)[0], "in_solve": in_solve,
                 "outside": np.nonzero(~in_solve)[0], "Gam": Gam,
                 "translate": dict(self._translate_vertex), "tau": None}
        for s, L in ((1, self.L1), (2, self.L2)):
            if s == 2 and not self.scale_compensation:
                continue
            dg = L.diagonal().real
            sA = float(dg.mean()) if dg.size and dg.mean() > 0 else 1.0
            sw = sA * spring
            red = subspace.Reduced(sub, Ac[s], L, K, Phi, sw, use, rows=Gam)
            # smoother: exact solves of each individual's trajectory block of L_FF
            C = L.tocoo()
            keep = (g.vagent[C.row] == g.vagent[C.col]) & free[C.row] & free[C.col]
            B = sp.csc_matrix((C.data[keep], (C.row[keep], C.col[keep])), shape=L.shape) \
                + sp.diags(np.where(free, sw, 1.0))
            del C, keep
            steps[s] = {"L": L, "sw": sw, "springs": bool(sw.any()), "red": red,
                        "smooth": Factored(B, ordering="mmd"), "Zg": None}
        self._steps = steps
        self._mode = "iterative"
        self._key = self._structure_key()
        steps["tau"] = self._prior_translation()

    def _point_targets(self, steps, hv):
        K = steps["K"]
        g = self.graph
        dK = np.array([self.fixed[v] for v in K], complex) - g.pos[K]
        return dK, hv[2 * len(K):]

    def _finish(self, steps, d):
        g = self.graph
        if len(steps["outside"]):
            d[steps["outside"]] = 0
        for p, v in steps["translate"].items():
            d[g.component == p] = self.fixed[v] - g.pos[v]
        return d

    def _warm_start(self, steps, hv):
        last = getattr(self, "_last_preview", None)
        if last is not None and last[0] == self._key:
            return last[1], last[2]
        return None, None

    def _iterative_step(self, steps, s, b, hv, preview, x0=None):
        """One step beyond DIRECT_LIMIT: the subspace minimizer (preview) or the exact
        one by PCG on the free block, warm-started (x0, else the subspace minimizer).
        Returns (d, (iterations, relative residual) or None)."""
        st = steps[s]
        red, L, sw = st["red"], st["L"], st["sw"]
        free, K, Gam = steps["free"], steps["K"], steps["Gam"]
        dK, hg = self._point_targets(steps, hv)
        rhs_b = b + sw * steps["tau"] if st["springs"] else b
        if preview:
            return self._finish(steps, red.solve(rhs_b, dK, hg, fast=True)), None
        g = self.graph
        dfix = np.zeros(g.V, complex)
        dfix[K] = dK

        fixed_idx = steps["fixed_idx"]

        def A(x):                                            # (L_FF + S) x on the free set
            y = subspace.matvec(L, x)
            if st["springs"]:
                y += sw * x
            y[fixed_idx] = 0
            return y
        S = st["smooth"]

        def M(r):                                            # two-grid: smooth, coarse, smooth
            y = S._direct(r)
            y = y + red.coarse(r - A(y))
            return y + S._direct(r - A(y))

        rhs = rhs_b - L @ dfix
        rhs[~free] = 0
        if x0 is None:
            x0 = red.solve(rhs_b, dK, hg)
        x0 = np.where(free, x0, 0)
        x, it, res = pcg(A, rhs, M, x0, RTOL)
        if Gam is not None:                                  # general rows: Schur complement
            if st["Zg"] is None:
                GF = Gam.toarray() * free[:, None]
                st["Zg"] = np.stack([pcg(A, GF[:, j], M, None, RTOL)[0] for j in range(GF.shape[1])], 1)
                Km = (GF.conj().T @ st["Zg"]).real
                try:
                    st["Zlu"] = lu_factor((Km + Km.T) / 2, check_finite=True)
                except (np.linalg.LinAlgError, ValueError):
                    self._raise_conflict(Gam.toarray(), self._labels[2 * len(K):], 0)
            GH = Gam.conj().T
            lam = lu_solve(st["Zlu"], hg - (GH @ dfix).real - (GH @ x).real)
            x = x + st["Zg"] @ lam
        return self._finish(steps, x + dfix), (it, res)

    # -- results -----------------------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        """(V,) complex edited positions of the last solve."""
        return self.graph.pos + self.d

    def intermediate(self) -> np.ndarray:
        """Step 1's graph G' of the last solve, (T, N, 2)."""
        return self.graph.to_array(self.graph.pos + self.d1)

    def energy(self, z=None, step: int = 1) -> float:
        """E1 (Eq. 4) or E2 (Eq. 9) of positions z (V,) complex (default: the last
        solve's).  E2 measures the spatial edges against the rigid fits of Eq. 8
        made in the last solve (Eq. 10: |u' - v' - r (u - v)|^2); before any
        solve, against the original's own edges (r = 1).  Each step of a solve
        minimizes its energy under the constraints.  (From the assembled
        quadratic forms: E = d^H L d - 2 Re(d^H b) + const.)"""
        if step not in (1, 2):
            raise StvizError(f"energy: step must be 1 or 2, got {step!r}")
        if self._graph_version != self.graph.version:
            self._build_energies()
        g = self.graph
        d = (self.positions if z is None else np.asarray(z, complex)) - g.pos
        L, extra = (self.L1, self._b_extra[1]) if step == 1 else (self.L2, self._b_extra[2])
        a = self.alpha if step == 1 else self.alpha2
        e = float(np.vdot(d, L @ d).real) + a * self._rest_T       # the original not at rest (§5)
        if extra is not None:
            e -= 2 * float(np.vdot(d, extra).real)
        if step == 2:
            version, r = getattr(self, "_targets", (None, None))
            if version == g.version and r is not None:
                e += float(-2 * np.vdot(d, self.fit.rhs_of(r)).real
                           + np.sum(self.fit.edge_norm2 * np.abs(r - 1) ** 2) / self.l2)
        return float(e)

    def constraint_residual(self, z=None) -> float:
        """Largest violation of any constraint (metres or m/s) at positions z."""
        z = self.positions if z is None else z
        r = [abs(z[v] - t) for v, t in self.fixed.items()]
        for c in self.general:
            r += list(np.abs((c.coeffs @ z[c.vertices]).real - c.rhs))
        return float(max(r)) if r else 0.0
