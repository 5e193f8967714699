"""The constraint layer: the single map between a scene's (individual,
timeline frame) and a vertex of the graph of the composed timeline
(:class:`Resolver`), the resolved constraints keyed once (:class:`Constraint`,
:class:`Layer`), and the layer put on an Editor or written back as entries.
The entries are checked first by solver.scene.schema."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..compose import Timeline
from ..errors import StvizError
from ..validate import show
from ..edit.reach import check_spec
from .schema import POINT_OPS


# -- the constraint layer ---------------------------------------------------------------
@dataclass(frozen=True)
class Constraint:
    """One resolved constraint of the layer.

    kind  : pin, drag, velocity, relative, line or path.
    ``agent`` : the individual's timeline id (named as the scene key); path: a
            tuple of the followers' timeline ids;
    frame : timeline frame (a graph plane's; path: frame A as written).
    value : pin/drag: target (x, y) or None (the original position); velocity:
            (vx, vy); relative: (other id, offset or None); line: (point, direction);
            path: (frame B, points ((x, y), ...), curve, keep, who) with who
            ('group', name), ('agent', 'all', clip or None) or None (the ids)
            (solver.scene.path).
    origin : index of the scene entry it came from (None: made in a session).
    reach : its own reach (solver.edit.reach.Spec) or None (the scene's).
    """
    kind: str
    agent: object
    frame: int
    value: object = None
    origin: int | None = None
    reach: object = None

    @property
    def key(self):
        if self.kind in POINT_OPS:
            return ("point", str(self.agent), self.frame)
        if self.kind == "relative":
            return ("relative", str(self.agent), self.frame, str(self.value[0]))
        if self.kind == "line":      # several lines on one vertex all hold (or conflict)
            return ("line", str(self.agent), self.frame, self.value)
        if self.kind == "path":      # followers and frames A..B (a handle moved: the same key)
            return ("path", tuple(map(str, self.agent)), self.frame, self.value[0])
        return (self.kind, str(self.agent), self.frame)

    def same(self, other) -> bool:
        return (self.kind, str(self.agent), self.frame, self.value, self.reach) == \
            (other.kind, str(other.agent), other.frame, other.value, other.reach)


@dataclass
class Resolver:
    """Maps constraint entries onto a graph of a composed timeline: ids (timeline
    ids, or a clip's own ids with 'clip') and frames or samples to vertices."""
    timeline: Timeline
    graph: object
    by_id: dict = field(init=False)

    def __post_init__(self):
        g = self.graph
        self.by_id = {str(a): n for n, a in enumerate(g.ids)}
        self.local = {}
        tl_ids = self.timeline.ids()
        for name in self.timeline.names:
            local = self.timeline.clip(name).motion.ids
            self.local[name] = {str(a): t for a, t in zip(local, tl_ids[name])}
        self.frame_of_sample = g.sample_frames + g.motion.frame0
        self.sample_of_frame = {int(f): s for s, f in enumerate(self.frame_of_sample)}

    def frame(self, op, where) -> int:
        g = self.graph
        if "sample" in op:
            s = int(op["sample"])
            if not 0 <= s < g.T:
                raise StvizError(f"{where}: sample {s} outside 0..{g.T - 1} (the graph has "
                                 f"{g.T} planes)")
            return int(self.frame_of_sample[s])
        f = int(op["frame"])
        if f not in self.sample_of_frame:
            raise StvizError(f"{where}: frame {f} is not on a graph plane (planes every "
                             f"{g.sample_every} frames from frame {int(self.frame_of_sample[0])})")
        return f

    def tid(self, agent, where, clip=None):
        """The timeline id of `agent` (a clip's own id with `clip`)."""
        if clip is not None:
            if clip not in self.local:
                raise StvizError(f"{where}: no clip {show(clip)} (clips: {', '.join(self.local)})")
            t = self.local[clip].get(str(agent))
            if t is None:
                raise StvizError(f"{where}: no individual {show(agent)} in clip {show(clip)}")
            return t
        n = self.by_id.get(str(agent))
        if n is None:
            raise StvizError(f"{where}: no individual {show(agent)} in the timeline")
        return self.graph.ids[n]

    def vertex(self, tid, frame, where) -> int:
        g = self.graph
        n = self.by_id[str(tid)]
        s = self.sample_of_frame[frame]
        v = g.vid_at(s, n)
        if v < 0:
            raise StvizError(f"{where}: individual {show(tid)} is not present at frame {frame} "
                             f"(plane {s + 1})")
        return int(v)

    def agents(self, op, frame, where):
        a, clip = op["agent"], op.get("clip")
        if a == "all":
            s = self.sample_of_frame[frame]
            here = self.graph.vagent[self.graph.plane(s)]
            tids = [self.graph.ids[n] for n in here]
            if clip is not None:
                if clip not in self.local:
                    raise StvizError(f"{where}: no clip {show(clip)}")
                members = {str(t) for t in self.local[clip].values()}
                tids = [t for t in tids if str(t) in members]
            if not tids:
                raise StvizError(f"{where}: agent = \"all\" names nobody: no individual"
                                 + (f" of clip {show(clip)}" if clip else "")
                                 + f" is present at frame {frame}")
            return tids
        names = a if isinstance(a, list) else [a]
        return [self.tid(x, where, clip) for x in names]


class Layer(dict):
    """The constraint layer: {key: Constraint}; `made[k]` counts the constraints
    scene entry k made (to tell, on saving, whether it still holds all of them)."""

    def __init__(self, *args, made=None):
        super().__init__(*args)
        self.made = dict(made or {})

    def copy(self) -> "Layer":
        return Layer(self, made=self.made)

    def put(self, c: Constraint) -> None:
        self[c.key] = c

    def point(self, agent, frame):
        return self.get(("point", str(agent), int(frame)))


def resolve(entries, resolver: Resolver, where="constraints") -> Layer:
    """The constraint layer of `entries` (in order) on the resolver's graph,
    later entries replacing earlier ones for one key.  Every id, frame and
    presence is checked (StvizError naming the entry)."""
    g = resolver.graph
    layer = Layer()
    for k, op in enumerate(entries):
        w = f"{where}[{k}] ({op['op']})"
        if op["op"] == "path":
            c = resolve_path(op, resolver, w, k)
            layer[c.key] = c
            layer.made[k] = layer.made.get(k, 0) + 1
            continue
        frame = resolver.frame(op, w)
        tids = resolver.agents(op, frame, w)
        kind = op["op"]
        for j, t in enumerate(tids):
            v = resolver.vertex(t, frame, w)
            if kind == "release":
                layer.pop(("point", str(t), frame), None)
                continue
            if kind in POINT_OPS:
                if "at" in op:
                    xy = op["at"][j] if isinstance(op["agent"], list) else op["at"]
                    value = (float(xy[0]), float(xy[1]))
                elif "by" in op:
                    z = g.pos[v]
                    value = (float(z.real + op["by"][0]), float(z.imag + op["by"][1]))
                else:
                    value = None
            elif kind == "velocity":
                value = tuple(map(float, op["velocity"]))
            elif kind == "relative":
                other = resolver.tid(op["other"], w, op.get("clip"))
                resolver.vertex(other, frame, w)
                off = tuple(map(float, op["offset"])) if "offset" in op else None
                value = (other, off)
            else:
                value = (tuple(map(float, op["point"])), tuple(map(float, op["direction"])))
            reach = check_spec(op["reach"], f"{w} reach") if "reach" in op else None
            c = Constraint(kind, t, frame, value, k, reach)
            layer[c.key] = c
            layer.made[k] = layer.made.get(k, 0) + 1
    return layer


def resolve_path(op, resolver: Resolver, w: str, origin=None) -> Constraint:
    """The Constraint of a path entry (solver.scene.path): followers (timeline ids,
    present at every plane from frame A to B), the planes and the curve checked."""
    from .path import Curve, planes_between, targets
    a, b = (int(f) for f in op["frames"])
    samples = planes_between(resolver.frame_of_sample, a, b, w)
    first = int(resolver.frame_of_sample[samples[0]])
    group, clip = op.get("group"), op.get("clip")
    if group is not None:
        if group not in resolver.local:
            raise StvizError(f"{w} group: no group {show(group)} (groups: "
                             f"{', '.join(map(show, resolver.local))})")
        tids = resolver.agents({"agent": "all", "clip": group}, first, f"{w} group")
    else:
        if clip is not None and clip not in resolver.local:
            raise StvizError(f"{w} clip: no clip {show(clip)} (clips: "
                             f"{', '.join(map(show, resolver.local))})")
        tids = resolver.agents(op, first, f"{w} agent")
    curve = Curve(op["points"], op.get("curve", "polyline"))
    keep = op.get("keep", "frames")
    targets(resolver.graph, tids, samples, curve, keep, w)      # presence, a speed to keep
    pts = tuple((float(x), float(y)) for x, y in op["points"])
    who = ("group", group) if group is not None else \
        ("agent", "all", clip) if op["agent"] == "all" else None   # as written, for saving
    return Constraint("path", tuple(tids), a, (b, pts, op.get("curve", "polyline"), keep, who),
                      origin)


def path_planes(c: Constraint, resolver: Resolver) -> np.ndarray:
    """The plane indices a path constraint holds."""
    from .path import planes_between
    return planes_between(resolver.frame_of_sample, c.frame, c.value[0], "path")


def constrain(editor, layer: dict, resolver: Resolver, where="constraints") -> None:
    """Put the layer's constraints on `editor` (which holds none before)."""
    for c in layer.values():
        w = f"{where}[{c.origin}] ({c.kind})" if c.origin is not None else f"{c.kind} of individual {c.agent}"
        r = {} if c.reach is None else {"reach": c.reach}       # its own reach (issue 20)
        if c.kind == "path":
            from .path import Curve, planes_between, rows
            try:
                samples = planes_between(resolver.frame_of_sample, c.frame, c.value[0], w)
                for terms, rhs, label in rows(resolver.graph, list(c.agent), samples,
                                              Curve(c.value[1], c.value[2]), c.value[3], w):
                    editor.constrain_linear(terms, rhs, label)
            except StvizError as e:
                raise StvizError(str(e) if str(e).startswith(w) else f"{w}: {e}") from None
            continue
        s = resolver.sample_of_frame[c.frame]
        try:
            if c.kind == "pin":
                editor.pin(c.agent, s, at=c.value, **r)
            elif c.kind == "drag":
                editor.drag(c.agent, s, c.value, **r)
            elif c.kind == "velocity":
                editor.constrain_velocity(c.agent, s, c.value, **r)
            elif c.kind == "relative":
                editor.constrain_relative(c.agent, c.value[0], s, c.value[1], **r)
            elif c.kind == "line":
                editor.constrain_line(c.agent, s, c.value[0], c.value[1], **r)
        except StvizError as e:
            raise StvizError(f"{w}: {e}") from None


def held_points(layer: dict) -> list:
    """(timeline id, timeline frame) of every pin and drag: the postprocess keeps
    them where the constraints put them."""
    return [(c.agent, c.frame) for c in layer.values() if c.kind in POINT_OPS]


def entries_of(layer: Layer, entries) -> list:
    """The layer written back as entries, compactly: an original entry every one of
    whose constraints is still in the layer unchanged is kept as it was (its
    comments too, if it is a style-preserving table); the other constraints are
    grouped, one entry per kind and frame with a list of individuals."""
    alive: dict = {}
    for c in layer.values():
        alive.setdefault(c.origin, []).append(c)
    out, loose = [], [c for c in alive.get(None, [])]
    made: dict = {}
    for k, op in enumerate(entries):
        cs = alive.get(k, [])
        if not cs:
            continue
        if len(cs) == layer.made.get(k, -1):
            out.append(op)
        else:
            loose += cs
    for c in loose:
        if c.kind in POINT_OPS:
            made.setdefault((c.kind, c.frame, c.value is None, c.reach), []).append(c)
        else:
            out.append(_entry(c))
    for (kind, frame, bare, reach), cs in made.items():
        e = {"op": kind, "agent": [c.agent for c in cs] if len(cs) > 1 else cs[0].agent,
             "frame": int(frame)}
        if not bare:
            e["at"] = [list(c.value) for c in cs] if len(cs) > 1 else list(cs[0].value)
        if reach is not None:
            e["reach"] = reach.entry()
        out.append(e)
    return out


def _entry(c: Constraint) -> dict:
    e = {"op": c.kind, "agent": c.agent, "frame": int(c.frame)}
    if c.kind == "velocity":
        e["velocity"] = list(c.value)
    elif c.kind == "relative":
        e["other"] = c.value[0]
        if c.value[1] is not None:
            e["offset"] = list(c.value[1])
    elif c.kind == "line":
        e["point"], e["direction"] = list(c.value[0]), list(c.value[1])
    elif c.kind == "path":
        b, pts, curve, keep, who = c.value
        e = {"op": "path"}
        if who is not None and who[0] == "group":
            e["group"] = who[1]
        elif who is not None:                       # agent = "all" (of a clip)
            e["agent"] = "all"
            if who[2] is not None:
                e["clip"] = who[2]
        else:
            e["agent"] = list(c.agent) if len(c.agent) > 1 else c.agent[0]
        e.update(frames=[int(c.frame), int(b)], points=[list(p) for p in pts], curve=curve,
                 keep=keep)
    if c.reach is not None:
        e["reach"] = c.reach.entry()
    return e
