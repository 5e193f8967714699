"""The constraints of one edit, as an immutable value keyed once, by vertex (§4).

Two kinds, both linear in the vertex positions z (complex, one per vertex):

* a point constraint (pin or drag) holds one vertex at a target: z_v = t;
* a general linear constraint is real rows Re(sum_k c_jk z_{v_k}) = r_j
  (velocity, relative position, line, a user's linear combination; §4's
  "general linear constraints", the §6 collision rows).

`Constraints` is a value: every edit returns a new one and never changes the
old, so a solve in a worker thread can hold the set it was asked for while the
main thread changes the constraints (issue 18).  Its `key` (which vertices and rows are
constrained) decides what a strategy factors; its `values` (the targets and
right-hand sides) are all a prepared solve needs per move.

>>> import numpy as np
>>> c = Constraints().with_point(3, "pin", 1 + 2j).with_point(5, "drag", 0j)
>>> c.without_point(3).vertices, c.vertices
((5,), (3, 5))
>>> c.with_point(5, "drag", 1j).key == c.key      # a drag move: same structure
True
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from ..errors import StvizError
from ..validate import check_point

POINT_KINDS = ("pin", "drag")


@dataclass(frozen=True, eq=False)
class LinearConstraint:
    """Rows Re(sum_k coeffs[j, k] * z[vertices[k]]) = rhs[j] on positions z.

    vertices : (k,) int, distinct and sorted; coeffs : (m, k) complex;
    rhs : (m,) float (metres, or m/s for a velocity); label : how an error names
    it; edit : the plain-dict entry that says it again (for saving).
    """
    label: str
    vertices: np.ndarray
    coeffs: np.ndarray
    rhs: np.ndarray
    edit: dict = field(default_factory=dict)

    def key(self):
        """Which rows these are (not their right-hand side)."""
        return (self.label, self.vertices.tobytes(), self.coeffs.tobytes())


def make_linear(label, verts, coeffs, rhs, edit) -> LinearConstraint:
    """A LinearConstraint with terms on one vertex added up; StvizError when a
    coefficient or right-hand side is not finite or a row's terms cancel."""
    verts = np.asarray(verts, np.int64)
    coeffs = np.atleast_2d(np.asarray(coeffs, complex))
    rhs = np.atleast_1d(np.asarray(rhs, float))
    if not (np.all(np.isfinite(coeffs)) and np.all(np.isfinite(rhs))):
        raise StvizError(f"{label}: coefficients and right-hand side must be finite")
    uniq, inv = np.unique(verts, return_inverse=True)
    merged = np.zeros((coeffs.shape[0], len(uniq)), complex)
    for j, k in enumerate(np.asarray(inv).ravel()):
        merged[:, k] += coeffs[:, j]
    scale = np.abs(coeffs).max(axis=1)
    dead = np.abs(merged).max(axis=1) <= 1e-12 * np.maximum(scale, 1e-300)
    if dead.any():
        raise StvizError(f"{label}: its terms cancel (every coefficient sums to zero), "
                         f"so it constrains nothing; name two different vertices")
    for a in (uniq, merged, rhs):
        a.setflags(write=False)
    return LinearConstraint(label, uniq, merged, rhs, edit)


def complex_rows(a, rhs):
    """sum_k a_k z_k = rhs (complex) as two real rows: (coeffs (2, k), rhs (2,))."""
    a = np.asarray(a, complex)
    return np.stack([a, -1j * a]), np.array([complex(rhs).real, complex(rhs).imag])


class Constraints:
    """An immutable set of point and general constraints on one graph's vertices.

    points : vertex -> (kind, target) with kind 'pin' or 'drag' and target
        complex (metres), in the order they were first put (re-putting a vertex
        keeps its place, as a dict does);
    general : tuple of LinearConstraint;
    reach : solver.edit.reach.Reach or None (how far each constraint reaches;
        None: every constraint reaches its whole piece, §4 as the paper has it).
    Every `with_*`/`without_*` returns a new set.
    """
    __slots__ = ("_points", "_general", "_key", "_reach")

    def __init__(self, points=None, general=(), reach=None):
        self._points = MappingProxyType(dict(points or {}))
        self._general = tuple(general)
        self._reach = reach
        self._key = None

    # -- reading ---------------------------------------------------------------------
    @property
    def points(self):
        """Read-only mapping vertex -> (kind, target)."""
        return self._points

    @property
    def general(self) -> tuple:
        return self._general

    @property
    def reach(self):
        return self._reach

    @property
    def vertices(self) -> tuple:
        """Point-constrained vertices, sorted."""
        return tuple(sorted(self._points))

    def targets(self) -> dict:
        """vertex -> target (complex), in insertion order."""
        return {v: t for v, (_, t) in self._points.items()}

    def kinds(self) -> dict:
        return {v: k for v, (k, _) in self._points.items()}

    def __len__(self):
        return len(self._points) + len(self._general)

    @property
    def key(self) -> tuple:
        """The structure: which vertices are held and which rows are given."""
        if self._key is None:
            self._key = (tuple(sorted(self._points)), tuple(c.key() for c in self._general))
            if self._reach is not None:              # the reach decides what is held
                self._key += (self._reach.key,)
        return self._key

    def same(self, other: "Constraints") -> bool:
        """Same structure and the same targets and right-hand sides (kinds aside)."""
        if other is self:
            return True
        if self.key != other.key:
            return False
        if any(self._points[v][1] != other._points[v][1] for v in self._points):
            return False
        return all(np.array_equal(a.rhs, b.rhs) for a, b in zip(self._general, other._general))

    # -- changing (a new set each time) -----------------------------------------------
    def with_point(self, vertex: int, kind: str, target) -> "Constraints":
        if kind not in POINT_KINDS:
            raise StvizError(f"a point constraint is pin or drag, not {kind!r}")
        pts = dict(self._points)
        pts[int(vertex)] = (kind, complex(target))
        return Constraints(pts, self._general, self._reach)

    def without_point(self, vertex: int) -> "Constraints":
        pts = dict(self._points)
        pts.pop(int(vertex), None)
        return Constraints(pts, self._general, self._reach)

    def with_general(self, c: LinearConstraint) -> "Constraints":
        """Add rows; StvizError if the same rows are there already (the same
        right-hand side: given twice; another: a conflict, named with the gap)."""
        from .diagnose import check_repeat
        key = c.key()
        for old in self._general:
            if old.key() == key:
                check_repeat(old, c)
        return Constraints(self._points, self._general + (c,), self._reach)

    def with_reach(self, reach) -> "Constraints":
        """The same constraints with reaches `reach` (solver.edit.reach.Reach or None)."""
        return Constraints(self._points, self._general, reach)



# -- general rows from what a user says (individual ids and plane indices) -------------------
def velocity(graph, agent, sample, vel) -> LinearConstraint:
    """(z_{s+1} - z_s) / dt = vel (m/s) for individual `agent` at plane `sample` (the
    backward difference at its last plane).  Labels show planes 1-based, as the
    view does ("plane 1" is sample 0)."""
    g = graph
    vel = check_point(vel, f"velocity of individual {agent}")
    s = int(sample)
    g.vertex(agent, s)                     # present there (the error names the plane)
    a, b = (s, s + 1)
    i = g.motion.index_of(agent)
    if s + 1 >= g.T or g.vid_at(s + 1, i) < 0:
        a, b = s - 1, s
        if s < 1 or g.vid_at(s - 1, i) < 0:
            near = " or ".join(f"plane {k + 1}" for k in (s - 1, s + 1) if 0 <= k < g.T)
            why = f"the individual is not at {near} either" if near else "the graph has one plane"
            raise StvizError(f"velocity of individual {agent} at plane {s + 1}: a velocity needs "
                             f"the individual at a neighbouring plane, and {why}")
    rows, rhs = complex_rows([-1 / g.dt, 1 / g.dt], vel)
    return make_linear(f"velocity of individual {agent} at plane {s + 1}",
                       [g.vertex(agent, a), g.vertex(agent, b)], rows, rhs,
                       {"op": "velocity", "agent": agent, "sample": s, "velocity": [vel.real, vel.imag]})


def relative(graph, agent, other, sample, offset=None) -> LinearConstraint:
    """z_agent - z_other = offset (m; default: the original offset) at plane `sample`."""
    g = graph
    va, vb = g.vertex(agent, sample), g.vertex(other, sample)
    if va == vb:
        raise StvizError(f"relative position of individual {agent} to itself at plane {int(sample) + 1}: "
                         f"name two different individuals")
    off = g.pos[va] - g.pos[vb] if offset is None else \
        check_point(offset, f"offset of individual {agent} from {other}")
    rows, rhs = complex_rows([1, -1], off)
    return make_linear(f"relative position of individual {agent} to {other} at plane {int(sample) + 1}",
                       [va, vb], rows, rhs,
                       {"op": "relative", "agent": agent, "other": other, "sample": int(sample),
                        "offset": [off.real, off.imag]})


def line(graph, agent, sample, point, direction) -> LinearConstraint:
    """Keep individual `agent` at plane `sample` on the line through `point` along `direction`:
    Re(conj(n) z) = Re(conj(n) p) with n the unit normal (one row, metres)."""
    v = graph.vertex(agent, sample)
    p = check_point(point, "line point")
    dvec = check_point(direction, "line direction")
    if abs(dvec) == 0:
        raise StvizError(f"line direction for individual {agent} must be non-zero")
    n = 1j * dvec / abs(dvec)
    label = (f"line constraint on individual {agent} at plane {int(sample) + 1} (through "
             f"({p.real:.6g}, {p.imag:.6g}) along ({dvec.real:.6g}, {dvec.imag:.6g}))")
    return make_linear(label, [v],
                       [[np.conj(n)]], [(np.conj(n) * p).real],
                       {"op": "line", "agent": agent, "sample": int(sample),
                        "point": [p.real, p.imag], "direction": [dvec.real, dvec.imag]})


def linear(graph, terms, rhs, label="linear constraint", real=False) -> LinearConstraint:
    """sum of coeff * z over terms (individual id, plane index, coeff) = rhs; complex coefficients
    act on x + iy, and with real=True only the real part is constrained."""
    verts = [graph.vertex(a, s) for a, s, _ in terms]
    coef = np.array([complex(c) for _, _, c in terms])
    if real:
        rows, r = coef[None, :], [complex(rhs).real]
    else:
        rows, r = complex_rows(coef, rhs)
    return make_linear(label, verts, rows, r,
                       {"op": "linear", "terms": [[a, s, [complex(c).real, complex(c).imag]]
                                                  for a, s, c in terms],
                        "rhs": [complex(rhs).real, complex(rhs).imag], "real": bool(real)})
