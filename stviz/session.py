"""The one editing session (no VTK, no numerics): a scene, its composed
timeline, the graph and editor holding the live constraint layer, the
postprocess, undo/redo and saving.  `stviz view`, `stviz shot`, `stviz apply`
and scripts open scenes through it; it runs the replay's own functions
(solver.scene.replay), so what it shows is what replaying the saved file gives.

A trajectory file opens as a one-clip scene; saving writes a TOML scene (by
default ``./NAME.scene.toml``, never over the source), which opening the
trajectory file again continues.  An older ``NAME.edits.json`` is read once
and converted.

Every change is one undo step: a constraint gesture (pins, a drag, releases),
a composition, a postprocess entry.  Constraints stay live through
composition (they are keyed by individual and timeline frame, and follow
their individual into the clip a split, rename or duplicate puts it in:
solver.compose.carried); one whose individual or frame no longer exists is
dropped, and the step says how many.
"""
from __future__ import annotations

import copy
import json
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from solver.errors import Cancelled, StvizError
from solver.io import check_readable
from solver.io.files import same_file
from solver.motion import Motion
from solver.scene.document import load_scene, read_text, save_scene, scene_for_file
from solver.scene.layer import Constraint, Layer, constrain, entries_of, held_points, resolve
from solver.scene.replay import composed, edit_stage, positions_at, run_post
from solver.scene.schema import (CONSTRAINT_OPS, POINT_OPS, Scene, check_compose, check_constraint,
                                 check_post)
from solver.validate import show


def is_scene_file(path) -> bool:
    """True for a TOML scene file (by its suffix)."""
    return Path(path).suffix.lower() == ".toml"


_BOUND = re.compile(r"\s*(?:(\d+(?:\.\d*)?)\s*(s?))?\s*")


def parse_window(text: str, motion: Motion) -> tuple[int, int]:
    """'START:STOP' -> row indices [start, stop) of `motion`.

    Bounds are frame indices (rows of the motion, after the reader divided
    frame numbers by their stride) or seconds with an 's' suffix ('12.5s');
    either may be left out ('100:', ':40s')."""
    where = motion.source or "motion"
    parts = str(text).split(":")
    if len(parts) != 2:
        raise StvizError(f"--window must be START:STOP, got {show(text)}")
    bounds = []
    for part, default in zip(parts, (0, motion.n_frames)):
        m = _BOUND.fullmatch(part)
        if not m:
            raise StvizError(f"--window {show(text)}: {show(part.strip())} is neither a frame index "
                             f"nor seconds like '12.5s'")
        num, unit = m.groups()
        if num is not None and len(num) > 30:
            raise StvizError(f"--window: {len(num)}-digit bound {num[:12]}...: beyond any "
                             f"clip ({motion.n_frames} frames, {motion.n_frames / motion.fps:.1f} s)")
        if num is None:
            bounds.append(default)
        elif unit == "s":
            bounds.append(int(round(float(num) * motion.fps)))
        elif "." in num:
            raise StvizError(f"--window {show(text)}: frame index {num!r} must be an integer "
                             f"(write seconds as '{num}s')")
        else:
            bounds.append(int(num))
    start, stop = bounds
    if not 0 <= start < stop <= motion.n_frames:
        raise StvizError(f"{where}: --window {show(text)} gives frames [{start}, {stop}), outside "
                         f"0..{motion.n_frames} ({motion.n_frames / motion.fps:.1f} s at "
                         f"{motion.fps:g} fps)")
    return start, stop


def scene_name(source) -> str:
    """NAME.scene.toml: the file name of a trajectory file's saved scene."""
    return f"{Path(source).name.split('.')[0] or 'scene'}.scene.toml"


def check_save_as(save_as, scene) -> Path:
    """--save-as checked like every output (solver.io.files.check_target): a .toml
    name in a folder that can be written, never an input but the scene file
    `scene` itself (a view may save a scene into the file it opened)."""
    from solver.io.files import check_target
    toml = is_scene_file(scene)
    return check_target(save_as, (".toml",), replacing=scene if toml else None, probe=True,
                        what="scene file", inputs=() if toml else (scene,))


def default_scene_path(source) -> Path:
    """Where a trajectory file's edits are saved: ./NAME.scene.toml in the current
    directory (never beside, let alone over, the source data)."""
    return Path.cwd() / scene_name(source)


def saved_scenes(source) -> list[Path]:
    """The scenes that hold saved edits of the trajectory file `source` (one-clip
    scenes whose clip is that file), in the order they are looked for:
    ./NAME.scene.toml, NAME.scene.toml beside the source, then the other scenes
    its edits were saved to (stviz.paths' record, newest first)."""
    from solver.io.files import same_file
    from stviz.paths import recorded_scenes
    source = Path(source)
    out = []
    for cand in (default_scene_path(source), source.parent / scene_name(source),
                 *recorded_scenes(source)):
        if _is_file(cand) and not any(same_file(cand, o) for o in out) and _continues(cand, source):
            out.append(cand)
    return out


@dataclass
class _State:
    """One undo step's worth of the session."""
    compose: list
    post: list
    entries: list
    layer: Layer
    stage: object
    post_result: object
    stale: bool


class Session:
    """An editing session on `scene` (solver.scene.schema.Scene).

    Attributes: scene, save_path, graph, editor, layer (the live constraints),
    obstacles, messages (what opening said: replayed edits, converted files).
    """

    def __init__(self, scene: Scene, save_path=None, messages=(), source=None, chosen=True):
        self.scene = scene
        self.save_path = Path(save_path) if save_path is not None else scene.path
        self.source = Path(source) if source is not None else None   # the trajectory file opened
        self._chosen = chosen             # save_path named by the user (or the file opened)
        self._wrote = None                # the last file save() wrote
        self.messages = list(messages)
        self.obstacles = list(scene.obstacles)
        self.compose = copy.deepcopy(scene.compose)
        self.post = copy.deepcopy(scene.post)
        self.entries = list(scene.constraints)
        tl = composed(scene, self.compose)
        self.stage = edit_stage(scene, tl)
        self.layer = self.stage.layer
        self.post_result = None           # (timeline, records) of the last postprocess run
        self.stale = bool(self.post)      # the postprocess has not run on this state
        self.saved = True
        self._undo: list = []
        self._redo: list = []
        self.last_post = None

    # -- opening ----------------------------------------------------------------------
    @classmethod
    def for_motion(cls, motion: Motion, name="motion", sample_every=None, obstacles=(),
                   solver=None, threshold=0.5) -> "Session":
        """A session on a motion in memory (no file: save() needs a path)."""
        from solver.clip import Clip
        from solver.post.obstacles import as_obstacles
        scene = Scene(None, None, name, [Clip(motion, name)], as_obstacles(obstacles), {},
                      dict(solver or {}), sample_every=sample_every, threshold=threshold)
        return cls(scene)

    @classmethod
    def open(cls, path, fps=None, window=None, sample_every=None, edits=None, save_as=None,
             format=None, outputs=()) -> "Session":
        """Open SCENE: a TOML scene file, or a trajectory file (with `fps`, `window`
        'START:STOP', `sample_every`; an older `edits` JSON file converted).

        A trajectory file's saved scene is continued when there is one
        (:func:`saved_scenes`: ./NAME.scene.toml, else NAME.scene.toml beside the
        source); the messages say which, and name edits saved elsewhere that are
        not applied (recorded saves in other folders, or any saved scene when
        --window, --sample-every, --edits or --save-as start a new one).

        `outputs`: files the caller will write, checked (solver.io.files.
        check_target) once every input is read and before anything is solved."""
        p = Path(path)
        if save_as is not None:           # the view's output: checked like every -o, up front
            check_save_as(save_as, p)
        if is_scene_file(p):
            given = [n for n, v in (("--fps", fps), ("--window", window),
                                    ("--sample-every", sample_every), ("--edits", edits)) if v is not None]
            if given:
                raise StvizError(f"{p}: {', '.join(given)} cannot be used with a TOML scene file "
                                 f"(the scene sets its sources' fps, window and sampling, and its "
                                 f"constraints are where edits are saved)")
            scene = load_scene(p)
            _check_outputs(outputs)
            n = len(scene.edits)
            msg = [f"replayed {n} edits of {p}"] if n else []
            return cls(scene, save_as, msg)
        check_readable(p, "trajectory file")
        target = Path(save_as) if save_as is not None else default_scene_path(p)
        found = saved_scenes(p)
        new = [n for n, v in (("--window", window), ("--sample-every", sample_every),
                              ("--edits", edits), ("--save-as", save_as)) if v is not None]
        here = [c for c in (default_scene_path(p), p.parent / scene_name(p)) if c in found]
        if found and not new and here:
            scene = load_scene(here[0])
            _check_outputs(outputs)
            others = [f for f in found if f != here[0]]
            msgs = [f"continuing the edits saved in {here[0]}"]
            if others:
                msgs.append(f"edits of {p.name} are saved in {len(others)} other place(s), not "
                            f"applied: {', '.join(map(str, others))} (give one as SCENE to use it)")
            return cls(scene, here[0], msgs, source=p)
        msgs = []
        if found:
            why = f" ({', '.join(new)} given: a new scene)" if new else ""
            msgs.append(f"edits of {p.name} saved in {', '.join(map(str, found))} are not "
                        f"applied{why}; give the scene file as SCENE to apply them")
        from solver.io import read_motion
        from solver.io.rows import check_fps
        if fps is not None:
            fps = check_fps(fps, str(p))
        # the file is read once, by the scene; a window needs the motion's frames first
        motion = read_motion(p, fps=fps, format=format) if window is not None else None
        win = parse_window(window, motion) if window is not None else None
        old = None
        legacy = Path(edits) if edits is not None else Path.cwd() / f"{p.stem}.edits.json"
        if _exists(legacy) and legacy.suffix == ".json":
            old = _read_edits_json(legacy)
            if win is None and old.get("window"):
                win = tuple(old["window"])
            if sample_every is None and old.get("sample_every"):
                sample_every = old["sample_every"]
        elif edits is not None:
            raise StvizError(f"{legacy}: no such edits file")
        scene = scene_for_file(p, fps=motion.fps if motion is not None else fps, window=win,
                               sample_every=sample_every, format=format)
        _check_outputs(outputs)
        if old is not None:
            scene = _convert(scene, old, legacy)
            msgs.append(f"converted {len(scene.constraints)} edits of {legacy}; saving writes {target}")
        return cls(scene, target, msgs, source=p, chosen=save_as is not None)

    # -- what is shown ------------------------------------------------------------------
    @property
    def graph(self):
        return self.stage.graph

    @property
    def editor(self):
        return self.stage.editor

    @property
    def timeline_before(self):
        """The composed timeline, before the constraints."""
        return self.stage.timeline_before

    def timeline(self):
        """The timeline after the constraints (before the postprocess)."""
        return self.stage.timeline()

    def motion(self) -> Motion:
        """The scene's result: after the postprocess when it has run on this state,
        else after the constraints."""
        if self.post_result is not None and not self.stale:
            return self.post_result[0].motion()
        return self.stage.motion()

    def original_positions(self, graph=None) -> np.ndarray:
        """(V,) complex positions of the original (blue) tubes: the composed
        timeline before the constraints."""
        g = graph or self.graph
        return g.pos.copy() if g is self.graph else positions_at(g, self.timeline_before.motion())

    def post_positions(self):
        """(V,) complex: the postprocess result at the graph's vertices (None when it
        has not run on this state)."""
        if self.post_result is None or self.stale:
            return None
        return positions_at(self.graph, self.post_result[0].motion())

    def pinned(self) -> list:
        return self.editor.pinned()

    def dragged(self) -> list:
        return self.editor.dragged()

    @property
    def clip_names(self) -> list:
        return self.timeline_before.names

    def clip_of(self, vertex: int) -> str:
        g = self.graph
        return g.motion.meta["clip"][int(g.vagent[vertex])]

    def clip_vertices(self, name: str) -> np.ndarray:
        g = self.graph
        clips = np.asarray(g.motion.meta["clip"], dtype=object)
        return clips[g.vagent] == name

    def local_ids(self, name: str, timeline_ids) -> list:
        """Timeline ids of individuals of clip `name` -> that clip's own ids."""
        tl = self.timeline_before
        by = {str(t): a for t, a in zip(tl.ids()[name], tl.clip(name).motion.ids)}
        out = []
        for t in timeline_ids:
            if str(t) not in by:
                raise StvizError(f"individual {t!r} is not in clip {name!r}")
            out.append(by[str(t)])
        return out

    def vertex_key(self, v: int):
        """(timeline id, timeline frame) of vertex v."""
        g = self.graph
        return g.ids[g.vagent[v]], int(g.sample_frames[g.vsample[v]] + g.motion.frame0)

    # -- undo ----------------------------------------------------------------------------
    def _snapshot(self) -> _State:
        return _State(list(self.compose), list(self.post), list(self.entries), self.layer.copy(),
                      self.stage, self.post_result, self.stale)

    def _restore(self, st: _State) -> None:
        self.compose, self.post, self.entries = list(st.compose), list(st.post), list(st.entries)
        self.stage, self.post_result, self.stale = st.stage, st.post_result, st.stale
        self.layer = st.layer.copy()
        self.stage.layer = self.layer
        self._sync_editor()

    def checkpoint(self) -> None:
        """Start an undo step (the session is about to change)."""
        self._undo.append(self._snapshot())
        self._redo.clear()
        self.saved = False

    def drop_checkpoint(self) -> None:
        """Forget the last checkpoint (the change it was for did not happen)."""
        st = self._undo.pop()
        self._restore(st)

    def undo(self) -> bool:
        if not self._undo:
            return False
        self._redo.append(self._snapshot())
        self._restore(self._undo.pop())
        self.saved = False
        return True

    def redo(self) -> bool:
        if not self._redo:
            return False
        self._undo.append(self._snapshot())
        self._restore(self._redo.pop())
        self.saved = False
        return True

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    # -- constraints --------------------------------------------------------------------
    def _sync_editor(self, solve=True) -> None:
        """Put the layer on the editor (the editor's structure key makes this free
        when nothing changed)."""
        ed = self.editor
        ed.clear(history=False)
        constrain(ed, self.layer, self.stage.resolver)
        if solve:
            ed.solve()

    def _changed(self) -> None:
        if self.post:
            self.stale = True

    def set_constraints(self, items, checkpoint=True) -> None:
        """Put constraints on vertices: items are (kind, vertex, value) with kind
        'pin' / 'drag' (value (x, y) or None: where it is) or 'release' (value
        ignored).  One undo step; re-solves."""
        if checkpoint:
            self.checkpoint()
        try:
            for kind, v, value in items:
                tid, frame = self.vertex_key(v)
                if kind == "release":
                    self.layer.pop(("point", str(tid), frame), None)
                elif kind in POINT_OPS:
                    val = None if value is None else (float(value[0]), float(value[1]))
                    self.layer.put(Constraint(kind, tid, frame, val, None))
                else:
                    raise StvizError(f"set_constraints: {kind!r} is not pin, drag or release")
            self._sync_editor()
        except StvizError:
            if checkpoint:
                self.drop_checkpoint()
            raise
        self._changed()

    def add_constraint(self, op: dict) -> None:
        """Any constraint entry (velocity, relative, line, or a pin/drag entry with
        agents and a frame or sample), as a scene file writes it.  One undo step."""
        check_constraint(op, "constraint")
        self.checkpoint()
        try:
            extra = resolve([op], self.stage.resolver)
            for c in extra.values():
                self.layer.put(replace(c, origin=None))
            self._sync_editor()
        except StvizError:
            self.drop_checkpoint()
            raise
        self._changed()

    def drag_to(self, targets: dict, preview=False) -> None:
        """During a drag gesture: vertices -> targets (complex), on the editor only
        (its drag session: no refactoring per move).  end_drag() records them."""
        ed, g = self.editor, self.graph
        for v, z in targets.items():
            ed.drag(g.ids[g.vagent[v]], int(g.vsample[v]), (z.real, z.imag))
        ed.solve(preview=preview) if preview else ed.solve()

    def end_drag(self, targets: dict, background: bool = False) -> None:
        """Record a finished drag gesture (vertices -> final targets) as one undo step.
        background=True: leave the editor at its preview and let the caller run
        `exact_later()` in a worker thread and `adopt()` it (large graphs, where
        the exact solve takes seconds); else solve exactly now."""
        self.checkpoint()
        for v, z in targets.items():
            tid, frame = self.vertex_key(v)
            self.layer.put(Constraint("drag", tid, frame, (float(z.real), float(z.imag)), None))
        self._sync_editor(solve=False)
        if background:
            self.editor.solve(preview=True)
        else:
            self.editor.solve()
        self._changed()

    def exact_later(self):
        """The exact solution of the current constraints, for a worker thread
        (solver.editor.Editor.exact_solution); `adopt(sol)` shows it."""
        return self.editor.exact_solution()

    def adopt(self, sol) -> bool:
        """Show an exact solution computed in the background; False when the
        constraints changed meanwhile (it is then stale and dropped)."""
        return self.editor.adopt(sol)

    @property
    def state(self) -> str:
        """'exact' or 'preview': what the editor's positions hold."""
        return self.editor.stats.get("state", "exact")

    def abort_drag(self) -> None:
        """A drag gesture that failed: the editor back to the layer."""
        self._sync_editor()

    # -- composition ----------------------------------------------------------------------
    def apply_compose(self, ops) -> str:
        """Composition entries after the current ones (one undo step); the timeline,
        graph and editor are rebuilt and the constraints carried onto them: a
        constraint of a clip that is split (in time or by group), renamed,
        moved or duplicated follows its individual into the clip that holds it
        now (both halves at the frame a split in time cuts at).  Returns a note
        on constraints dropped (their individual or frame is gone)."""
        for k, op in enumerate(ops):
            check_compose(op, f"compose (new) [{k}]")
        new = self.compose + [dict(op) for op in ops]
        tl = composed(self.scene, new)
        entries = entries_of(self.layer, self.entries)
        stage = edit_stage(self.scene, tl, layer=Layer(), solve=False)
        carry = _Carry(self.stage.resolver, self.timeline_before, [dict(op) for op in ops])
        kept, dropped = [], 0
        for e in entries:
            out, lost = carry.entry(e, stage.resolver)
            kept += out
            dropped += lost
        layer = resolve(kept, stage.resolver)
        self.checkpoint()
        self.compose, self.entries = new, kept
        self.stage = stage
        self.layer = self.stage.layer = layer
        self._sync_editor()
        self._changed()
        return f"; {dropped} constraints dropped (their individuals or frames are gone)" \
            if dropped else ""

    # -- postprocess --------------------------------------------------------------------------
    def run_postprocess(self, kind=None, progress=None) -> None:
        """Run the postprocess entries on the current state (adding a `kind` entry,
        'collisions' / 'timewarp' / 'postprocess', first if the list has none of
        that kind).  `progress(stage, it, info)` returning False cancels: raises
        Cancelled and nothing changes.  One undo step."""
        post = list(self.post)
        if kind is not None and not any(p["op"] == kind for p in post):
            op = {"op": kind}
            check_post(op, "postprocess")
            post.append(op)
        if not post:
            raise StvizError("the scene has no postprocess entry to run (c: collisions, "
                             "w: collisions + time warp + resampling)")
        stopped = []

        def prog(stage, it, info):
            ok = progress(stage, it, info) if progress is not None else True
            if ok is False:
                stopped.append(stage)
            return ok

        tl, records = run_post(self.scene, self.stage.timeline(), self.timeline_before.motion(),
                               held_points(self.layer), ops=post, progress=prog)
        if stopped:
            raise Cancelled(f"{post[-1]['op']} cancelled; nothing changed")
        self.checkpoint()
        self.post, self.post_result, self.stale = post, (tl, records), False
        self.last_post = records[-1]["result"] if records else None

    # -- saving ------------------------------------------------------------------------------
    def document(self) -> Scene:
        """The scene as save() writes it."""
        s = replace(self.scene, compose=list(self.compose), post=list(self.post),
                    constraints=list(self.entries))
        return s

    def save(self, path=None) -> Path:
        """Write the scene (composition, the constraint layer compactly, the
        postprocess) to `path` (default: the scene file, or the trajectory
        file's ./NAME.scene.toml), atomically, keeping the file's comments;
        never over a source file."""
        target = Path(path) if path is not None else self.save_path
        if target is None:
            raise StvizError("no file to save to: give a path")
        if path is None and not self._chosen and target.exists() and not any(
                o is not None and same_file(target, o) for o in (self.scene.path, self._wrote)):
            raise StvizError(f"{target}: holds a scene this session did not open (saved edits of "
                             f"another window or sampling?); not replacing it: save with "
                             f"--save-as PATH, or move it away")
        doc = self.document()
        out = save_scene(doc, target, layer=self.layer)
        self._wrote = out
        if self.source is not None:       # where this file's edits are: see stviz.paths
            from stviz.paths import remember_scene
            remember_scene(self.source, out)
        # continue from what was written: its entries are the layer's origins now
        import tomlkit
        self.scene = replace(doc, path=out, doc=tomlkit.parse(out.read_text("utf-8")),
                             constraints=entries_of(self.layer, self.entries))
        self.entries = list(self.scene.constraints)
        self.layer = self.stage.layer = resolve(self.entries, self.stage.resolver)
        self._sync_editor(solve=False)
        self.save_path = out
        self.saved = True
        return out

    @property
    def edits(self) -> list:
        """The scene's edits as saving writes them (composition, constraints, postprocess)."""
        return [*self.compose, *entries_of(self.layer, self.entries), *self.post]


def open_session(scene, fps=None, window=None, sample_every=None, edits=None, save_as=None,
                 format=None, outputs=()) -> Session:
    """Session.open (for scripts and the commands)."""
    return Session.open(scene, fps=fps, window=window, sample_every=sample_every, edits=edits,
                        save_as=save_as, format=format, outputs=outputs)


def _check_outputs(outputs) -> None:
    """Every file the command will write, now that every input is registered."""
    from solver.io.files import check_target
    for o in outputs:
        if o is not None:
            check_target(o)


def _is_file(path: Path) -> bool:
    """path.is_file(), False where the name cannot exist (too long, a file as a folder)."""
    try:
        return path.is_file()
    except OSError:
        return False


def _exists(path: Path) -> bool:
    """path.exists(), False where the name cannot exist (too long, a file as a folder)."""
    try:
        return path.exists()
    except OSError:
        return False


def _continues(scene_path: Path, source: Path) -> bool:
    """The scene at scene_path is a one-clip scene of `source`."""
    try:
        import tomllib
        doc = tomllib.loads(scene_path.read_text("utf-8"))
        clips = doc.get("clips", [])
        if len(clips) != 1:
            return False
        src = Path(clips[0]["source"])
        src = src if src.is_absolute() else scene_path.parent / src
        return src.resolve() == source.resolve()
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _read_edits_json(path: Path) -> dict:
    """An older edits file (stviz-edits version 1), checked."""
    text = read_text(path, "edits file")
    try:
        doc = json.loads(text)
    except RecursionError:
        raise StvizError(f"{path}: not an edits file (JSON nested too deeply)") from None
    except ValueError as e:       # invalid JSON, or an integer of more than 4300 digits
        raise StvizError(f"{path}: not an edits file (invalid JSON: {str(e)[:200]})") from None
    if not isinstance(doc, dict) or doc.get("format") != "stviz-edits" or doc.get("version") != 1:
        raise StvizError(f"{path}: not an edits file of stviz (format \"stviz-edits\", version 1)")
    if not isinstance(doc.get("edits", []), list):
        raise StvizError(f"{path}: \"edits\" must be a list")
    win = doc.get("window")
    if win is not None and not (isinstance(win, list) and len(win) == 2 and all(isinstance(v, int) for v in win)):
        raise StvizError(f"{path}: \"window\" must be [start, stop] or null, got {win!r}")
    se = doc.get("sample_every")
    if se is not None and not (isinstance(se, int) and se >= 1):
        raise StvizError(f"{path}: \"sample_every\" must be an integer >= 1, got {se!r}")
    return doc


def _convert(scene: Scene, old: dict, where: Path) -> Scene:
    """An older edits file's constraints and edge adjustments as scene entries."""
    entries = []
    for k, e in enumerate(old.get("edits", [])):
        if not isinstance(e, dict) or e.get("op") not in CONSTRAINT_OPS:
            raise StvizError(f"{where}: edit {k + 1}: cannot convert {e!r}")
        entries.append({kk: v for kk, v in e.items()})
    for k, e in enumerate(entries):
        check_constraint(e, f"{where}: edit {k + 1}")
    adj = old.get("adjustments") or {}
    graph = dict(scene.graph)
    for key in ("prune_factor", "removed_edges", "added_edges"):
        if adj.get(key):
            graph[key] = adj[key]
    solver = {k: old[k] for k in ("alpha", "beta") if old.get(k) is not None}
    return replace(scene, constraints=entries, graph=graph, solver={**scene.solver, **solver})


class _Carry:
    """Constraint entries of one timeline rewritten for the timeline that
    composition `ops` make of it (solver.compose.carried says where each
    individual's frame goes)."""

    def __init__(self, resolver, timeline, ops):
        from solver.compose import apply_op
        self.old = resolver
        self.ops = ops
        self.tls = [timeline]
        for op in ops:
            self.tls.append(apply_op(self.tls[-1], op))
        self.where = {}                          # timeline id -> (clip, its own id)
        for name, tids in timeline.ids().items():
            for local, t in zip(timeline.clip(name).motion.ids, tids):
                self.where[str(t)] = (name, local)
        last = self.tls[-1]
        self.new_tid = {(name, str(local)): t for name, tids in last.ids().items()
                        for local, t in zip(last.clip(name).motion.ids, tids)}

    def targets(self, tid, frame):
        """[(new clip, its own id, new timeline id, frame)], or None: unknown."""
        from solver.compose import carried
        if str(tid) not in self.where:
            return None
        clip, local = self.where[str(tid)]
        at = [(clip, frame)]
        for op, before, after in zip(self.ops, self.tls, self.tls[1:]):
            nxt = []
            for c, f in at:
                r = carried(before, op, after, c, local, f)
                if r is None:
                    return None
                nxt += r
            at = nxt
        return [(c, local, self.new_tid[(c, str(local))], f) for c, f in at
                if (c, str(local)) in self.new_tid]

    def mapped(self, e):
        """Each constraint of entry `e` with what it becomes: [(old, [new Constraint])],
        or None when an op does not say (merge, stitch)."""
        out = []
        for c in resolve([e], self.old).values():
            ts = self.targets(c.agent, c.frame)
            if ts is None:
                return None
            new = []
            for clip, _local, tid, frame in ts:
                value = c.value
                if c.kind == "relative":
                    others = self.targets(value[0], c.frame)
                    if others is None:
                        return None
                    same = [o for o in others if o[0] == clip and o[3] == frame]
                    if not same and len(others) != 1:
                        continue
                    value = ((same or others)[0][2], value[1])
                new.append(Constraint(c.kind, tid, frame, value, None))
            out.append((c, new))
        return out

    @staticmethod
    def _holds(c, resolver) -> bool:
        """The new graph has a vertex for constraint `c` (and its other individual)."""
        try:
            if c.frame not in resolver.sample_of_frame:
                return False
            resolver.vertex(c.agent, c.frame, "carry")
            if c.kind == "relative":
                resolver.vertex(c.value[0], c.frame, "carry")
            return True
        except (StvizError, KeyError):
            return False

    def entry(self, e, resolver) -> tuple[list, int]:
        """(entries for the new timeline, number of constraints dropped)."""
        try:
            before = resolve([e], self.old)
        except StvizError:
            return [], 1
        pairs = self.mapped(e)
        if pairs is None:                          # merge, stitch: match by id as before
            try:
                resolve([e], resolver)
                return [e], 0
            except StvizError:
                return [], len(before)
        lost, layer, unchanged = 0, Layer(), True
        for old, new in pairs:
            new = [c for c in new if self._holds(c, resolver)]
            lost += not new
            unchanged &= len(new) == 1 and new[0].same(replace(old, origin=None))
            for c in new:
                layer.put(c)
        if unchanged and lost == 0:                # as written (its comments too) ...
            try:
                again = resolve([e], resolver)
            except StvizError:
                again = {}
            if set(again) == set(layer) and all(again[k].same(layer[k]) for k in layer):
                return [e], 0                      # ... unless it names others now
        return entries_of(layer, []), lost
