"""Constraint entries carried through composition (solver.compose.carried):
a constraint follows its individual into the clip a split, rename, move or
duplicate puts it in."""
from __future__ import annotations

from dataclasses import replace

from solver.errors import StvizError
from solver.scene.layer import Constraint, Layer, entries_of, resolve
class Carry:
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
                new.append(Constraint(c.kind, tid, frame, value, None, c.reach))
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
        if e.get("op") == "path":                  # followers by id, frames as written
            try:
                resolve([e], resolver)
                return [e], 0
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
