"""What the editor's keys do, without VTK: they act on the session (stviz.app.session)
and on the selection, and say what happened.  The window (interaction.py)
calls them and redraws; tests call them headless.

Each command returns True when it changed the graph (a composition, an undo
across one), so the window rebuilds its meshes, and False when only
positions or markers changed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.edit.reach import Spec
from solver.errors import StvizError

DUPLICATE_GAP = 1.0        # metres between a clip and its duplicate ('d'), side by side in x
REACH_STEP = 1.5           # a reach key multiplies seconds or metres by this (or divides)
DEFAULT_REACH = Spec(10.0, 5.0)   # what 'n' turns on first (issue 20)


@dataclass
class Selection:
    """The picked vertex and the selected ones."""
    picked: int | None = None
    vertices: set = field(default_factory=set)

    def targets(self) -> list[int]:
        if self.vertices:
            return sorted(self.vertices)
        if self.picked is not None:
            return [self.picked]
        raise StvizError("pick a vertex first (left-click) or select some (shift-click, shift-drag)")

    def clear(self):
        self.picked = None
        self.vertices = set()


class Commands:
    """The editor's commands on `session` with `selection`; `message` is what the
    status line shows after each."""

    def __init__(self, session, selection: Selection | None = None):
        self.session = session
        self.sel = selection or Selection()
        self.message = ""
        self.last_reach = session.reach           # what 'n' turns back on

    @property
    def graph(self):
        return self.session.graph

    # -- constraints ----------------------------------------------------------------------
    def toggle_pin(self, positions) -> bool:
        """Pin the targets where they are now (`positions` (V,) complex as drawn);
        if all are pinned already, unpin them."""
        vs = self.sel.targets()
        ses = self.session
        pinned = set(ses.pinned())
        if all(v in pinned for v in vs):
            ses.set_constraints([("release", v, None) for v in vs])
            self.message = f"unpinned {len(vs)}"
        else:
            todo = [v for v in vs if v not in pinned]
            note = ses.set_constraints([("pin", v, (positions[v].real, positions[v].imag)) for v in todo])
            self.message = f"pinned {len(vs)}" + (note or "")
        return False

    def release(self) -> bool:
        held = self.session.constrained()
        vs = [v for v in self.sel.targets() if v in held]
        if vs:
            self.session.set_constraints([("release", v, None) for v in vs])
        self.message = f"released {len(vs)}"
        return False

    def undo(self) -> bool:
        before = self.session.stage
        if not self.session.undo():
            self.message = "nothing to undo"
            return False
        self.message = "undone"
        return self.session.stage is not before

    def redo(self) -> bool:
        before = self.session.stage
        if not self.session.redo():
            self.message = "nothing to redo"
            return False
        self.message = "redone"
        return self.session.stage is not before

    # -- selection ----------------------------------------------------------------------------
    def select_individual(self) -> bool:
        v = self.sel.targets()[0] if self.sel.picked is None else self.sel.picked
        vs = self.graph.vertices_of(self.graph.vagent[v])
        self.sel.vertices |= set(vs.tolist())
        self.message = f"{len(self.sel.vertices)} selected"
        return False

    def select_plane(self) -> bool:
        v = self.sel.targets()[0] if self.sel.picked is None else self.sel.picked
        vs = self.graph.plane(self.graph.vsample[v])
        self.sel.vertices |= set(vs.tolist())
        self.message = f"{len(self.sel.vertices)} selected"
        return False

    def clear_selection(self) -> bool:
        self.sel.clear()
        self.message = "selection cleared"
        return False

    def find(self, ident) -> int:
        """The individual with id `ident` (as typed): selects its trajectory, picks
        its vertex nearest the middle of its presence; returns that vertex."""
        g = self.graph
        text = str(ident).strip()
        hits = [n for n, a in enumerate(g.ids) if str(a) == text]
        if not hits:
            raise StvizError(f"no individual {text!r} (ids run {g.ids[0]} ... {g.ids[-1]})")
        n = hits[0]
        vs = g.vertices_of(n)
        self.sel.vertices = set(vs.tolist())
        self.sel.picked = int(vs[len(vs) // 2])
        self.message = (f"individual {text}: {len(vs)} vertices, planes "
                        f"{g.vsample[vs[0]] + 1}..{g.vsample[vs[-1]] + 1}")
        return self.sel.picked

    # -- composition ----------------------------------------------------------------------------
    def _structural(self, ops, what) -> bool:
        note = self.session.apply_compose(ops)
        self.sel.clear()
        self.message = what + note
        return True

    def _clip_of_target(self, what) -> str:
        ses = self.session
        if self.sel.picked is not None:
            return ses.clip_of(self.sel.picked)
        names = ses.clip_names
        if len(names) == 1:
            return names[0]
        raise StvizError(f"{what}: pick a vertex of the clip (left-click)")

    def split_group(self) -> bool:
        """The selection's individuals become a clip of their own (split_group)."""
        ses, g = self.session, self.graph
        if not self.sel.vertices:
            raise StvizError("split group: select individuals first (shift-click, shift-drag, 'i')")
        clips = sorted({ses.clip_of(v) for v in self.sel.vertices})
        if len(clips) != 1:
            raise StvizError(f"split group: the selection spans clips {', '.join(clips)}; "
                             f"select individuals of one clip")
        name = clips[0]
        tids = list(dict.fromkeys(g.ids[g.vagent[v]] for v in sorted(self.sel.vertices)))
        agents = ses.local_ids(name, tids)
        return self._structural([{"op": "split_group", "clip": name, "agents": agents}],
                                f"split {len(agents)} individuals off clip {name}")

    def split_time(self, sample: int) -> bool:
        """Split at plane `sample`'s frame: the picked vertex's clip, else every clip
        that plays across that frame."""
        ses, g = self.session, self.graph
        frame = int(g.motion.frame0 + g.sample_frames[sample])
        if self.sel.picked is not None:
            names = [ses.clip_of(self.sel.picked)]
        else:
            names = [c.name for c in ses.timeline_before.clips if c.start < frame < c.stop - 1]
            if not names:
                raise StvizError(f"split in time: no clip plays across frame {frame} "
                                 f"(plane {sample}); move the slider inside a clip")
        return self._structural([{"op": "split_time", "clip": n, "frame": frame} for n in names],
                                f"split {', '.join(names)} at frame {frame} (t = {g.times[sample]:.2f} s)")

    def duplicate_clip(self) -> bool:
        """A copy of the picked vertex's clip, moved beside it (x + its width + a gap)."""
        name = self._clip_of_target("duplicate")
        ses = self.session
        new = ses.timeline_before.fresh_name(f"{name}.copy")
        z = ses.timeline().clip(name).placed().xy[:, 0]            # its samples (runs)
        width = float(np.nanmax(z) - np.nanmin(z))
        by = [width + DUPLICATE_GAP, 0.0]
        return self._structural([{"op": "duplicate", "clip": name, "name": new},
                                 {"op": "move", "clip": new, "by": by}],
                                f"duplicated clip {name} as {new}, {by[0]:.2f} m along x "
                                f"(ctrl-drag to move it)")

    def move_clip(self, name, by: complex) -> bool:
        return self._structural([{"op": "move", "clip": name, "by": [by.real, by.imag]}],
                                f"moved clip {name} by ({by.real:.2f}, {by.imag:.2f}) m")

    def merge_clips(self) -> bool:
        names = self.session.clip_names
        if len(names) < 2:
            raise StvizError("merge: the timeline has only one clip")
        return self._structural([{"op": "merge", "clips": names}], f"merged {len(names)} clips")

    def stitch_clips(self) -> bool:
        """Stitch the two clips of the selection (or the timeline's only two), the
        earlier one first."""
        ses = self.session
        tl = ses.timeline_before
        names = sorted({ses.clip_of(v) for v in self.sel.vertices})
        if len(names) != 2:
            if self.sel.vertices or len(tl.names) != 2:
                raise StvizError("stitch: select vertices of exactly two clips "
                                 f"(the selection has {len(names)}; the timeline {len(tl.names)})")
            names = list(tl.names)
        pair = sorted(names, key=lambda n: (tl.clip(n).start, tl.clip(n).stop))
        return self._structural([{"op": "stitch", "clips": pair}], f"stitched {pair[0]} and {pair[1]}")

    # -- postprocess ------------------------------------------------------------------------------
    def run_postprocess(self, kind="collisions", progress=None) -> bool:
        """§6 on the edited timeline with the scene's threshold and obstacles; the
        result holds every pin and drag.  `progress` may cancel (Cancelled)."""
        ses = self.session
        what = {"collisions": "collision pass", "postprocess": "postprocess (collisions, "
                "time warp, resampling)", "timewarp": "time warp"}[kind]
        from solver.post.postprocess import describe_unresolved, unresolved
        ses.run_postprocess(kind, progress=progress)
        pr = ses.last_post
        col = pr.collisions
        left = unresolved(ses.post_result[1])        # the one rule (stviz.commands.common.judge_post)
        self.message = (f"{what}: {col.iterations} passes in {pr.timings['total_s']:.1f} s, "
                        + ("no collisions or penetrations left" if not left else
                           "unresolved: " + "; ".join(describe_unresolved(p) for p in left)))
        return False

    # -- formation edges and the reach (issue 20: §3's edges by hand, an edit's reach) -------
    def toggle_edge(self) -> bool:
        """Add the formation edge between the two selected vertices (the picked one
        and one selected, or two selected) of one plane, or remove it; True (the
        graph changed)."""
        vs = sorted(self.sel.vertices)
        if len(vs) == 1 and self.sel.picked is not None and self.sel.picked not in vs:
            vs = [self.sel.picked, vs[0]]
        if len(vs) != 2:
            raise StvizError(f"formation edge: select two vertices of one plane (shift-click); "
                             f"{len(vs)} selected")
        g = self.graph
        a, b = (g.ids[g.vagent[v]] for v in vs)
        added = self.session.toggle_edge(*vs)
        self.sel.clear()
        self.message = (f"{'added' if added else 'removed'} the formation edge {a} - {b} at plane "
                        f"{g.vsample[vs[0]] + 1}")
        return True

    def prune_edges(self, metres) -> bool:
        """Formation edges longer than `metres` removed (None: all kept); True."""
        n = self.session.set_prune_length(metres)
        self.sel.clear()
        self.message = (f"formation edges longer than {metres:.2f} m removed: {n} left"
                        if metres is not None else f"no edge pruned: {n} formation edges")
        return True

    def change_reach(self, how: str) -> bool:
        """'toggle' the reach of the next gestures (off: the whole piece), or grow /
        shrink its 'seconds' or 'metres' ('+seconds', '-metres', ...); the pins and
        drags picked or selected take it too."""
        ses = self.session
        r = ses.reach
        if how == "toggle":
            r = None if r is not None else (self.last_reach or DEFAULT_REACH)
        else:
            r = r or self.last_reach or DEFAULT_REACH
            what = how[1:]
            r = r.grown(REACH_STEP, what, up=how[0] == "+")
            if not all(x > 0 for x in r.key):
                raise StvizError("reach: too small")
        if r is not None:
            self.last_reach = r
        held = ses.constrained()
        vs = [v for v in (self.sel.vertices or ({self.sel.picked} - {None})) if v in held]
        ses.set_reach(r, vertices=vs)
        self.message = (str(r) if r is not None else "reach off: a constraint moves its whole piece") \
            + (f" (on {len(vs)} constraints)" if vs else "") \
            + (ses.reach_note(vs[0]) if vs else "")
        return False

    def save(self) -> bool:
        path = self.session.save()
        self.message = f"saved {len(self.session.operations)} entries (compose, constraints, post) to {path}"
        return False
