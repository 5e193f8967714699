"""The one validator of scene documents: the entries of the three layers
(composition, constraints, postprocess) and a whole scene given as plain data
(the TOML as read, or made in code) -> :class:`Scene`.  The numerical core
trusts what this module lets through; the primitives it checks with are
solver.validate's.

A scene is  sources -> composition -> constraints -> postprocess:

* **composition** (``[[compose]]``, in order): split_time, split_group, merge,
  stitch, duplicate, place, move, remove, rename (§3, §5; solver.compose);
* **constraints** (``[[constraints]]``): pin, drag, velocity, relative, line,
  path (a guide curve: solver.scene.path) (§4) -- a *layer* keyed by individual (its timeline id) and timeline frame
  (solver.scene.layer), solved together on the graph of the composed
  timeline, where each clip is a group with its own formation edges.  A later
  entry for the same key replaces an earlier one; ``release`` removes one;
* **postprocess** (``[[post]]``, in order): collisions, timewarp, postprocess
  (§6), holding every pin and drag where the constraints put it.

Constraint entries (``agent`` is the key scene files use for an individual)::

    op = "pin"                 # pin | drag | velocity | relative | line | path | release
    agent = 3                  # an id, a list of ids, or "all" (those present then)
    frame = 120                # a timeline frame on a graph plane, or sample = 4
    at = [1.0, 2.0]            # pin/drag target; one [x, y] per individual for a list
    by = [0.0, 5.0]            # ... or one offset from the original, for all
    clip = "lane"              # optional: ids and "all" are that clip's own
    reach = {seconds = 10, metres = 5}   # optional: how far it moves the crowd
                               # (solver.edit.reach; default [scene] reach, else its piece)

Without ``at`` or ``by`` a pin holds the original position.  An older file's
single ``[[edits]]`` list is read as the three layers, each entry by its op
(:func:`split_edits`).

>>> kind_of({"op": "pin", "agent": 1, "frame": 0})
'constraint'
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

from ..clip import Clip
from ..compose import OPS as COMPOSE_OPS
from ..compose import STITCH_OPTIONS, Timeline
from ..errors import StvizError
from ..io import read_motion
from ..edit.reach import check_spec
from ..post.obstacles import ConvexPolygon, as_obstacles
from ..validate import (MAX_DISTANCE, MAX_FRAME, check_bool, check_fps, check_frame, check_id,
                        check_int, check_keys, check_list, check_number, check_pair, check_point,
                        check_str, check_table, show)

POINT_OPS = ("pin", "drag")
GENERAL_OPS = ("velocity", "relative", "line")
CONSTRAINT_OPS = {
    "pin": ({"agent"}, {"sample", "frame", "at", "by", "clip", "reach"}),
    "drag": ({"agent"}, {"sample", "frame", "at", "by", "clip", "reach"}),
    "release": ({"agent"}, {"sample", "frame", "clip"}),
    "velocity": ({"agent", "velocity"}, {"sample", "frame", "clip", "reach"}),
    "relative": ({"agent", "other"}, {"sample", "frame", "offset", "clip", "reach"}),
    "line": ({"agent", "point", "direction"}, {"sample", "frame", "clip", "reach"}),
    # a guide curve (solver.scene.path): agent or group, frames = [A, B]
    "path": ({"points", "frames"}, {"agent", "group", "clip", "curve", "keep"}),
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
    if kind == "path":
        return _check_path(op, f"{where} (path)")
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
    if "reach" in op:
        check_spec(op["reach"], f"{where} reach")
    if many and kind in GENERAL_OPS:
        raise StvizError(f"{where}: {kind} takes one individual, got agent = {show(op['agent'])}")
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
                raise StvizError(f"{where}: 'at' needs one [x, y] per individual ({len(agents)}), "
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
            raise StvizError(f"{where}: relative position of individual {show(op['agent'])} to itself; "
                             f"name two different individuals")
    if kind == "line" and check_point(op["direction"], f"{where} direction") == 0:
        raise StvizError(f"{where}: line direction must be non-zero")
    return op


def _check_path(op: dict, where: str) -> dict:
    from .path import check_path
    if ("agent" in op) == ("group" in op):
        raise StvizError(f"{where}: give 'agent' (individuals) or 'group' (a clip's name), "
                         f"not {'both' if 'agent' in op else 'neither'}")
    if "agent" in op:
        _agents(op["agent"], f"{where} agent")
    else:
        check_str(op["group"], f"{where} group")
    if "clip" in op:
        check_str(op["clip"], f"{where} clip")
    return check_path(op, where)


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
    """A postprocess entry, checked (its options as solver.post.postprocess takes them)."""
    from ..post.postprocess import options_from_spec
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


# -- scene documents ------------------------------------------------------------------
SECTIONS = {"scene", "clips", "obstacles", "graph", "solver", "compose", "constraints", "post",
            "edits"}
SCENE_KEYS = {"name", "description", "figure", "claim", "sample_every", "fps", "threshold",
              "measurement_area", "walkable", "reach"}
CLIP_KEYS = {"name", "source", "format", "fps", "window", "agents", "start", "translation", "angle",
             "interpolate"}
GRAPH_KEYS = {"sample_every", "prune_factor", "prune_length", "removed_edges", "added_edges"}
SOLVER_KEYS = {"alpha", "beta", "alpha2", "beta2", "scale_compensation"}
LAYERS = ("compose", "constraints", "post")
#: Largest [solver] weight: the weights are relative (1 by default); at 1e308
#: the system's entries overflow and the factorization fails.
MAX_WEIGHT = 1e6


@dataclass
class Scene:
    """A parsed scene file (see the module docstring).

    path : the file (None for a scene made in memory, e.g. from a trajectory file);
    doc : the file as read (a style-preserving tomlkit document) or None;
    clips : the sources as placed clips; obstacles; graph / solver : options;
    compose, constraints, post : the three layers, lists of plain dicts (entries).
    """
    path: Path | None
    doc: object
    name: str
    clips: list
    obstacles: list
    graph: dict
    solver: dict
    compose: list = field(default_factory=list)
    constraints: list = field(default_factory=list)
    post: list = field(default_factory=list)
    sample_every: int | None = None
    threshold: float = 0.5
    description: str = ""
    clip_specs: list = field(default_factory=list)
    measurement_area: list | None = None     # convex polygon [[x, y], ...] for the crowd measures
    figure: str = ""
    claim: str = ""
    #: the walkable area (solver.post.walls.WalkableArea, radius unbound) or None;
    #: when given it is also the last of `obstacles`
    walkable: object = None
    #: pins and drags outside the walkable area are moved inside (--clamp), not refused
    clamp: bool = False
    reach: object = None                     # [scene] reach: solver.edit.reach.Spec or None

    def timeline(self) -> Timeline:
        """The sources on the timeline, before any composition."""
        return Timeline(self.clips)

    @property
    def operations(self) -> list:
        """All three layers in one list (composition, constraints, postprocess)."""
        return [*self.compose, *self.constraints, *self.post]

    @property
    def where(self) -> str:
        return str(self.path) if self.path else "scene"

    def with_layers(self, **layers) -> "Scene":
        """A copy with some of compose / constraints / post (and solver) replaced."""
        s = copy.copy(self)
        for k, v in layers.items():
            if k not in (*LAYERS, "solver"):
                raise StvizError(f"with_layers: no layer {k!r}")
            setattr(s, k, copy.deepcopy(list(v) if k != "solver" else dict(v)))
        return s


def split_edits(edits, where) -> dict:
    """An older scene's single [[edits]] list as the three layers."""
    out = {k: [] for k in LAYERS}
    check_list(edits, f"{where}: 'edits'")
    for k, op in enumerate(edits):
        check_table(op, f"{where}: edits[{k}]")
        try:
            kind = kind_of(op)
        except StvizError as e:
            raise StvizError(f"{where}: edits[{k}]: {e}") from None
        out[{"compose": "compose", "constraint": "constraints", "post": "post"}[kind]].append(op)
    return out


def scene_from_doc(doc: dict, path: Path | None = None, styled=None) -> Scene:
    """Validate a scene given as plain data (the TOML as read, or made in code)."""
    where = str(path) if path else "scene"
    base = path.parent if path else Path(".")
    check_keys(doc, SECTIONS, where)
    head = check_keys(doc.get("scene", {}), SCENE_KEYS, f"{where}: [scene]")
    name = check_str(head.get("name", path.stem if path else "scene"), f"{where}: [scene] name")
    description, figure, claim = (check_str(head[k], f"{where}: [scene] {k}")
                                  if head.get(k, "") != "" else ""
                                  for k in ("description", "figure", "claim"))
    default_fps = check_fps(head["fps"], f"{where}: [scene] fps") if "fps" in head else None
    sample_every = check_int(head["sample_every"], f"{where}: [scene] sample_every", lo=1,
                             hi=MAX_FRAME) if "sample_every" in head else None
    threshold = check_number(head.get("threshold", 0.5), f"{where}: [scene] threshold", positive=True,
                             hi=MAX_DISTANCE)
    reach = check_spec(head["reach"], f"{where}: [scene] reach") if "reach" in head else None
    area = None
    if "measurement_area" in head:
        try:                       # convex, as PedPy's measurement areas must be
            area = ConvexPolygon(head["measurement_area"], "measurement_area").points.tolist()
        except StvizError as e:
            raise StvizError(f"{where}: [scene] " + str(e).replace("obstacle 'measurement_area'",
                                                                   "measurement_area").replace("; split it into convex obstacles", "")) from None
    clips_doc = doc.get("clips")
    if not clips_doc:
        raise StvizError(f"{where}: needs at least one [[clips]] entry")
    check_list(clips_doc, f"{where}: 'clips' ([[clips]])")
    clips, read = [], {}          # one read per source file, however many clips cut it
    for k, c in enumerate(clips_doc):
        clips.append(_clip(c, f"{where}: clips[{k}]", k, base, default_fps, read))
    names = [c.name for c in clips]
    if len(set(names)) != len(names):
        raise StvizError(f"{where}: clip names must be unique, got {names}")
    obstacles = []
    for k, o in enumerate(check_list(doc.get("obstacles", []), f"{where}: 'obstacles'")):
        try:
            obstacles += as_obstacles([o])
        except StvizError as e:
            raise StvizError(f"{where}: obstacles[{k}]: {e}") from None
    walkable = scene_walkable(head, clips, base, where)
    if walkable is not None:
        obstacles.append(walkable)
    graph = dict(check_keys(doc.get("graph", {}), GRAPH_KEYS, f"{where}: [graph]"))
    if "sample_every" in graph:
        sample_every = check_int(graph.pop("sample_every"), f"{where}: [graph] sample_every", lo=1,
                                 hi=MAX_FRAME)
    if graph.get("prune_factor") is not None:
        check_number(graph["prune_factor"], f"{where}: [graph] prune_factor", positive=True)
    if graph.get("prune_length") is not None:      # metres: longer formation edges removed
        check_number(graph["prune_length"], f"{where}: [graph] prune_length", positive=True)
    for key in ("removed_edges", "added_edges"):
        for j, e in enumerate(check_list(graph.get(key, []), f"{where}: [graph] {key}")):
            w = f"{where}: [graph] {key}[{j}]"
            if not (isinstance(e, list) and len(e) == 3):
                raise StvizError(f"{w} must be [agent_a, agent_b, sample], got {show(e)}")
            check_id(e[0], w), check_id(e[1], w), check_int(e[2], f"{w} sample", lo=0, hi=MAX_FRAME)
    solver = dict(check_keys(doc.get("solver", {}), SOLVER_KEYS, f"{where}: [solver]"))
    for k, v in solver.items():
        if k == "scale_compensation":
            check_bool(v, f"{where}: [solver] scale_compensation")
        else:
            solver[k] = check_number(v, f"{where}: [solver] {k}", lo=0, hi=MAX_WEIGHT)
    layers = {k: [dict(e) if isinstance(e, dict) else e
                  for e in check_list(doc.get(k, []), f"{where}: '{k}'")] for k in LAYERS}
    if "edits" in doc:
        if any(layers.values()):
            raise StvizError(f"{where}: give the entries as [[compose]], [[constraints]] and [[post]], "
                             f"or as the older single [[edits]] list, not both")
        layers = split_edits(doc["edits"], where)
    checks = {"compose": check_compose, "constraints": check_constraint, "post": check_post}
    for key, entries in layers.items():
        for k, op in enumerate(entries):
            checks[key](op, f"{where}: {key}[{k}]")
    from .path import check_speed_warp
    check_speed_warp(layers["constraints"], layers["post"], where)
    return Scene(path, styled, name, clips, obstacles, graph, solver, layers["compose"],
                 layers["constraints"], layers["post"], sample_every, threshold, description,
                 [dict(c) for c in clips_doc], area, figure, claim, walkable, reach=reach)


def scene_walkable(head: dict, clips: list, base: Path, where: str):
    """The scene's walkable area (solver.post.walls.WalkableArea) or None.

    Precedence: ``[scene] walkable`` (WKT, or a GeoJSON file relative to the
    scene's folder) wins; otherwise the union of the walkable areas the clips'
    sources carry (JuPedSim geometry, a PedPy WalkableArea, a Vadere
    topography), each placed as its clip is (translation, angle)."""
    from ..io.walkable import read_walkable
    from ..post.walls import WalkableArea, source_walkable
    if "walkable" in head:
        return read_walkable(head["walkable"], base, f"{where}: [scene] walkable")
    found = []
    for c in clips:
        area = source_walkable(c.motion, f"{where}: clip {c.name!r} ({c.motion.source or 'source'})")
        if area is not None:
            geom = area.geometry
            if c.angle or c.translation:
                import shapely.affinity as aff
                geom = aff.rotate(geom, c.angle, origin=(0, 0), use_radians=True)
                geom = aff.translate(geom, c.translation.real, c.translation.imag)
            found.append((geom, area.source))
    if not found:
        return None
    import shapely
    geom = shapely.union_all([g for g, _ in found]) if len(found) > 1 else found[0][0]
    return WalkableArea(geom, name="walkable area", source=", ".join(src for _, src in found))


def _clip(c, where, k, base, default_fps, read) -> Clip:
    check_keys(c, CLIP_KEYS, where, required=("source",))
    src = Path(check_str(c["source"], f"{where} source"))
    src = src if src.is_absolute() else base / src
    try:
        found = src.exists()
    except OSError as e:             # a name too long, no search permission on a folder
        raise StvizError(f"{where}: source file {src}: {e.strerror or e}") from None
    if not found:
        raise StvizError(f"{where}: source file {src} not found")
    fps = c.get("fps", default_fps)
    if fps is not None:
        fps = check_fps(fps, f"{where} fps")
    fmt = check_str(c["format"], f"{where} format") if "format" in c else None
    interp = check_bool(c.get("interpolate", False), f"{where} interpolate")
    key = (str(src.resolve()), fps, fmt, interp)
    if key not in read:
        try:
            read[key] = read_motion(src, fps=fps, format=fmt, interpolate=interp)
        except StvizError as e:       # the reader names the file and line; say which clip
            if where.startswith("scene: "):       # a trajectory file opened as a scene: it is the clip
                raise
            raise StvizError(f"{where}: {e}") from None
    m = read[key]
    if "window" in c:
        w = c["window"]
        if not (isinstance(w, list) and len(w) == 2):
            raise StvizError(f"{where}: window must be [start, stop], got {show(w)}")
        m = m.window(check_int(w[0], f"{where} window", lo=0, hi=MAX_FRAME),
                     check_int(w[1], f"{where} window", lo=1, hi=MAX_FRAME))
    if "agents" in c:
        agents = check_list(c["agents"], f"{where} agents", nonempty=True)
        m = m.select([check_id(a, f"{where} agents[{j}]") for j, a in enumerate(agents)])
    name = check_str(c.get("name", f"clip{k + 1}"), f"{where} name")
    tr = check_pair(c.get("translation", [0.0, 0.0]), f"{where} translation")
    ang = check_number(c.get("angle", 0.0), f"{where} angle")
    start = check_frame(c.get("start", 0), f"{where} start")
    return Clip(m, name, start, complex(*tr), ang)
