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

    def _point(self, kind, agent, sample, at, what):
        v = self.graph.vertex(agent, sample)
        target = self.graph.pos[v] if at is None else check_point(at, f"{what} target of individual {agent}")
        self.points[int(v)] = (kind, complex(target))

    def pin(self, agent, sample, at=None):
        self._point("pin", agent, sample, at, "pin")

    def drag(self, agent, sample, xy):
        self._point("drag", agent, sample, xy, "drag")

    def constrain_velocity(self, agent, sample, velocity):
        self.general.append(C.velocity(self.graph, agent, sample, velocity))

    def constrain_relative(self, agent, other, sample, offset=None):
        self.general.append(C.relative(self.graph, agent, other, sample, offset))

    def constrain_line(self, agent, sample, point, direction):
        self.general.append(C.line(self.graph, agent, sample, point, direction))

    def constrain_linear(self, terms, rhs, label="linear constraint", real=False):
        self.general.append(C.linear(self.graph, terms, rhs, label, real))


def constraints_of(layer, resolver) -> Constraints:
    """The Constraints value of `layer` on `resolver`'s graph (StvizError naming a
    constraint that cannot be put: an unknown vertex, a target that is not a
    point, general rows given twice or in conflict)."""
    got = _Collect(resolver.graph)
    constrain(got, layer, resolver)
    out = Constraints(got.points)
    for c in got.general:
        out = out.with_general(c)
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
