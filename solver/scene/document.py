"""Scene files (TOML): load, validate, save.  A scene is sources -> composition ->
constraints -> postprocess (solver.scene.schema), a non-destructive layer over the
source data, replayed by solver.scene.replay.run_scene:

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

    [graph]                             # prune_factor, prune_length (m), removed_edges / added_edges
    [solver]                            # alpha, beta, alpha2, beta2, scale_compensation

    [[compose]]                         # composition, in order (solver.compose)
    op = "split_group"
    clip = "crowd"
    agents = [1, 2, 3]

    [[constraints]]                     # the constraint layer (solver.scene.layer)
    op = "pin"
    agent = [1, 5]
    sample = 0

    [[post]]                            # postprocess, in order (§6)
    op = "collisions"

An older file's single ``[[edits]]`` list is read as the three layers (each
entry by its op) and saved in the new sections.  Saving keeps the file's
comments and layout (tomlkit); entries of the constraint layer that did not
change are written back as they were, new constraints compactly (one entry
per kind and frame, with a list of individuals in ``agent``).
"""
from __future__ import annotations

import copy
import os
import tomllib
from pathlib import Path

from ..errors import StvizError
from ..io import atomic_write_text, check_readable
from ..validate import show
from .layer import entries_of
from .schema import Scene, kind_of, scene_from_doc

#: Largest scene, review or older edits file read (bytes): hand-written text; the
#: motions it points at are read by solver.io with their own limits.
MAX_SCENE_BYTES = 16 << 20


def read_text(path, what="scene file", limit=MAX_SCENE_BYTES) -> str:
    """The UTF-8 text of a small input file (a scene, a review, an older edits file):
    StvizError naming the path for a missing or unreadable file, one larger
    than `limit` bytes (checked before reading) or one that is not UTF-8."""
    path = check_readable(path, what)
    try:
        size = path.stat().st_size
        if size > limit:
            raise StvizError(f"{path}: {size} bytes, larger than a {what} may be "
                             f"({limit >> 20} MB, solver.scene.document.MAX_SCENE_BYTES)")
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
    `layer` (solver.scene.layer.Layer) replaces the constraint entries, written back
    compactly (solver.scene.layer.entries_of).  Never writes over a file read as input
    but the scene file itself; source paths are rewritten relative to the new
    file when it is elsewhere."""
    import tomlkit

    if path is None and scene.path is None:
        raise StvizError("this scene has no file yet: give a path to save it to")
    path = Path(path or scene.path)
    here = (scene.path.parent if scene.path else Path(".")).resolve()
    there = path.resolve().parent
    doc = copy.deepcopy(scene.doc) if scene.doc is not None else tomlkit.document()
    if scene.doc is None:
        doc["scene"] = {k: v for k, v in (("name", scene.name), ("sample_every", scene.sample_every))
                        if v is not None}
        if len(scene.clip_specs) < len(scene.clips):      # a motion in memory has no source to name
            spec_names = {str(c.get("name", "")) for c in scene.clip_specs}
            missing = [c.name for c in scene.clips if c.name not in spec_names] or [scene.clips[0].name]
            raise StvizError(f"scene {scene.name!r}: clip {missing[0]!r} is a motion in memory with no "
                             f"source file, so a saved scene could not be opened again; write the motion "
                             f"first (solver.io.write_csv) and open that file")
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
    if "graph" in doc:          # an edge option the scene no longer has (issue 20: the view's edges)
        for k in [k for k in doc["graph"] if k != "sample_every" and scene.graph.get(k) is None]:
            del doc["graph"][k]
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
                    v = _plain(v)
                    if isinstance(v, dict):          # e.g. reach = {seconds = 10, metres = 5}
                        inline = tomlkit.inline_table()
                        inline.update(v)
                        v = inline
                    t[k] = v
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
