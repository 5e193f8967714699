"""Scene files (TOML): load, validate, save.  A scene is sources -> composition ->
constraints -> postprocess (solver.ops), a non-destructive layer over the
source data, replayed by solver.replay.run_scene:

    [scene]
    name = "two groups bumping"
    description = "..."          # optional: what the scene is (else the file's leading comment)
    figure = "Fig. 11"           # optional: the paper's figure it reproduces
    claim = "..."                # optional: what the paper claims it shows
    sample_every = 30            # frames between graph planes (default: 1 s)
    threshold = 0.45             # metres between individuals, for §6 and the review
    measurement_area = [[0, 0], [20, 0], [20, 8], [0, 8]]   # optional: convex, for the crowd measures

    [[clips]]                    # sources, each a file never rewritten
    name = "crowd"
    source = "motions/bumping.csv.gz"   # relative to this file
    fps = 30                            # needed for CSV; ETH/UCY default 2.5
    format = "csv"                      # optional: csv | ethucy | jupedsim
    window = [0, 450]                   # optional: frame rows [start, stop)
    agents = [1, 2, 3]                  # optional: the individuals of this clip
    interpolate = false                 # optional: fill gaps in presence
    start = 0                           # timeline frame of the clip's first frame
    translation = [0.0, 0.0]            # rigid transform local -> world (metres)
    angle = 0.0                         # radians, counter-clockwise

    [[obstacles]]                       # convex polygons and circles
    type = "circle"
    center = [5.0, 0.0]
    radius = 1.0

    [graph]                             # prune_factor, removed_edges / added_edges
    [solver]                            # alpha, beta, alpha2, beta2, scale_compensation

    [[compose]]                         # composition, in order (solver.compose)
    op = "split_group"
    clip = "crowd"
    agents = [1, 2, 3]

    [[constraints]]                     # the constraint layer (solver.ops)
    op = "pin"
    agent = [1, 5]
    sample = 0

    [[post]]                            # postprocess, in order (§6)
    op = "collisions"

An older file's single ``[[edits]]`` list is read as the three layers (each
entry by its op) and saved in the new sections.  Saving keeps the file's
comments and layout (tomlkit); entries of the constraint layer that did not
change are written back as they were, new constraints compactly (one entry
per kind and frame, with a list of agents).
"""
from __future__ import annotations

import copy
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .compose import Clip, Timeline
from .errors import StvizError
from .io import atomic_write_text, check_readable, read_motion
from .obstacles import ConvexPolygon, as_obstacles
from .ops import check_compose, check_constraint, check_post, kind_of
from .validate import (MAX_DISTANCE, MAX_FRAME, check_bool, check_fps, check_frame, check_id,
                       check_int, check_keys, check_list, check_number, check_pair, check_str,
                       check_table, show)

SECTIONS = {"scene", "clips", "obstacles", "graph", "solver", "compose", "constraints", "post",
            "edits"}
SCENE_KEYS = {"name", "description", "figure", "claim", "sample_every", "fps", "threshold",
              "measurement_area"}
CLIP_KEYS = {"name", "source", "format", "fps", "window", "agents", "start", "translation", "angle",
             "interpolate"}
GRAPH_KEYS = {"sample_every", "prune_factor", "removed_edges", "added_edges"}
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
    compose, constraints, post : the three edit layers, lists of plain dicts.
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

    def timeline(self) -> Timeline:
        """The sources on the timeline, before any composition."""
        return Timeline(self.clips)

    @property
    def edits(self) -> list:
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


#: Largest scene, review or edits file read (bytes): hand-written text; the
#: motions it points at are read by solver.io with their own limits.
MAX_SCENE_BYTES = 16 << 20


def read_text(path, what="scene file", limit=MAX_SCENE_BYTES) -> str:
    """The UTF-8 text of a small input file (a scene, a review, an edits file):
    StvizError naming the path for a missing or unreadable file, one larger
    than `limit` bytes (checked before reading) or one that is not UTF-8."""
    path = check_readable(path, what)
    try:
        size = path.stat().st_size
        if size > limit:
            raise StvizError(f"{path}: {size} bytes, larger than a {what} may be "
                             f"({limit >> 20} MB, solver.scenefile.MAX_SCENE_BYTES)")
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise StvizError(f"{path}: cannot read the {what}: {e.strerror or e}") from None
    if len(data) > limit:
        raise StvizError(f"{path}: larger than a {what} may be ({limit >> 20} MB)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise StvizError(f"{path}: not a UTF-8 text {what} ({e})") from None


def parse_toml(text: str, path, what="scene file", styled=False):
    """The TOML `text` as plain data (and, with styled, also tomlkit's
    style-keeping document): StvizError for invalid TOML, values nested too
    deeply (tomlkit stops at 100 levels, tomllib at the recursion limit) or
    integers of more than 4300 digits."""
    try:
        plain = tomllib.loads(text)
        if not styled:
            return plain
        import tomlkit
        return plain, tomlkit.parse(text)
    except RecursionError:
        raise StvizError(f"{path}: not a valid TOML {what} (values nested too deeply)") from None
    except ValueError as e:         # TOMLDecodeError, tomlkit's ParseError, a 5000-digit integer
        import re
        m = re.search(r"^(.*?)([0-9_]{4300,})", text, re.M)
        if m and not isinstance(e, tomllib.TOMLDecodeError):
            line = text.count("\n", 0, m.start()) + 1
            key = m.group(1).split("=")[0].strip() or "a value"
            raise StvizError(f"{path}: line {line}: {show(key)} is an integer of "
                             f"{len(m.group(2))} digits, beyond any count, frame or id") from None
        raise StvizError(f"{path}: not a valid TOML {what} ({str(e)[:200]})") from None


def load_scene(path) -> Scene:
    """Read and validate a scene file; sources are read (never written)."""
    text = read_text(path, "scene file")
    path = Path(path)
    plain, styled = parse_toml(text, path, "scene file", styled=True)
    return scene_from_doc(plain, path, styled=styled)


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
    graph = dict(check_keys(doc.get("graph", {}), GRAPH_KEYS, f"{where}: [graph]"))
    if "sample_every" in graph:
        sample_every = check_int(graph.pop("sample_every"), f"{where}: [graph] sample_every", lo=1,
                                 hi=MAX_FRAME)
    if graph.get("prune_factor") is not None:
        check_number(graph["prune_factor"], f"{where}: [graph] prune_factor", positive=True)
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
            raise StvizError(f"{where}: give the edits as [[compose]], [[constraints]] and [[post]], "
                             f"or as the older single [[edits]] list, not both")
        layers = split_edits(doc["edits"], where)
    checks = {"compose": check_compose, "constraints": check_constraint, "post": check_post}
    for key, entries in layers.items():
        for k, op in enumerate(entries):
            checks[key](op, f"{where}: {key}[{k}]")
    return Scene(path, styled, name, clips, obstacles, graph, solver, layers["compose"],
                 layers["constraints"], layers["post"], sample_every, threshold, description,
                 [dict(c) for c in clips_doc], area, figure, claim)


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


def scene_for_file(path, fps=None, window=None, sample_every=None, format=None) -> Scene:
    """A trajectory file as a one-clip scene (in memory: path None, no doc).
    window : (start, stop) rows of the file's motion, or None."""
    src = Path(path).resolve()
    clip = {"name": Path(path).name.split(".")[0] or "clip", "source": str(src)}
    if fps is not None:
        clip["fps"] = fps
    if format is not None:
        clip["format"] = format
    if window is not None:
        clip["window"] = [int(window[0]), int(window[1])]
    doc = {"scene": {"name": Path(path).name}, "clips": [clip]}
    if sample_every is not None:
        doc["scene"]["sample_every"] = int(sample_every)
    return scene_from_doc(doc, None)


def save_scene(scene: Scene, path=None, layer=None) -> Path:
    """Write the scene as TOML, atomically, keeping the file's comments and layout.
    `layer` (solver.ops.Layer) replaces the constraint entries, written back
    compactly (solver.ops.entries_of).  Never writes over a file read as input
    but the scene file itself; source paths are rewritten relative to the new
    file when it is elsewhere."""
    import tomlkit

    from .ops import entries_of

    if path is None and scene.path is None:
        raise StvizError("this scene has no file yet: give a path to save it to")
    path = Path(path or scene.path)
    here = (scene.path.parent if scene.path else Path(".")).resolve()
    there = path.resolve().parent
    doc = copy.deepcopy(scene.doc) if scene.doc is not None else tomlkit.document()
    if scene.doc is None:
        doc["scene"] = {k: v for k, v in (("name", scene.name), ("sample_every", scene.sample_every))
                        if v is not None}
        doc["clips"] = tomlkit.aot()
        for c in scene.clip_specs:
            doc["clips"].append(tomlkit.item(c))
    for c in doc.get("clips", []):
        src = Path(str(c["source"]))
        full = src if src.is_absolute() else here / src
        if not src.is_absolute() and there != here:      # keep pointing at the same file
            try:
                c["source"] = Path(os.path.relpath(full.resolve(), there)).as_posix()
            except ValueError:                            # another drive
                c["source"] = str(full.resolve())
    old = {}
    if "edits" in doc:                                    # the older single list
        for e in doc["edits"]:
            old.setdefault(kind_of(e), []).append(e)
        del doc["edits"]
    styled = {"compose": old.get("compose") or list(doc.get("compose", [])),
              "constraints": old.get("constraint") or list(doc.get("constraints", [])),
              "post": old.get("post") or list(doc.get("post", []))}
    constraints = scene.constraints if layer is None else entries_of(layer, scene.constraints)
    if scene.graph:
        g = doc.setdefault("graph", tomlkit.table())
        for k, v in scene.graph.items():
            if v is not None and _plain(g.get(k)) != _plain(v):
                g[k] = _plain(v)
    for key, entries in (("compose", scene.compose), ("constraints", constraints), ("post", scene.post)):
        if key in doc:
            del doc[key]
        if not entries:
            continue
        aot = tomlkit.aot()
        ident = {id(e): j for j, e in enumerate(getattr(scene, key))}
        for e in entries:
            j = ident.get(id(e))
            keep = styled[key][j] if j is not None and j < len(styled[key]) else None
            if keep is not None and _plain(keep) == _plain(e):
                aot.append(keep)
            else:
                t = tomlkit.table()
                for k, v in e.items():
                    t[k] = _plain(v)
                aot.append(t)
        doc[key] = aot
    atomic_write_text(path, tomlkit.dumps(doc), replacing=scene.path)
    return path


def _plain(x):
    """TOML-ready plain values: tuples to lists, numpy scalars to numbers, None dropped."""
    import numpy as np
    if hasattr(x, "unwrap"):
        x = x.unwrap()
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items() if v is not None}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x
