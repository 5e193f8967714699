"""Editing a TOML scene file (solver/scene.py) in `stviz view` and `stviz shot`.

The scene's edit list is replayed (solver.scene.run_scene) and the resulting
timeline motion is edited as one graph: MotionGraph of the timeline with the
scene's sampling and graph options, an Editor with the scene's [solver]
weights, the scene's obstacles.  What the window does becomes entries of the
edit list, as the plain dicts solver/scene.py replays:

* pins, drags (at their final targets) and releases: ``{'op': 'pin', 'agent':
  id, 'sample': s, 'at': [x, y]}`` ... with no 'clip' key, so they act on the
  merged timeline graph, the graph the view shows;
* composition operations (solver.compose.OPS) and the postprocess
  (``{'op': 'collisions'}``, ``{'op': 'postprocess'}``).

Saving writes the scene with its edit list (solver.scene.save_scene; by
default into the scene file itself, which is the edit layer; its source
trajectory files are never written), and reopening it replays to the same
positions.

Replaying exactly what run_scene does
-------------------------------------
run_scene collects consecutive constraint edits and solves them together, on
the graph of the timeline as it was before the first of them.  So the view's
graph is the timeline *before* the edit list's trailing constraints (the
"base"), and those constraints are loaded into the view's editor: the window
shows them (pinned, dragged vertices), can release them, and the constraints
the window adds join the same solve, just as they will when the file is
replayed.  After a composition or postprocess operation the base is the new
timeline and the editor starts empty.  (A hand-written edit list whose last
constraints mix per-clip and whole-timeline constraints so that a per-clip
solve would run after the timeline's gets a no-op ``{'op': 'place', 'clip':
...}`` before the window's first constraint, which closes that batch.)

The postprocess is run as solver.scene runs it (scene threshold and obstacles,
the pins not held), here with a progress callback that can cancel it.
"""
from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.compose import OPS as COMPOSE_OPS
from solver.compose import Timeline, apply_op
from solver.editor import Editor
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.scene import (CONSTRAINT_OPS, POST_OPS, Scene, apply_constraint, check_agents, apply_post, graph_for, positions_at,
                          timeline_ids, write_back, load_scene, run_scene, save_scene)


class Cancelled(StvizError):
    """A postprocess run stopped by its progress callback; nothing was changed."""


def is_scene_file(path) -> bool:
    """True for a TOML scene file (by its suffix)."""
    return Path(path).suffix.lower() == ".toml"


@dataclass
class SceneState:
    """One state of the edited scene: what its edit list replays to.

    edits  : the whole edit list (plain dicts) of this state.
    base   : the timeline the editor's constraints are solved on.
    graph  : MotionGraph of base.motion() (the scene's sampling and graph options).
    editor : Editor on graph with the scene's weights, holding the trailing
             whole-timeline constraints of `edits` (`live` of them).
    made   : len(edits) when the state was made (the window's constraints follow).
    separator : a batch-closing no-op must precede the window's first constraint.
    """
    edits: list
    base: Timeline
    graph: MotionGraph
    editor: Editor
    live: int = 0
    made: int = 0
    separator: bool = False

    def timeline(self) -> Timeline:
        """The timeline after every edit (the editor's solve written back into the clips)."""
        if not self.live:
            return self.base
        return write_back(self.base, self.graph.displaced_motion(self.editor.positions))


def _split_live(edits) -> tuple[list[int], bool]:
    """Indices of the trailing whole-timeline constraints the editor can hold, and
    whether new constraints need a separator (see the module docstring)."""
    k = len(edits)
    while k and edits[k - 1]["op"] in CONSTRAINT_OPS:
        k -= 1
    order = []
    for e in edits[k:]:
        if e.get("clip") not in order:
            order.append(e.get("clip"))
    if None not in order:
        return [], False
    if order[-1] is None:
        return [i for i in range(k, len(edits)) if edits[i].get("clip") is None], False
    return [], True


def run_post(scene: Scene, tl: Timeline, op: dict, progress=None):
    """One postprocess edit on timeline `tl`, exactly as solver.scene.run_scene
    applies it, with `progress(stage, it, info)` (False cancels: raises
    Cancelled).  Returns (new timeline, PostprocessResult)."""
    stopped = []

    def prog(stage, it, info):
        ok = progress(stage, it, info)
        if ok is False:
            stopped.append(stage)
        return ok

    tl2, pr, _ = apply_post(scene, tl, op, prog if progress is not None else None)
    if stopped:
        raise Cancelled(f"{op['op']} cancelled; nothing changed")
    return tl2, pr


class SceneSession:
    """An editing session on a scene file: the current SceneState, and saving.

    Same attributes as stviz.session.Session where the view and shot use them:
    scene_path, graph, editor, obstacles, save(), loaded_edits.
    """

    def __init__(self, scene: Scene, save_as=None):
        if scene.path is None:
            raise StvizError("a scene session needs a scene read from a file")
        self.scene = scene
        self.scene_path = Path(scene.path)
        self.save_path = Path(save_as) if save_as is not None else self.scene_path
        self.obstacles = list(scene.obstacles)
        self.loaded_edits = len(scene.edits)
        edits = copy.deepcopy(scene.edits)
        live, separator = _split_live(edits)
        base_edits = [e for i, e in enumerate(edits) if i not in set(live)]
        res = run_scene(dataclasses.replace(scene, edits=base_edits))
        self.original = res.original              # the timeline before any edit
        self.last_post = None                     # PostprocessResult of the last run
        self.state = self._state(edits, res.timeline, live, separator)

    # -- states -----------------------------------------------------------------------
    def _state(self, edits, base: Timeline, live=(), separator=False) -> SceneState:
        sc = self.scene
        g = graph_for(sc, base.motion())
        ed = Editor(g, **sc.solver)
        ids = timeline_ids(base)
        for k in live:
            op = edits[k]
            where = f"{sc.path}: edits[{k}] ({op['op']})"
            check_agents(op, ids, where)
            apply_constraint(ed, op, op["agent"], where)
        ed.solve()
        return SceneState(list(edits), base, g, ed, len(live), len(edits), separator)

    @property
    def graph(self) -> MotionGraph:
        return self.state.graph

    @property
    def editor(self) -> Editor:
        return self.state.editor

    @property
    def edits(self) -> list:
        return self.state.edits

    def set_state(self, state: SceneState) -> None:
        self.state = state

    def timeline(self) -> Timeline:
        return self.state.timeline()

    def motion(self):
        """The edited timeline motion (what replaying the current edit list gives)."""
        return self.timeline().motion()

    # -- the window's constraints --------------------------------------------------------
    def record(self, ops) -> list:
        """Append constraint edits (pin, drag, release, ... without 'clip') the editor
        has just made; returns the dicts appended (for unrecord / rerecord)."""
        st = self.state
        ops = [dict(o) for o in ops]
        for o in ops:
            if o.get("op") not in CONSTRAINT_OPS or "clip" in o:
                raise StvizError(f"record takes whole-timeline constraint edits, got {o!r}")
        out = []
        if st.separator and len(st.edits) == st.made:
            out.append({"op": "place", "clip": st.base.names[0]})
        out += ops
        st.edits.extend(out)
        st.live += len(ops)
        return out

    def unrecord(self, appended) -> None:
        st = self.state
        n = len(appended)
        if n == 0:
            return
        if st.edits[-n:] != list(appended) or len(st.edits) - n < st.made:
            raise StvizError("internal: the edits to take back are not the last ones")
        del st.edits[-n:]
        st.live -= sum(1 for o in appended if o["op"] in CONSTRAINT_OPS)

    def rerecord(self, appended) -> None:
        st = self.state
        st.edits.extend(appended)
        st.live += sum(1 for o in appended if o["op"] in CONSTRAINT_OPS)

    # -- composition and postprocess --------------------------------------------------------
    def apply(self, ops, progress=None) -> SceneState:
        """The state after composition / postprocess edits `ops` (a list of dicts, one
        gesture) follow the current edit list; the current state is not changed.
        Raises StvizError (Cancelled when `progress` returned False)."""
        tl = self.state.timeline()
        done = []
        for op in ops:
            kind = op.get("op")
            if kind in COMPOSE_OPS:
                tl = apply_op(tl, {k: (tuple(v) if k == "translation" else v) for k, v in op.items()})
            elif kind in POST_OPS:
                tl, self.last_post = run_post(self.scene, tl, op, progress)
            else:
                raise StvizError(f"apply takes composition or postprocess edits, got {op!r}")
            done.append(dict(op))
        return self._state(self.state.edits + done, tl)

    # -- clips ------------------------------------------------------------------------------------
    def clip_of(self, vertex: int) -> str:
        """Name of the clip the vertex's individual belongs to."""
        g = self.graph
        return g.motion.meta["clip"][int(g.vagent[vertex])]

    def clip_vertices(self, name: str) -> np.ndarray:
        """(V,) bool: the vertices of clip `name`'s individuals."""
        g = self.graph
        clips = np.asarray(g.motion.meta["clip"], dtype=object)
        return clips[g.vagent] == name

    def local_ids(self, name: str, timeline_ids) -> list:
        """Timeline ids of individuals of clip `name` -> that clip's own ids (what
        composition operations take)."""
        tl = self.state.base
        tids = tl.ids()[name]
        local = list(tl.clip(name).motion.ids)
        by = {str(t): a for t, a in zip(tids, local)}
        out = []
        for t in timeline_ids:
            if str(t) not in by:
                raise StvizError(f"individual {t!r} is not in clip {name!r}")
            out.append(by[str(t)])
        return out

    # -- drawing ------------------------------------------------------------------------------------
    def original_positions(self, graph: MotionGraph | None = None) -> np.ndarray:
        """(V,) complex: where each vertex's individual was at that timeline frame
        before any edit (the blue tubes); the graph's own position where the
        original has no such individual or frame (a duplicate, a re-timed tail)."""
        return positions_at(graph or self.graph, self.original)

    # -- saving --------------------------------------------------------------------------------------
    def document(self) -> Scene:
        """The scene with the current edit list, as save() writes it."""
        return dataclasses.replace(self.scene, edits=copy.deepcopy(self.state.edits))

    def save(self, path=None) -> Path:
        """Write the scene with the current edit list to `path` (default: --save-as,
        else the scene file itself), atomically; never over a source file.  Source
        paths are rewritten relative to the new file when it is elsewhere."""
        target = Path(path) if path is not None else self.save_path
        return save_scene(self.document(), target)


def open_scene_session(path, save_as=None) -> SceneSession:
    """Load and replay a scene file; StvizError naming the file on any problem."""
    p = Path(path)
    if not p.exists():
        raise StvizError(f"{p}: no such scene file")
    if p.is_dir():
        raise StvizError(f"{p}: is a directory, not a scene file")
    return SceneSession(load_scene(p), save_as=save_as)
