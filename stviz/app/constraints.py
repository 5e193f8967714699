"""The session's constraint layer as the editor's one Constraints value.

The layer (solver.scene.layer.Layer: (timeline id, timeline frame) -> Constraint) is
the one representation a session keeps; on each change the editor is handed
one `solver.edit.constraints.Constraints` built from it in one pass
(`Editor.set_constraints`), instead of clearing the editor and re-adding every
constraint one by one.  Errors name the constraint as before
(solver.scene.layer.constrain checks and words them).
"""
from __future__ import annotations

from solver.edit import constraints as C
from solver.edit.constraints import Constraints
from solver.scene.layer import constrain
from solver.validate import check_point


class _Collect:
    """Takes the editor's constraint calls (solver.scene.layer.constrain drives it) and
    gathers them: points vertex -> (kind, target), general rows in order."""

    def __init__(self, graph):
        self.graph = graph
        self.points: dict = {}
        self.general: list = []
        self.reach: dict = {}             # vertex or general row key -> its own reach

    def _point(self, kind, agent, sample, at, what, reach):
        v = self.graph.vertex(agent, sample)
        target = self.graph.pos[v] if at is None else check_point(at, f"{what} target of individual {agent}")
        self.points[int(v)] = (kind, complex(target))
        if reach is not None:
            self.reach[int(v)] = reach

    def pin(self, agent, sample, at=None, reach=None):
        self._point("pin", agent, sample, at, "pin", reach)

    def drag(self, agent, sample, xy, reach=None):
        self._point("drag", agent, sample, xy, "drag", reach)

    def _general(self, c, reach):
        self.general.append(c)
        if reach is not None:
            self.reach[c.key()] = reach

    def constrain_velocity(self, agent, sample, velocity, reach=None):
        self._general(C.velocity(self.graph, agent, sample, velocity), reach)

    def constrain_relative(self, agent, other, sample, offset=None, reach=None):
        self._general(C.relative(self.graph, agent, other, sample, offset), reach)

    def constrain_line(self, agent, sample, point, direction, reach=None):
        self._general(C.line(self.graph, agent, sample, point, direction), reach)

    def constrain_linear(self, terms, rhs, label="linear constraint", real=False):
        self.general.append(C.linear(self.graph, terms, rhs, label, real))


def constraints_of(layer, resolver, reach=None) -> Constraints:
    """The Constraints value of `layer` on `resolver`'s graph (StvizError naming a
    constraint that cannot be put: an unknown vertex, a target that is not a
    point, general rows given twice or in conflict); reach: the scene's default
    reach (solver.edit.reach.Spec) or None."""
    got = _Collect(resolver.graph)
    constrain(got, layer, resolver)
    out = Constraints(got.points)
    for c in got.general:
        out = out.with_general(c)
    if reach is not None or got.reach:
        from solver.edit.reach import Reach
        out = out.with_reach(Reach(reach, {k: v for k, v in got.reach.items() if isinstance(k, int)},
                                   {k: v for k, v in got.reach.items() if not isinstance(k, int)}))
    return out


def remove_constraint(session, key) -> None:
    """Take the constraint of layer `key` away from `session` (a path, or any
    other); one undo step.  StvizError when the layer has no such constraint."""
    from solver.errors import StvizError
    if key not in session.layer:
        raise StvizError(f"no constraint {key!r} in the layer")
    session.checkpoint([key])
    session.layer.pop(key)
    session._sync_editor()
    session._changed()


class EditorReads:
    """What a session's editor holds, read (part of stviz.app.session.Session)."""

    def pinned(self) -> list:
        """Vertices held by a pin."""
        return self.stage.editor.pinned()

    def dragged(self) -> list:
        """Vertices held by a drag."""
        return self.stage.editor.dragged()

    def constrained(self) -> set:
        """Vertices held by a point constraint (pin or drag)."""
        return self.stage.editor.constrained()

    @property
    def constraint_value(self):
        """The editor's current constraints (solver.edit.constraints.Constraints, an
        immutable value: a new one after every change)."""
        return self.stage.editor.constraints

    @property
    def n_constraints(self) -> int:
        """Point constraints plus general rows on the editor."""
        return self.stage.editor.n_constraints

    def constraint_residual(self) -> float:
        """Largest violation (metres, or m/s for a velocity) of any constraint by
        `positions` now: ~1e-12 after an exact solve, larger at a preview."""
        return self.stage.editor.constraint_residual()
