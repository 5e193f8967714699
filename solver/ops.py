"""The one vocabulary of scene edits, validated here and applied here, by the
replay (solver.replay), the editing session (stviz.session) and the CLI alike.

A scene is  sources -> composition -> constraints -> postprocess:

* **composition** (``[[compose]]``, in order): split_time, split_group, merge,
  stitch, duplicate, place, move, remove, rename (§3, §5; solver.compose);
* **constraints** (``[[constraints]]``): pin, drag, velocity, relative, line
  (§4) -- a *layer* keyed by individual (its timeline id) and timeline frame,
  solved together on the graph of the composed timeline, where each clip is
  a group with its own formation edges.  A later entry for the same key
  replaces an earlier one; ``release`` removes one;
* **postprocess** (``[[post]]``, in order): collisions, timewarp, postprocess
  (§6), holding every pin and drag where the constraints put it.

Constraint entries::

    op = "pin"                 # pin | drag | velocity | relative | line | release
    agent = 3                  # an id, a list of ids, or "all" (those present then)
    frame = 120                # a timeline frame on a graph plane, or sample = 4
    at = [1.0, 2.0]            # pin/drag target; one [x, y] per agent for a list
    by = [0.0, 5.0]            # ... or one offset from the original, for all
    clip = "lane"              # optional: ids and "all" are that clip's own

Without ``at`` or ``by`` a pin holds the original position.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .compose import OPS as COMPOSE_OPS
from .compose import STITCH_OPTIONS, Timeline, apply_op
from .errors import StvizError
from .validate import (MAX_FRAME, check_bool, check_frame, check_id, check_int, check_keys,
                       check_list, check_number, check_pair, check_point, check_str, check_table,
                       show)

POINT_OPS = ("pin", "drag")
GENERAL_OPS = ("velocity", "relative", "line")
CONSTRAINT_OPS = {
    "pin": ({"agent"}, {"sample", "frame", "at", "by", "clip"}),
    "drag": ({"agent"}, {"sample", "frame", "at", "by", "clip"}),
    "release": ({"agent"}, {"sample", "frame", "clip"}),
    "velocity": ({"agent", "velocity"}, {"sample", "frame", "clip"}),
    "relative": ({"agent", "other"}, {"sample", "frame", "offset", "clip"}),
    "line": ({"agent", "point", "direction"}, {"sample", "frame", "clip"}),
}
POST_OPS = ("collisions", "timewarp", "postprocess")


# -- validation ------------------------------------------------------------------------
def _kind(op, known, what, where) -> str:
    check_table(op, where)
    kind = op.get("op")
    if not isinstance(kind, str) or kind not in known:
        raise StvizError(f"{where}: unknown {what} op {show(kind)} (known: {', '.join(known)})")
    return kind


def _agents(value, what):
    if value == "all":
        return "all"
    if isinstance(value, list):
        check_list(value, what, nonempty=True)
        ids = [check_id(a, f"{what}[{k}]") for k, a in enumerate(value)]
        if len({str(a) for a in ids}) != len(ids):
            raise StvizError(f"{what} names an individual twice: {show(value)}")
        return ids
    return check_id(value, what)


def check_constraint(op: dict, where: str) -> dict:
    """A constraint entry, checked (types, ranges, the keys that go together)."""
    kind = _kind(op, CONSTRAINT_OPS, "constraint", where)
    req, opt = CONSTRAINT_OPS[kind]
    check_keys(op, req | opt | {"op"}, f"{where} ({kind})", required=sorted(req))
    if ("sample" in op) == ("frame" in op):
        raise StvizError(f"{where}: {kind} needs either 'sample' (a plane index) or 'frame' "
                         f"(a timeline frame), not {'both' if 'sample' in op else 'neither'}")
    if "sample" in op:
        check_int(op["sample"], f"{where} sample", lo=0, hi=MAX_FRAME)
    else:
        check_frame(op["frame"], f"{where} frame")
    agents = _agents(op["agent"], f"{where} agent")
    many = isinstance(agents, list) or agents == "all"
    if "clip" in op:
        check_str(op["clip"], f"{where} clip")
    if many and kind in GENERAL_OPS:
        raise StvizError(f"{where}: {kind} takes one agent, got {show(op['agent'])}")
    if "at" in op and "by" in op:
        raise StvizError(f"{where}: give 'at' (a target) or 'by' (an offset), not both")
    if kind == "drag" and "at" not in op and "by" not in op:
        raise StvizError(f"{where}: drag needs 'at' (a target) or 'by' (an offset)")
    if "at" in op:
        if agents == "all":
            raise StvizError(f"{where}: agent = \"all\" moves with 'by', not 'at'")
        if isinstance(agents, list):
            at = check_list(op["at"], f"{where} at")
            if len(at) != len(agents) or not all(isinstance(p, (list, tuple)) for p in at):
                raise StvizError(f"{where}: 'at' needs one [x, y] per agent ({len(agents)}), "
                                 f"got {show(op['at'])}")
            for k, p in enumerate(at):
                check_pair(p, f"{where} at[{k}]")
        else:
            check_pair(op["at"], f"{where} at")
    for k in ("by", "velocity", "offset", "point", "direction"):
        if k in op:
            check_pair(op[k], f"{where} {k}")
    if kind == "relative":
        check_id(op["other"], f"{where} other")
        if str(op["other"]) == str(op["agent"]):
            raise StvizError(f"{where}: relative position of agent {show(op['agent'])} to itself; "
                             f"name two different individuals")
    if kind == "line" and check_point(op["direction"], f"{where} direction") == 0:
        raise StvizError(f"{where}: line direction must be non-zero")
    return op


def _names(value, what, n=None):
    names = check_list(value, what, nonempty=True)
    for k, s in enumerate(names):
        check_str(s, f"{what}[{k}]")
    if len(set(names)) != len(names):
        raise StvizError(f"{what} names a clip twice: {show(value)}")
    if n is not None and len(names) != n:
        raise StvizError(f"{what} needs {n} names, got {show(value)}")
    return names


#: value checks of composition keys
_COMPOSE_VALUES = {
    "clip": lambda v, w: check_str(v, w),
    "name": lambda v, w: check_str(v, w),
    "names": lambda v, w: _names(v, w, 2),
    "frame": check_frame,
    "agents": lambda v, w: [check_id(a, f"{w}[{k}]") for k, a in enumerate(check_list(v, w, True))],
    "start": check_frame,
    "shift": check_frame,
    "translation": check_pair, "by": check_pair, "about": check_pair,
    "angle": lambda v, w: check_number(v, w), "rotate": lambda v, w: check_number(v, w),
    "alpha": lambda v, w: check_number(v, w, lo=0), "beta": lambda v, w: check_number(v, w, lo=0),
    "sample_every": lambda v, w: check_int(v, w, lo=1, hi=MAX_FRAME),
    "prune_factor": lambda v, w: check_number(v, w, positive=True),
    "blend_frames": lambda v, w: check_int(v, w, lo=1),
    "match": check_bool, "velocity_blend": check_bool,
    "align": lambda v, w: check_str(v, w, ("rigid", "translate", "none")),
    "joint": lambda v, w: check_str(v, w, ("interpolate", "intermediate")),
}


def check_compose(op: dict, where: str) -> dict:
    """A composition entry, checked."""
    kind = _kind(op, COMPOSE_OPS, "composition", where)
    _, req, opt = COMPOSE_OPS[kind]
    check_keys(op, req | opt | {"op"}, f"{where} ({kind})", required=sorted(req))
    for k, v in op.items():
        if k == "clips":
            names = _names(v, f"{where} clips", 2 if kind == "stitch" else None)
            if kind == "merge" and len(names) < 2:
                raise StvizError(f"{where}: merge needs two or more different clips, got {show(v)}")
        elif k in _COMPOSE_VALUES:
            _COMPOSE_VALUES[k](v, f"{where} {k}")
    assert set(STITCH_OPTIONS) <= set(_COMPOSE_VALUES)
    return op


def check_post(op: dict, where: str) -> dict:
    """A postprocess entry, checked (its options as solver.postprocess takes them)."""
    from .postprocess import options_from_spec
    kind = _kind(op, POST_OPS, "postprocess", where)
    if "sample_every" in op:
        check_int(op["sample_every"], f"{where} sample_every", lo=1, hi=MAX_FRAME)
    options_from_spec({k: v for k, v in op.items() if k not in ("op", "sample_every")},
                      where=f"{where} ({kind})")
    return op


def kind_of(op) -> str:
    """'compose', 'constraint' or 'post' for an entry (StvizError if none)."""
    k = op.get("op") if isinstance(op, dict) else None
    if isinstance(k, str) and k in COMPOSE_OPS:
        return "compose"
    if isinstance(k, str) and k in CONSTRAINT_OPS:
        return "constraint"
    if isinstance(k, str) and k in POST_OPS:
        return "post"
    known = sorted(set(COMPOSE_OPS) | set(CONSTRAINT_OPS) | set(POST_OPS))
    raise StvizError(f"unknown op {show(k)} (known: {', '.join(known)})")


# -- composition -------------------------------------------------------------------------
def compose(timeline: Timeline, ops, where="compose") -> Timeline:
    """Apply composition entries in order; errors name the entry."""
    for k, op in enumerate(ops):
        try:
            timeline = apply_op(timeline, {kk: (tuple(v) if kk == "translation" else v)
                                           for kk, v in op.items()})
        except StvizError as e:
            raise StvizError(f"{where}[{k}] ({op.get('op')}): {e}") from None
    return timeline


# -- the constraint layer ---------------------------------------------------------------
@dataclass(frozen=True)
class Constraint:
    """One resolved constraint of the layer.

    kind  : pin, drag, velocity, relative or line.
    agent : timeline id; frame : timeline frame (a graph plane's).
    value : pin/drag: target (x, y) or None (the original position); velocity:
            (vx, vy); relative: (other id, offset or None); line: (point, direction).
    origin : index of the scene entry it came from (None: made in a session).
    """
    kind: str
    agent: object
    frame: int
    value: object = None
    origin: int | None = None

    @property
    def key(self):
        if self.kind in POINT_OPS:
            return ("point", str(self.agent), self.frame)
        if self.kind == "relative":
            return ("relative", str(self.agent), self.frame, str(self.value[0]))
        if self.kind == "line":      # several lines on one vertex all hold (or conflict)
            return ("line", str(self.agent), self.frame, self.value)
        return (self.kind, str(self.agent), self.frame)

    def same(self, other) -> bool:
        return (self.kind, str(self.agent), self.frame, self.value) == \
            (other.kind, str(other.agent), other.frame, other.value)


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
        v = g.vid[s, n]
        if v < 0:
            raise StvizError(f"{where}: agent {show(tid)} is not present at frame {frame} "
                             f"(sample {s})")
        return int(v)

    def agents(self, op, frame, where):
        a, clip = op["agent"], op.get("clip")
        if a == "all":
            s = self.sample_of_frame[frame]
            here = np.nonzero(self.graph.vid[s] >= 0)[0]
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
            c = Constraint(kind, t, frame, value, k)
            layer[c.key] = c
            layer.made[k] = layer.made.get(k, 0) + 1
    return layer


def constrain(editor, layer: dict, resolver: Resolver, where="constraints") -> None:
    """Put the layer's constraints on `editor` (which holds none before)."""
    for c in layer.values():
        s = resolver.sample_of_frame[c.frame]
        w = f"{where}[{c.origin}] ({c.kind})" if c.origin is not None else f"{c.kind} of agent {c.agent}"
        try:
            if c.kind == "pin":
                editor.pin(c.agent, s, at=c.value)
            elif c.kind == "drag":
                editor.drag(c.agent, s, c.value)
            elif c.kind == "velocity":
                editor.constrain_velocity(c.agent, s, c.value)
            elif c.kind == "relative":
                editor.constrain_relative(c.agent, c.value[0], s, c.value[1])
            elif c.kind == "line":
                editor.constrain_line(c.agent, s, c.value[0], c.value[1])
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
    grouped, one entry per kind and frame with a list of agents."""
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
            made.setdefault((c.kind, c.frame, c.value is None), []).append(c)
        else:
            out.append(_entry(c))
    for (kind, frame, bare), cs in made.items():
        e = {"op": kind, "agent": [c.agent for c in cs] if len(cs) > 1 else cs[0].agent,
             "frame": int(frame)}
        if not bare:
            e["at"] = [list(c.value) for c in cs] if len(cs) > 1 else list(cs[0].value)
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
    return e
