"""Scene files (TOML): clips, obstacles, graph and solver options, and the
ordered edit list — a non-destructive layer over the source data.

    [scene]
    name = "two groups bumping"
    sample_every = 30            # frames between graph planes (default: 1 s)

    [[clips]]
    name = "crowd"
    source = "motions/bumping.csv.gz"   # relative to this file; never rewritten
    fps = 30                            # needed for CSV; ETH/UCY default 2.5
    format = "csv"                      # optional: csv | ethucy | jupedsim
    window = [0, 450]                   # optional: frame rows [start, stop)
    agents = [1, 2, 3]                  # optional: the individuals of this group
    start = 0                           # timeline frame of the clip's first frame
    translation = [0.0, 0.0]            # rigid transform local -> world (metres)
    angle = 0.0                         # radians, counter-clockwise

    [[obstacles]]
    type = "circle"                     # or "polygon" with points = [[x, y], ...]
    center = [5.0, 0.0]
    radius = 1.0

    [graph]
    prune_factor = 3.0
    removed_edges = [[a, b, sample], ...]
    added_edges = [[a, b, sample], ...]

    [solver]
    alpha = 1.0
    beta = 1.0
    scale_compensation = true

    [[edits]]                           # applied in order
    op = "pin"
    agent = 3                           # an id, a list of ids, or "all" (pin/drag/release)
    sample = 0

    [[edits]]
    op = "drag"
    agent = "all"
    sample = 14
    by = [0.0, 4.0]                     # an offset from the original ('at' for a target)

The edit list mixes three kinds of operation, applied in order:

* composition (solver.compose.OPS: split_time, split_group, merge, stitch,
  duplicate, place, move, remove, rename), acting on the clips;
* constraints (pin, drag, release, velocity, relative, line), collected and
  solved together (§4) when the list ends or the next composition or
  postprocess operation comes.  By default they act on one graph of the whole
  timeline (`agent` is a timeline id, `sample` a plane of that graph); with
  `clip = "name"` they act on that clip's own graph (the paper's groups);
* postprocess (collisions, timewarp, postprocess), §6 on the whole timeline,
  on a graph sampled every `sample_every` frames (default: the scene's; a
  finer one catches contacts between the editing planes); `timewarp` and
  `postprocess` re-time the motion, which then becomes one clip named
  "result".

`run_scene` replays the file; the same file gives the same result bit for bit.
"""
from __future__ import annotations

import copy
import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .compose import OPS as COMPOSE_OPS
from .compose import Clip, Timeline, apply_op
from .editor import Editor
from .errors import StvizError
from .graph import MotionGraph
from .io import atomic_write_text, check_readable, read_motion
from .motion import Motion
from .obstacles import as_obstacles

CONSTRAINT_OPS = {
    "pin": ({"agent"}, {"sample", "frame", "at", "clip"}),
    "drag": ({"agent"}, {"sample", "frame", "at", "by", "clip"}),
    "release": ({"agent"}, {"sample", "frame", "clip"}),
    "velocity": ({"agent", "velocity"}, {"sample", "frame", "clip"}),
    "relative": ({"agent", "other"}, {"sample", "frame", "offset", "clip"}),
    "line": ({"agent", "point", "direction"}, {"sample", "frame", "clip"}),
}
POST_OPS = {"collisions", "timewarp", "postprocess"}

FRAME_ROUNDS = 3   # collision re-runs when the written frames still come too close

SECTIONS = {"scene", "clips", "obstacles", "graph", "solver", "edits"}
SCENE_KEYS = {"name", "description", "sample_every", "fps", "threshold"}
CLIP_KEYS = {"name", "source", "format", "fps", "window", "agents", "start", "translation", "angle",
             "interpolate"}
GRAPH_KEYS = {"sample_every", "prune_factor", "removed_edges", "added_edges"}
SOLVER_KEYS = {"alpha", "beta", "alpha2", "beta2", "scale_compensation"}


def _check_keys(table, allowed, where):
    if not isinstance(table, dict):
        raise StvizError(f"{where} must be a table, got {type(table).__name__}")
    for k in table:
        if k not in allowed:
            raise StvizError(f"{where}: unknown key {k!r} (known: {', '.join(sorted(allowed))})")


def _num(v, where, lo=None, integer=False, positive=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise StvizError(f"{where} must be a number, got {v!r}")
    if integer and int(v) != v:
        raise StvizError(f"{where} must be an integer, got {v!r}")
    if not math.isfinite(v) or (lo is not None and v < lo) or (positive and v <= 0):
        raise StvizError(f"{where} out of range: {v!r}")
    return int(v) if integer else float(v)


def _pair(v, where):
    if not (isinstance(v, (list, tuple)) and len(v) == 2):
        raise StvizError(f"{where} must be a pair [x, y], got {v!r}")
    return [_num(v[0], where), _num(v[1], where)]


@dataclass
class Scene:
    """A parsed scene file (see the module docstring).  `doc` is the TOML as
    read; `edits` the ordered edit list (plain dicts)."""
    path: Path | None
    doc: dict
    name: str
    clips: list
    obstacles: list
    graph: dict
    solver: dict
    edits: list
    sample_every: int | None = None
    threshold: float = 0.5

    def timeline(self) -> Timeline:
        return Timeline(self.clips)

    def to_doc(self) -> dict:
        """The scene as a TOML-ready dict, with the current edit list and graph options."""
        doc = copy.deepcopy(self.doc)
        doc["edits"] = copy.deepcopy(self.edits)
        if self.graph:
            doc["graph"] = {**doc.get("graph", {}), **copy.deepcopy(self.graph)}
        return doc


def load_scene(path) -> Scene:
    """Read and validate a scene file; sources are loaded, nothing is written."""
    path = check_readable(path, "scene file")
    try:
        text = path.read_bytes()
    except OSError as e:
        raise StvizError(f"{path}: cannot read scene file ({e.strerror or e})") from None
    try:
        doc = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise StvizError(f"{path}: not a valid TOML scene file ({e})") from None
    return scene_from_doc(doc, path)


def scene_from_doc(doc: dict, path: Path | None = None) -> Scene:
    where = str(path) if path else "scene"
    base = path.parent if path else Path(".")
    _check_keys(doc, SECTIONS, where)
    head = doc.get("scene", {})
    _check_keys(head, SCENE_KEYS, f"{where}: [scene]")
    default_fps = _num(head["fps"], f"{where}: [scene] fps", positive=True) if "fps" in head else None
    sample_every = _num(head["sample_every"], f"{where}: [scene] sample_every", lo=1, integer=True) \
        if "sample_every" in head else None
    threshold = _num(head.get("threshold", 0.5), f"{where}: [scene] threshold", positive=True)
    for key in ("name", "description"):
        if key in head and not isinstance(head[key], str):
            raise StvizError(f"{where}: [scene] {key} must be a string, got {head[key]!r}")
    clips_doc = doc.get("clips")
    if not clips_doc:
        raise StvizError(f"{where}: needs at least one [[clips]] entry")
    if not isinstance(clips_doc, list):
        raise StvizError(f"{where}: 'clips' must be an array of tables ([[clips]])")
    clips = []
    read = {}                     # one read per source file, however many clips cut it
    for k, c in enumerate(clips_doc):
        cw = f"{where}: clips[{k}]"
        _check_keys(c, CLIP_KEYS, cw)
        if "source" not in c:
            raise StvizError(f"{cw}: needs 'source' (a trajectory file)")
        src = Path(c["source"])
        src = src if src.is_absolute() else base / src
        if not src.exists():
            raise StvizError(f"{cw}: source file {src} not found")
        fps = c.get("fps", default_fps)
        if fps is not None:
            fps = _num(fps, f"{cw} fps", positive=True)
        key = (str(src.resolve()), fps, c.get("format"), bool(c.get("interpolate", False)))
        if key not in read:
            read[key] = read_motion(src, fps=fps, format=key[2], interpolate=key[3])
        m = read[key]
        if "window" in c:
            w = c["window"]
            if not (isinstance(w, list) and len(w) == 2):
                raise StvizError(f"{cw}: window must be [start, stop], got {w!r}")
            m = m.window(_num(w[0], f"{cw} window", lo=0, integer=True),
                         _num(w[1], f"{cw} window", lo=1, integer=True))
        if "agents" in c:
            if not isinstance(c["agents"], list) or not c["agents"]:
                raise StvizError(f"{cw}: agents must be a non-empty list of ids")
            m = m.select(c["agents"])
        name = c.get("name", f"clip{k + 1}")
        if not isinstance(name, str):
            raise StvizError(f"{cw}: name must be a string")
        tr = _pair(c.get("translation", [0.0, 0.0]), f"{cw} translation")
        ang = _num(c.get("angle", 0.0), f"{cw} angle")
        start = _num(c.get("start", 0), f"{cw} start", integer=True)
        clips.append(Clip(m, name, start, complex(*tr), ang))
    names = [c.name for c in clips]
    if len(set(names)) != len(names):
        raise StvizError(f"{where}: clip names must be unique, got {names}")
    obs_doc = doc.get("obstacles", [])
    if not isinstance(obs_doc, list):
        raise StvizError(f"{where}: 'obstacles' must be an array of tables ([[obstacles]])")
    obstacles = []
    for k, o in enumerate(obs_doc):
        try:
            obstacles += as_obstacles([o])
        except StvizError as e:
            raise StvizError(f"{where}: obstacles[{k}]: {e}") from None
    graph = dict(doc.get("graph", {}))
    _check_keys(graph, GRAPH_KEYS, f"{where}: [graph]")
    if "sample_every" in graph:
        sample_every = _num(graph.pop("sample_every"), f"{where}: [graph] sample_every", lo=1, integer=True)
    if "prune_factor" in graph:
        _num(graph["prune_factor"], f"{where}: [graph] prune_factor", positive=True)
    for key in ("removed_edges", "added_edges"):
        for e in graph.get(key, []):
            if not (isinstance(e, list) and len(e) == 3):
                raise StvizError(f"{where}: [graph] {key} entries are [agent_a, agent_b, sample], got {e!r}")
    solver = dict(doc.get("solver", {}))
    _check_keys(solver, SOLVER_KEYS, f"{where}: [solver]")
    for k, v in solver.items():
        if k == "scale_compensation":
            if not isinstance(v, bool):
                raise StvizError(f"{where}: [solver] scale_compensation must be true or false")
        else:
            _num(v, f"{where}: [solver] {k}", lo=0)
    edits = doc.get("edits", [])
    if not isinstance(edits, list):
        raise StvizError(f"{where}: 'edits' must be an array of tables ([[edits]])")
    for k, op in enumerate(edits):
        _check_edit(op, f"{where}: edits[{k}]")
    return Scene(path, doc, head.get("name", path.stem if path else "scene"), clips, obstacles,
                 graph, solver, [dict(e) for e in edits], sample_every, threshold)


def _check_edit(op, where):
    if not isinstance(op, dict) or "op" not in op:
        raise StvizError(f"{where}: an edit is a table with an 'op' key")
    kind = op["op"]
    if kind in CONSTRAINT_OPS:
        req, opt = CONSTRAINT_OPS[kind]
        missing = sorted(req - set(op))
        if missing:
            raise StvizError(f"{where}: {kind} needs {missing[0]!r}")
        _check_keys(op, req | opt | {"op"}, f"{where} ({kind})")
        if "sample" not in op and "frame" not in op:
            raise StvizError(f"{where}: {kind} needs 'sample' (a plane index) or 'frame'")
        for k in ("at", "by", "velocity", "offset", "point", "direction"):
            if k in op:
                _pair(op[k], f"{where} {k}")
        if kind == "drag" and ("at" in op) == ("by" in op):
            raise StvizError(f"{where}: drag needs either 'at' (a target) or 'by' (an offset)")
        many = isinstance(op["agent"], list) or op["agent"] == "all"
        if many and kind not in ("pin", "drag", "release"):
            raise StvizError(f"{where}: {kind} takes one agent, got {op['agent']!r}")
        if many and "at" in op:
            raise StvizError(f"{where}: several agents move together with 'by', not 'at'")
    elif kind in COMPOSE_OPS:
        fn, req, opt = COMPOSE_OPS[kind]
        missing = sorted(req - set(op))
        if missing:
            raise StvizError(f"{where}: {kind} needs {missing[0]!r}")
        _check_keys(op, req | opt | {"op"}, f"{where} ({kind})")
    elif kind in POST_OPS:
        from .postprocess import options_from_spec
        if "sample_every" in op:
            _num(op["sample_every"], f"{where} sample_every", lo=1, integer=True)
        options_from_spec({k: v for k, v in op.items() if k not in ("op", "sample_every")},
                          where=f"{where} ({kind})")
    else:
        known = sorted(set(CONSTRAINT_OPS) | set(COMPOSE_OPS) | POST_OPS)
        raise StvizError(f"{where}: unknown op {kind!r} (known: {', '.join(known)})")


def save_scene(scene: Scene, path=None) -> Path:
    """Write the scene (with its current edit list) as TOML, atomically.  Refuses
    to write over any file read as input but the scene file itself."""
    import os

    import tomli_w
    path = Path(path or scene.path)
    here = (scene.path.parent if scene.path else Path(".")).resolve()
    there = path.resolve().parent
    doc = scene.to_doc()
    for c in doc.get("clips", []):
        src = Path(c["source"])
        full = src if src.is_absolute() else here / src
        if not src.is_absolute() and there != here:      # keep pointing at the same file
            try:
                c["source"] = Path(os.path.relpath(full.resolve(), there)).as_posix()
            except ValueError:                            # another drive
                c["source"] = str(full.resolve())
    atomic_write_text(path, tomli_w.dumps(_plain(doc)), replacing=scene.path)
    return path


def _plain(x):
    """TOML-ready: tuples to lists, numpy scalars to Python numbers, drop None."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items() if v is not None}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


# -- running ----------------------------------------------------------------------
@dataclass
class Stage:
    """One solve of collected constraints: its graph, editor and timings."""
    clip: str | None
    graph: MotionGraph
    editor: Editor
    seconds: float
    held: list = field(default_factory=list)   # (timeline id, timeline frame) of its point constraints


@dataclass
class SceneResult:
    scene: Scene
    original: Motion                 # the timeline before any edit
    timeline: Timeline               # after every edit
    stages: list = field(default_factory=list)
    post: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def motion(self) -> Motion:
        return self.timeline.motion()


def timeline_ids(tl: Timeline):
    """timeline id -> (clip name, local id)."""
    out = {}
    for name, ids in tl.ids().items():
        for tid, lid in zip(ids, tl.clip(name).motion.ids):
            out[tid] = (name, lid)
            out.setdefault(str(tid), (name, lid))
    return out


def _sample_of(op, g: MotionGraph, where):
    if "sample" in op:
        return _num(op["sample"], f"{where} sample", lo=0, integer=True)
    f = _num(op["frame"], f"{where} frame", integer=True) - g.motion.frame0
    hit = np.nonzero(g.sample_frames == f)[0]
    if not len(hit):
        raise StvizError(f"{where}: frame {op['frame']} is not a sampled plane "
                         f"(planes every {g.sample_every} frames from {g.motion.frame0})")
    return int(hit[0])


def _agents_of(op, g: MotionGraph, s: int):
    """The individuals an op names: one id, a list of ids, or "all" (those present
    at the op's plane)."""
    a = op["agent"]
    if a == "all":
        return [g.ids[n] for n in np.nonzero(g.vid[s] >= 0)[0]]
    return a if isinstance(a, list) else [a]


def check_agents(op: dict, ids, where, clip_name=None) -> None:
    """Every individual a constraint edit names (one id, a list, or "all") is in
    `ids` (a mapping or set of ids, compared as read or as text)."""
    agent = op["agent"]
    names = agent if isinstance(agent, list) else ([] if agent == "all" else [agent])
    if "other" in op:
        names = list(names) + [op["other"]]
    for a in names:
        if a not in ids and str(a) not in ids:
            raise StvizError(f"{where}: no individual {a!r}"
                             + (f" in clip {clip_name!r}" if clip_name else ""))


def apply_constraint(ed: Editor, op: dict, agent, where):
    """One constraint edit on the editor; errors name the edit (`where`)."""
    try:
        _apply_constraint(ed, op, agent, where)
    except StvizError as e:
        msg = str(e)
        raise StvizError(msg if msg.startswith(where) else f"{where}: {msg}") from None


def _apply_constraint(ed: Editor, op: dict, agent, where):
    g = ed.graph
    s = _sample_of(op, g, where)
    kind = op["op"]
    if kind in ("pin", "drag", "release") and (isinstance(agent, list) or agent == "all"):
        for a in _agents_of(op, g, s):
            _apply_constraint(ed, {**op, "agent": a}, a, where)
        return
    if kind == "pin":
        ed.pin(agent, s, at=op.get("at"))
    elif kind == "drag":
        if "by" in op:
            z = g.pos[g.vertex(agent, s)]
            ed.drag(agent, s, (z.real + op["by"][0], z.imag + op["by"][1]))
        else:
            ed.drag(agent, s, op["at"])
    elif kind == "release":
        ed.release(agent, s)
    elif kind == "velocity":
        ed.constrain_velocity(agent, s, op["velocity"])
    elif kind == "relative":
        ed.constrain_relative(agent, op["other"], s, op.get("offset"))
    elif kind == "line":
        ed.constrain_line(agent, s, op["point"], op["direction"])


def graph_for(scene: Scene, motion: Motion, sample_every=None) -> MotionGraph:
    g = MotionGraph(motion, sample_every=sample_every or scene.sample_every,
                    prune_factor=scene.graph.get("prune_factor"))
    ids = set(map(str, motion.ids))
    for key, fn in (("removed_edges", g.remove_edge), ("added_edges", g.add_edge)):
        for a, b, s in scene.graph.get(key, []):
            if str(a) in ids and str(b) in ids:
                fn(a, b, s)
    return g


def write_back(tl: Timeline, motion: Motion) -> Timeline:
    """Split an edited timeline motion back into its clips (positions only)."""
    first = tl.span()[0]
    col = 0
    clips = []
    for c in tl.clips:
        n = c.motion.n_agents
        rows = slice(c.start - first, c.stop - first)
        clips.append(c.with_placed(motion.positions[rows, col:col + n]))
        col += n
    return Timeline(clips)


def held_points(res: SceneResult) -> list:
    """(timeline id, timeline frame) of every pin and drag solved so far: the
    postprocess keeps them where the edit put them."""
    return [p for st in res.stages for p in st.held]


def run_scene(scene: Scene, progress=None) -> SceneResult:
    """Replay the scene's edit list (see the module docstring)."""
    t0 = time.perf_counter()
    say = progress or (lambda msg: None)
    tl = scene.timeline()
    res = SceneResult(scene, tl.motion(), tl)
    pending = []

    def flush():
        nonlocal tl
        if not pending:
            return
        groups = {}
        for k, op in pending:
            groups.setdefault(op.get("clip"), []).append((k, op))
        for clip_name, ops in groups.items():
            t = time.perf_counter()
            if clip_name is None:
                m = tl.motion()
                ids = timeline_ids(tl)
            else:
                c = tl.clip(clip_name)
                m = c.placed()
                ids = {a: (clip_name, a) for a in m.ids}
            g = graph_for(scene, m)
            ed = Editor(g, **scene.solver)
            for k, op in ops:
                where = f"{scene.path or 'scene'}: edits[{k}] ({op['op']})"
                check_agents(op, ids, where, clip_name)
                apply_constraint(ed, op, op["agent"], where)
            say(f"solving {len(ed.fixed) + len(ed.general)} constraints on {g}")
            ed.solve()
            edited = g.displaced_motion(ed.positions)
            if clip_name is None:
                tids, first = list(g.ids), g.motion.frame0
            else:
                tids, first = tl.ids()[clip_name], c.start
            held = [(tids[g.vagent[v]], int(first + g.sample_frames[g.vsample[v]])) for v in ed.fixed]
            if clip_name is None:
                tl = write_back(tl, edited)
            else:
                tl = tl.replace(clip_name, [c.with_placed(edited.positions)])
            res.stages.append(Stage(clip_name, g, ed, time.perf_counter() - t, held))
        pending.clear()

    for k, op in enumerate(scene.edits):
        kind = op["op"]
        if kind in CONSTRAINT_OPS:
            pending.append((k, op))
        elif kind in COMPOSE_OPS:
            flush()
            say(f"{kind} {op.get('clip') or op.get('clips')}")
            tl = apply_op(tl, {kk: (tuple(v) if kk == "translation" else v) for kk, v in op.items()})
        else:
            flush()
            say(f"{op['op']} on the timeline")
            t = time.perf_counter()
            tl, pr, g = apply_post(scene, tl, op, original=res.original, held=held_points(res))
            res.post.append({"op": op["op"], "graph": g, "result": pr, "seconds": time.perf_counter() - t})
    flush()
    res.timeline = tl
    res.seconds = time.perf_counter() - t0
    return res


def positions_at(g: MotionGraph, motion: Motion) -> np.ndarray:
    """(V,) complex: where each vertex's individual is in `motion` at that
    timeline frame (matched by id and frame number); the graph's own position
    where `motion` has no such individual, frame or position."""
    col = {str(a): i for i, a in enumerate(motion.ids)}
    agent_col = np.array([col.get(str(a), -1) for a in g.ids], np.int64)
    rows = (g.sample_frames + g.motion.frame0 - motion.frame0)[g.vsample]
    cols = agent_col[g.vagent]
    ok = (rows >= 0) & (rows < motion.n_frames) & (cols >= 0)
    out = g.pos.copy()
    P = motion.positions[rows[ok], cols[ok]]
    z = P[:, 0] + 1j * P[:, 1]
    fine = np.isfinite(z)
    out[np.nonzero(ok)[0][fine]] = z[fine]
    return out


def same_frames(a: Motion, b: Motion) -> bool:
    """The two motions have the same individuals on the same frames."""
    return a.positions.shape == b.positions.shape and list(a.ids) == list(b.ids) \
        and a.frame0 == b.frame0


def _held_vertices(g: MotionGraph, held) -> list:
    """The vertices of g at the (timeline id, timeline frame) pairs `held`."""
    m = g.motion
    row = {int(f): k for k, f in enumerate(g.sample_frames + m.frame0)}
    ids = {str(a): n for n, a in enumerate(m.ids)}
    hv = []
    for a, f in held or ():
        k, n = row.get(int(f)), ids.get(str(a))
        if k is not None and n is not None and g.vid[k, n] >= 0:
            hv.append(int(g.vid[k, n]))
    return hv


def apply_post(scene: Scene, tl: Timeline, op: dict, progress=None, original=None, held=()):
    """One postprocess edit ('collisions', 'timewarp', 'postprocess') on timeline `tl`.

    progress : callable(stage, iteration, info) -> False to cancel (solver.postprocess);
    original : the motion before editing (its speeds are what the time warp
               restores), used where it has the same ids and frames as `tl`;
    held     : (timeline id, timeline frame) pairs kept fixed: the pins and drags
               of the edits before.
    Returns (new timeline, PostprocessResult, graph)."""
    from .postprocess import options_from_spec, postprocess
    opts = options_from_spec({k: v for k, v in op.items() if k not in ("op", "sample_every")},
                             where=op["op"])
    opts.setdefault("obstacles", scene.obstacles)
    opts.setdefault("threshold", scene.threshold)
    if op["op"] == "collisions":
        opts.update(timewarp=False, resample=False)
    elif op["op"] == "timewarp":
        opts.update(threshold=1e-6, obstacles=[])
    g = graph_for(scene, tl.motion(), op.get("sample_every"))
    z0 = positions_at(g, original) if original is not None and same_frames(original, g.motion) else None
    hv = _held_vertices(g, held)
    pr = postprocess(g, g.pos, progress=progress, original=z0, held=hv or None, **opts)
    if pr.motion is not None:
        return Timeline([Clip(pr.motion, "result", tl.span()[0])]), pr, g
    out = g.displaced_motion(pr.positions)
    if op["op"] == "collisions":
        # The pass makes the straight segments between planes safe; the written
        # frames keep the source's detail between planes, which can come closer.
        # Check them, and re-run from the result with the threshold raised by
        # the shortfall (as postprocess does for its splines), a few rounds.
        from .postprocess import check_frames
        thr = opts["threshold"]
        for _ in range(FRAME_ROUNDS):
            fc = check_frames(out, opts["threshold"], opts["obstacles"])
            if (fc["pair_frames"] == 0 and fc["inside_frames"] == 0) or not pr.collisions.converged:
                break
            if fc["pair_frames"]:
                thr += 1.5 * (opts["threshold"] - fc["closest"])
            clr = opts.get("clearance", 0.0) + (1.5 * fc["deepest"] + 1e-3 if fc["inside_frames"] else 0.0)
            again = postprocess(g, pr.positions, progress=progress, original=z0, held=hv or None,
                                **{**opts, "threshold": thr, "clearance": clr,
                                   "patience": min(opts.get("patience", 200), 20),
                                   "max_seconds": min(opts.get("max_seconds", 60.0), 10.0)})
            if not again.collisions.converged:
                break
            pr = again
            out = g.displaced_motion(pr.positions)
    return write_back(tl, out), pr, g
