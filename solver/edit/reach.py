"""An edit's reach (issue 20 item 5): how far in time and space a constraint may
move the crowd; outside it the motion is held.

Without a reach, §4's solve moves every vertex of every piece a constraint
touches (a single drag translates its whole piece rigidly).  A reach (`Spec`:
`seconds` before and after, `metres` around) limits that: the vertices of the
touched pieces that no constraint's reach covers are *held* at their original
positions, and §4's two steps are solved for the others only -- the Dirichlet
restriction of Eq. 4 and Eq. 9 (unknowns: the inside vertices; the held ones
enter both steps' right-hand sides with a zero displacement, so each step is
L_FF d_F = b_F - L_FK d_K, with the general rows of §4 by Lagrange
multipliers).  Inside the reach the paper's solve is otherwise unchanged; a
set with no vertex held is solved by the editor's usual strategy, bit for bit.

How a reach is measured, from each constrained vertex c (of individual n, at
plane time t_c), for a vertex u of c's own piece at plane time t_u:

* time: |t_u - t_c| <= seconds (plane times, ``MotionGraph.times``);
* space: |z_u - z_n(t_u)| <= metres, where z_n(t_u) is individual n's own
  original position at u's plane (at its nearest plane where n is absent):
  the distance from the constrained individual *along its trajectory*, so the
  people walking beside it stay inside the reach while they walk with it.

A constraint's own vertices are always inside (a reach never makes a
constraint conflict with the holding); a general constraint's reach is the
union of its vertices'.  A reach is per constraint, with a default per scene
(`Reach.default`); a constraint without either reaches its whole piece, as
before.  Seconds and metres are each > 0 (inf: unlimited).

>>> from solver import MotionGraph
>>> from solver.dev.synth import marching_group
>>> from solver.edit import Constraints, Problem
>>> g = MotionGraph(marching_group(6, 301, seed=1))          # 11 planes, 66 vertices
>>> v = g.vertex(g.ids[0], 5)
>>> c = Constraints().with_point(v, "drag", g.pos[v] + 1)
>>> c = with_spec(c, Spec(seconds=2.0, metres=1.5), vertex=v)
>>> held = held_vertices(g, c)
>>> int(g.V - held.sum()), bool(held[v])                    # inside the reach
(20, False)
>>> prep = prepare(Problem(g), c)
>>> d = prep.solve(prep.targets(c)).d
>>> prep.mode, float(abs(d[held]).max()), round(float(abs(d[v] - 1)), 12)
('reach', 0.0, 0.0)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lu_factor

from ..errors import StvizError
from ..linsolve import Factored
from ..validate import show
from .diagnose import raise_conflict
from .elimination import EliminatedPrepared, _Responses
from .layout import Layout
from .prepared import Prepared
from .problem import spring_scale

#: A vertex moved by more than this (metres) counts as reached (`extent`).
MOVED_TOL = 1e-6
#: Plane times within this of a reach's bound are inside (seconds).
TIME_EPS = 1e-9


@dataclass(frozen=True)
class Spec:
    """One reach: seconds before and after the constrained plane, metres around
    the constrained individual (each > 0; inf: unlimited)."""
    seconds: float = math.inf
    metres: float = math.inf

    @property
    def key(self):
        return (float(self.seconds), float(self.metres))

    def entry(self) -> dict:
        """As a scene writes it: the finite keys ({seconds = inf} when both are
        unlimited: a constraint that reaches its whole piece in a scene with a
        default reach)."""
        out = {k: v for k, v in (("seconds", self.seconds), ("metres", self.metres))
               if math.isfinite(v)}
        return out or {"seconds": math.inf}

    def grown(self, step: float, what: str = "both", up: bool = True) -> "Spec":
        """This reach with seconds, metres or both times `step` (up) or divided by it."""
        f = (lambda x: x * step) if up else (lambda x: x / step)
        s, m = self.seconds, self.metres
        return Spec(f(s) if what in ("both", "seconds") else s, f(m) if what in ("both", "metres") else m)

    def __str__(self):
        f = lambda x, u: "any" if not math.isfinite(x) else f"{x:.3g} {u}"
        return f"reach {f(self.seconds, 's')}, {f(self.metres, 'm')}"


def check_spec(value, what) -> Spec:
    """A reach as a scene or a caller gives it: a table {seconds = S, metres = M}
    (either may be left out: unlimited), a Spec, or a pair (S, M).  Each must be
    a number > 0 (inf allowed); StvizError naming `what` otherwise."""
    if isinstance(value, Spec):
        value = {"seconds": value.seconds, "metres": value.metres}
    elif isinstance(value, (list, tuple)) and len(value) == 2:
        value = {"seconds": value[0], "metres": value[1]}
    if hasattr(value, "unwrap"):
        value = value.unwrap()
    if not isinstance(value, dict):
        raise StvizError(f"{what} must be a table {{seconds = S, metres = M}}, got {show(value)}")
    extra = sorted(set(value) - {"seconds", "metres"})
    if extra:
        raise StvizError(f"{what}: unknown key {show(extra[0])} (a reach has seconds and metres)")
    if not value:
        raise StvizError(f"{what} is empty: give seconds, metres or both (leave the reach out "
                         f"to reach the whole piece)")
    out = {}
    for k in ("seconds", "metres"):
        if k not in value:
            continue
        x = value[k]
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
            raise StvizError(f"{what} {k} must be a number, got {show(x)}")
        x = float(x)
        if math.isnan(x) or x <= 0:
            raise StvizError(f"{what} {k} must be > 0 (inf: unlimited), got {show(value[k])}: "
                             f"a reach of 0 or less would hold the constraint's own neighbours "
                             f"still; leave the reach out to reach the whole piece")
        out[k] = x
    return Spec(**out)


class Reach:
    """The reaches of one constraint set (an immutable value a Constraints holds).

    default : Spec or None (the scene's: constraints without their own);
    points : vertex -> Spec; general : LinearConstraint.key() -> Spec.
    """
    __slots__ = ("default", "points", "general", "_key")

    def __init__(self, default=None, points=None, general=None):
        self.default = default
        self.points = MappingProxyType(dict(points or {}))
        self.general = MappingProxyType(dict(general or {}))
        self._key = None

    @property
    def key(self):
        if self._key is None:
            self._key = (None if self.default is None else self.default.key,
                         tuple(sorted((v, s.key) for v, s in self.points.items())),
                         tuple(sorted((repr(k), s.key) for k, s in self.general.items())))
        return self._key

    def replaced(self, default=..., vertex=None, general=None, spec=None) -> "Reach":
        d = self.default if default is ... else default
        pts, gen = dict(self.points), dict(self.general)
        for table, k in ((pts, vertex), (gen, general)):
            if k is None:
                continue
            if spec is None:
                table.pop(k, None)
            else:
                table[k] = spec
        return Reach(d, pts, gen)

    def empty(self) -> bool:
        return self.default is None and not self.points and not self.general


def with_spec(constraints, spec, vertex=None, general=None, default=False):
    """`constraints` with reach `spec` (a Spec, or None: none of its own) on point
    vertex `vertex`, on the general constraint of key `general`, or (default=True)
    as the default of every constraint without one."""
    old = constraints.reach
    if old is None and spec is None:
        return constraints
    r = old or Reach()
    r = r.replaced(default=spec) if default else r.replaced(vertex=vertex, general=general, spec=spec)
    return constraints.with_reach(None if r.empty() else r)


def _items(constraints):
    """(vertices, Spec or None) per constraint of the set."""
    r = constraints.reach
    out = [(np.array([v]), r.points.get(v, r.default)) for v in constraints.points]
    out += [(c.vertices, r.general.get(c.key(), r.default)) for c in constraints.general]
    return out


def region(graph, c: int, spec: Spec) -> np.ndarray:
    """The vertices (sorted int array) that a constrained vertex `c`'s reach
    covers: its own piece, within `spec.seconds` of its plane's time and within
    `spec.metres` of its individual at their plane (module docstring)."""
    g = graph
    s = int(g.vsample[c])
    t = g.times
    lo = int(np.searchsorted(t, t[s] - spec.seconds - TIME_EPS, "left"))
    hi = int(np.searchsorted(t, t[s] + spec.seconds + TIME_EPS, "right")) - 1
    u = np.arange(g.plane_ptr[lo], g.plane_ptr[hi + 1])
    u = u[g.component[u] == g.component[c]]
    if math.isfinite(spec.metres) and len(u):
        u = u[np.abs(g.pos[u] - along(g, c, g.vsample[u])) <= spec.metres]
    return np.union1d(u, [c])


def along(graph, c: int, planes) -> np.ndarray:
    """(len(planes),) complex: where vertex c's individual originally is at each
    plane (at its nearest plane where it is absent)."""
    g = graph
    own = g.vertices_of(int(g.vagent[c]))
    have = g.vsample[own]
    k = np.clip(np.searchsorted(have, planes), 0, len(own) - 1)
    km = np.maximum(k - 1, 0)
    near = np.where(np.abs(have[km] - planes) < np.abs(have[k] - planes), km, k)
    return g.pos[own[near]]


def inside_mask(graph, constraints):
    """(V,) bool: the vertices some constraint's reach covers (a constraint
    without a reach covers its whole piece); None when the set has no reach."""
    if constraints.reach is None:
        return None
    g = graph
    inside = np.zeros(g.V, bool)
    whole = np.zeros(g.n_components, bool)
    for verts, spec in _items(constraints):
        if spec is None:
            whole[g.component[verts]] = True
            continue
        for c in verts:
            inside[region(g, int(c), spec)] = True
    inside |= whole[g.component]
    return inside


def held_vertices(graph, constraints):
    """(V,) bool: the vertices a reach holds -- on pieces some constraint touches,
    outside every constraint's reach; None when the set has no reach."""
    inside = inside_mask(graph, constraints)
    if inside is None:
        return None
    g = graph
    touched = np.zeros(g.n_components, bool)
    if constraints.points:
        touched[g.component[np.fromiter(constraints.points, np.int64)]] = True
    for c in constraints.general:
        touched[g.component[c.vertices]] = True
    return touched[g.component] & ~inside


class HeldLayout(Layout):
    """A Layout where the pieces holding a vertex by a reach are solved (never
    just translated: their held vertices are fixed, so the one point
    constraint does not move them rigidly)."""

    def __init__(self, graph, constraints, held):
        super().__init__(graph, constraints)
        g = graph
        hp = np.zeros(g.n_components, bool)
        hp[g.component[held]] = True
        self.held, self.held_pieces = held, hp
        if not any(hp[p] for p in self.translate):
            return
        self.translate = {p: v for p, v in self.translate.items() if not hp[p]}
        self.solve = self.solve | hp
        fixed_v = self.fixed_v
        self.K = fixed_v[self.solve[g.component[fixed_v]]] if len(fixed_v) else fixed_v
        points = constraints.points
        cols, labels = [], []
        for v in self.K:
            cols += [(np.array([v]), np.array([1.0 + 0j])), (np.array([v]), np.array([1j]))]
            lab = f"{points[int(v)][0]} of individual {g.ids[g.vagent[v]]} at plane {g.vsample[v] + 1}"
            labels += [lab, lab]
        self.cols = cols + self.general_cols
        self.labels = labels + self.general_labels
        self.n_points = 2 * len(self.K)


class ReachPrepared(Prepared):
    """§4's two steps restricted to the vertices inside the reach (module docstring).

    F : the free vertices solved (inside the reach, on solved pieces, not
    point-constrained); K : the point-constrained ones; held (V,) bool; steps:
    step -> (factor of L_FF (+ springs on pieces with no held vertex and fewer
    than two points, as elimination.py), L_FK, Z = M^-1 Gamma_F, Gamma_F^H,
    Gamma_K^H, the multipliers' LU or None, sA).
    """
    mode = "reach"

    def __init__(self, problem, constraints, layout):
        super().__init__(problem, constraints, layout)
        g = problem.graph
        lay = layout
        a, b = problem.anchors
        free = lay.solve[g.component] & ~lay.held
        free[lay.K] = False
        F, K = np.nonzero(free)[0], lay.K
        spring = np.zeros(g.V, bool)
        for p in np.nonzero(lay.solve & (lay.nfixed < 2) & ~lay.held_pieces)[0]:
            spring[[a[p], b[p]]] = True
        spring &= free
        self.F, self.K, self.spring = F, K, spring
        cols = lay.general_cols
        where = np.full(g.V, -1, np.int64)
        where[F] = np.arange(len(F))
        whereK = np.full(g.V, -1, np.int64)
        whereK[K] = np.arange(len(K))
        GF = np.zeros((len(F), len(cols)), complex)          # Gamma on F and K only: no (V, rows)
        GK = np.zeros((len(K), len(cols)), complex)
        for j, (vv, cc) in enumerate(cols):
            for arr, idx in ((GF, where), (GK, whereK)):
                m = idx[vv] >= 0
                np.add.at(arr[:, j], idx[vv][m], cc[m])
        steps = {}
        for s, L in problem.steps():
            sA = spring_scale(L)
            LF = sp.csr_matrix(L)[F]
            M = LF[:, F] + sp.diags(sA * spring[F])                 # L_FF (Eq. 4 or 9 on F)
            fac = None
            if len(F):
                fac = Factored(M.tocsc(), perm=steps[1][0].perm if s == 2 and steps[1][0] else None)
            Z = fac.solve(GF) if len(cols) and fac else np.zeros((len(F), len(cols)), complex)
            lu = None
            if len(cols):
                Km = (GF.conj().T @ Z).real
                try:
                    lu = lu_factor((Km + Km.T) / 2, check_finite=True)
                except (np.linalg.LinAlgError, ValueError):
                    Gc = np.zeros((g.V, len(cols)), complex) if g.V * len(cols) < 1 << 24 else None
                    if Gc is None:
                        raise StvizError("conflicting constraints inside the reach: "
                                         + "; ".join(sorted(set(lay.general_labels))[:3])) from None
                    Gc[F], Gc[K] = GF, GK
                    raise_conflict(Gc, lay.general_labels)
            steps[s] = (fac, LF[:, K].tocsr(), Z, GF.conj().T.copy(), GK.conj().T.copy(), lu, sA)
        self.steps = steps
        self._responses = _Responses()

    # the step is elimination's (a drag move's step 1 by its kept responses too):
    # the held vertices are outside F and K
    _step = EliminatedPrepared._step
    _free_step1 = EliminatedPrepared._free_step1

def prepare(problem, constraints, layout=None):
    """The reach's Prepared of `constraints` on `problem`, or None when the set
    holds no vertex (no reach, or every reach covers its piece): then the
    editor's usual strategy solves it, unchanged."""
    held = held_vertices(problem.graph, constraints)
    if held is None or not held.any():
        return None
    return ReachPrepared(problem, constraints, HeldLayout(problem.graph, constraints, held))


# -- how far an edit reached --------------------------------------------------------------
def extent(graph, constraints, d, tol: float = MOVED_TOL) -> dict:
    """How far the displacement `d` (V,) complex reached from the constraints:
    moved (vertices moved by more than `tol` metres), individuals (how many of
    them), seconds (the largest time from a moved vertex to the nearest
    constrained plane) and metres (the largest distance from a moved vertex to
    the nearest constrained individual at its plane, measured as a reach is)."""
    g = graph
    d = np.asarray(d, complex)
    moved = np.nonzero(np.abs(d) > tol)[0]
    verts = sorted(set(constraints.points) | {int(v) for c in constraints.general for v in c.vertices})
    out = {"moved": int(len(moved)), "individuals": int(len(np.unique(g.vagent[moved]))),
           "seconds": 0.0, "metres": 0.0}
    if not len(moved) or not verts:
        return out
    ts = np.full(len(moved), np.inf)
    ms = np.full(len(moved), np.inf)
    tm = g.times[g.vsample[moved]]
    for c in verts:
        ts = np.minimum(ts, np.abs(tm - g.times[g.vsample[c]]))
        ms = np.minimum(ms, np.abs(g.pos[moved] - along(g, c, g.vsample[moved])))
    out["seconds"], out["metres"] = float(ts.max()), float(ms.max())
    return out
