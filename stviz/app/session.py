"""The one editing session (no VTK, no numerics): a scene, its composed
timeline, the graph and editor holding the live constraint layer, the
postprocess, undo/redo and saving.  `stviz view`, `stviz shot`, `stviz apply`
and scripts open scenes through it; it runs the replay's own functions
(solver.scene.replay), so what it shows is what replaying the saved file gives.

A trajectory file opens as a one-clip scene; saving writes a TOML scene (by
default ``./NAME.scene.toml``, never over the source), which opening the
trajectory file again continues (stviz.app.opening).  An older edits file
``NAME.edits.json`` is read once and converted.

Every change is one undo step (stviz.app.undo): a constraint gesture (pins,
a drag, releases), a composition, a postprocess entry.  Constraints stay live
through composition (they are keyed by individual and timeline frame, and
follow their individual into the clip a split, rename or duplicate puts it
in: stviz.app.carry); one whose individual or frame no longer exists is
dropped, and the step says how many.

Callers (the window, the commands) talk to the session only: what the
editor holds is read through `positions`, `state`, `solve_stats`,
`pinned()`, `dragged()`, `constrained()` and `n_constraints`; the
background exact solve is `exact_job()` / `adopt()`, run by stviz.app.jobs.
"""
from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np

from solver.errors import Cancelled, StvizError
from solver.io.files import same_file
from solver.motion import Motion
from solver.scene.layer import Constraint, Layer, entries_of, held_points, resolve
from solver.scene.path import check_speed_warp
from solver.scene.schema import POINT_OPS, check_compose, check_constraint, check_post
from solver.scene.replay import composed, edit_stage, positions_at, run_post
from solver.scene.schema import Scene
from solver.scene.document import save_scene
from .carry import Carry
from .constraints import EditorReads, constraints_of, remove_constraint
from .walkable import KeepInside
from .opening import Opening
from .adjust import Adjustments
from .background import BackgroundSolve
from .undo import History, Undoable



class Session(Opening, Undoable, BackgroundSolve, Adjustments, EditorReads, KeepInside):
    """An editing session on `scene` (solver.scene.schema.Scene).

    Attributes: scene, save_path, graph, layer (the live constraints),
    obstacles, messages (what opening said: replayed entries, converted files).
    The lists `compose`, `post` and `entries` are replaced on a change, never
    changed in place (undo steps share them).

    background : False (default): every change is solved exactly before it
    returns.  True (the window sets it): on a graph beyond the direct limit a
    change of constraints is solved by the preview when its structure is
    prepared, and otherwise left for the background exact solve (state
    'pending': positions still show the last solve); `needs_exact` says when
    the caller should run `exact_job()` (stviz.app.jobs.ExactSolve).
    """
    background = False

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
        self.graph_options = dict(scene.graph)     # [graph]: replaced on a change, never changed
        tl = composed(scene, self.compose)
        self.stage = edit_stage(scene, tl)
        self.layer = self.stage.layer
        self.post_result = None           # (timeline, records) of the last postprocess run
        self.stale = bool(self.post)      # the postprocess has not run on this state
        self.saved = True
        self.history = History()
        self.last_post = None
        self._unsolved = None             # the editor whose constraints await their solve
        self.reach = scene.reach          # the reach new gestures get (issue 20; None: the piece)

    # -- what is shown ------------------------------------------------------------------
    @property
    def graph(self):
        return self.stage.graph

    @property
    def editor(self):
        """The solver's Editor of this state (for scripts; the window and the
        commands read it through the session's own properties)."""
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

    @property
    def positions(self) -> np.ndarray:
        """(V,) complex: the solved positions of the graph's vertices (metres)."""
        return self.stage.editor.positions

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

    @property
    def solve_stats(self):
        """solver.edit.results.SolveStats of the last solve."""
        return self.stage.editor.stats

    @property
    def state(self) -> str:
        """What `positions` holds: 'exact', 'preview', the solver's 'unconverged'
        (an exact solve that stopped early), or 'pending' (background sessions: the
        constraints changed and their solve has not run yet)."""
        if self._unsolved is not None and self._unsolved is self.stage.editor:
            return "pending"
        return self.stage.editor.stats.state or "exact"

    @property
    def clip_names(self) -> list:
        return self.timeline_before.names

    def clip_of(self, vertex: int) -> str:
        g = self.graph
        return g.motion.clip[int(g.vagent[vertex])]

    def clip_vertices(self, name: str) -> np.ndarray:
        g = self.graph
        clips = np.asarray(g.motion.clip, dtype=object)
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

    def point_key(self, v: int) -> tuple:
        """The layer key of a pin or drag on vertex v."""
        tid, frame = self.vertex_key(v)
        return ("point", str(tid), frame)

    # -- constraints --------------------------------------------------------------------
    def _sync_editor(self, solve=True, defer=True) -> None:
        """Hand the editor the layer as one Constraints value (its structure key
        makes this free when nothing changed) and solve (see `background`;
        defer=False: exactly now, whatever the graph)."""
        ed = self.stage.editor
        ed.set_constraints(constraints_of(self.layer, self.stage.resolver, self.scene.reach))
        if not solve:
            return
        self._unsolved = None
        if defer and self.background and self._large():
            if ed.is_prepared():
                ed.solve_in_place(preview=True)
            else:
                self._unsolved = ed
            return
        ed.solve_in_place()

    def _changed(self) -> None:
        if self.post:
            self.stale = True

    def set_constraints(self, items, checkpoint=True) -> str:
        """Put constraints on vertices: items are (kind, vertex, value) with kind
        'pin' / 'drag' (value (x, y) or None: where it is) or 'release' (value
        ignored).  One undo step; re-solves.  Pins outside the walkable area:
        stviz.app.walkable (refused, or moved: the returned note says so)."""
        items, note = self._inside(items)
        if checkpoint:
            self.checkpoint([self.point_key(v) for _k, v, _val in items])
        try:
            for kind, v, value in items:
                tid, frame = self.vertex_key(v)
                if kind == "release":
                    self.layer.pop(("point", str(tid), frame), None)
                elif kind in POINT_OPS:
                    val = None if value is None else (float(value[0]), float(value[1]))
                    self.layer.put(Constraint(kind, tid, frame, val, None, self._own_reach()))
                else:
                    raise StvizError(f"set_constraints: {kind!r} is not pin, drag or release")
            self._sync_editor()
        except StvizError:
            if checkpoint:
                self.drop_checkpoint()
            raise
        self._changed()
        return note

    def add_constraint(self, op: dict) -> None:
        """Any constraint entry (velocity, relative, line, or a pin/drag entry with
        individuals in `agent` and a frame or sample), as a scene file writes it.  One undo step."""
        check_constraint(op, "constraint")
        check_speed_warp([op], self.post, "constraint")
        extra = resolve([op], self.stage.resolver)
        self.checkpoint(list(extra))
        try:
            for c in extra.values():
                self.layer.put(replace(c, origin=None))
            self._sync_editor()
        except StvizError:
            self.drop_checkpoint()
            raise
        self._changed()

    remove_constraint = remove_constraint     # by layer key (a path); one undo step

    def drag_to(self, targets: dict, preview=False) -> None:
        """During a drag gesture: vertices -> targets (complex), on the editor only
        (its drag session: no refactoring per move).  end_drag() records them."""
        ed, g = self.stage.editor, self.graph
        own = self._own_reach()
        for v, z in targets.items():
            ed.drag(g.ids[g.vagent[v]], int(g.vsample[v]), (z.real, z.imag), reach=own)
        ed.solve_in_place(preview=bool(preview))
        self._unsolved = None

    def end_drag(self, targets: dict, background: bool = False) -> str:
        """Record a finished drag gesture (vertices -> final targets) as one undo step.
        background=True: leave the editor at its preview and let the caller run
        the exact solve in the background (stviz.app.jobs) and `adopt()` it
        (large graphs, where the exact solve takes seconds); else solve exactly now.
        Targets outside the walkable area: as set_constraints (returns the note)."""
        targets, note = self._drag_inside(targets)
        self.checkpoint([self.point_key(v) for v in targets])
        for v, z in targets.items():
            tid, frame = self.vertex_key(v)
            self.layer.put(Constraint("drag", tid, frame, (float(z.real), float(z.imag)), None,
                                      self._own_reach()))
        self._sync_editor(solve=False)
        self.stage.editor.solve_in_place(preview=bool(background))
        self._unsolved = None
        self._changed()
        return note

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
        stage = edit_stage(self._graph_scene(), tl, layer=Layer(), solve=False)
        carry = Carry(self.stage.resolver, self.timeline_before, [dict(op) for op in ops])
        kept, dropped = [], 0
        for e in entries:
            out, lost = carry.entry(e, stage.resolver)
            kept += out
            dropped += lost
        layer = resolve(kept, stage.resolver)
        self.checkpoint(whole=True)
        self.compose, self.entries = new, kept
        self.stage = stage
        self.layer = self.stage.layer = layer
        self._sync_editor(defer=False)      # a new graph: shown solved, not as it was composed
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

        tl, records = run_post(self._graph_scene(), self.stage.timeline(), self.timeline_before.motion(),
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
                    constraints=list(self.entries), graph=dict(self.graph_options))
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
            raise StvizError(f"{target}: holds a scene this session did not open (a scene saved for "
                             f"another window or sampling?); not replacing it: save with "
                             f"--save-as PATH, or move it away")
        doc = self.document()
        out = save_scene(doc, target, layer=self.layer)
        self._wrote = out
        if self.source is not None:       # where this file's scene is: see stviz.paths
            from stviz.paths import remember_scene
            remember_scene(self.source, out)
        # continue from what was written: its entries are the layer's origins now
        self.reread()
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
    def operations(self) -> list:
        """The scene's entries as saving writes them (composition, constraints, postprocess)."""
        return [*self.compose, *entries_of(self.layer, self.entries), *self.post]



def open_session(scene, fps=None, window=None, sample_every=None, edits=None, save_as=None,
                 format=None, outputs=()) -> Session:
    """Session.open (for scripts and the commands)."""
    return Session.open(scene, fps=fps, window=window, sample_every=sample_every, edits=edits,
                        save_as=save_as, format=format, outputs=outputs)
