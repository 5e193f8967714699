"""The session's undo history: one immutable stack of steps (no VTK, no numerics).

A step records what one change replaced, never a copy of the session:

* `fields`: the session's values as they were (composition, postprocess,
  entries, stage, postprocess result, staleness), by reference: they are
  replaced on a change, never changed in place, so steps share them;
* the constraint layer either as `points`, the constraints of only the keys
  the change touched (None where a key had none) with their places in the
  layer's order, or as `layer`, the whole layer object a composition replaced.

So a gesture on k vertices costs O(k) in the history, whatever the number of
constraints (issue 18: copying the layer per step was O(constraints x changes)).
`History` values are immutable: push, pop and the redo side return new ones
and share every step below.

>>> h = History().push(Step(fields={"n": 1}))
>>> step, h2 = h.pop_undo()
>>> (h.depth, h2.depth, step.fields["n"])
(1, 0, 1)
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping


@dataclass(frozen=True)
class Step:
    """What one change replaced (see the module docstring)."""
    fields: Mapping = field(default_factory=dict)
    points: tuple = ()              # ((layer key, Constraint or None, its place or None), ...)
    layer: object = None            # a whole Layer, or None
    silent: bool = False            # not a change of the user's: a save's re-reading

    def __post_init__(self):
        object.__setattr__(self, "fields", MappingProxyType(dict(self.fields)))
        object.__setattr__(self, "points", tuple(self.points))


@dataclass(frozen=True)
class _Node:
    step: Step
    below: "_Node | None"
    depth: int


def _push(node, step):
    return _Node(step, node, (not step.silent) + (node.depth if node is not None else 0))


@dataclass(frozen=True)
class History:
    """Undo and redo stacks as shared linked lists; every method returns a new History."""
    undo: _Node | None = None
    redo: _Node | None = None

    @property
    def depth(self) -> int:
        """Number of undo entries (silent steps do not count)."""
        return self.undo.depth if self.undo is not None else 0

    @property
    def redo_depth(self) -> int:
        return self.redo.depth if self.redo is not None else 0

    def push(self, step: Step) -> "History":
        """A new change: its step on top, the redo side forgotten."""
        return History(_push(self.undo, step), None)

    def pop_undo(self) -> tuple[Step, "History"]:
        """(the top undo step, the history without it; redo unchanged)."""
        if self.undo is None:
            raise IndexError("nothing to undo")
        return self.undo.step, History(self.undo.below, self.redo)

    def pop_redo(self) -> tuple[Step, "History"]:
        if self.redo is None:
            raise IndexError("nothing to redo")
        return self.redo.step, History(self.undo, self.redo.below)

    def push_redo(self, step: Step) -> "History":
        return History(self.undo, _push(self.redo, step))

    def push_kept(self, step: Step) -> "History":
        """An undo step pushed by a redo: the redo side is kept."""
        return History(_push(self.undo, step), self.redo)

    def steps(self):
        """The undo steps, newest first."""
        node = self.undo
        while node is not None:
            yield node.step
            node = node.below


#: the session's fields an undo step restores (the layer is restored by key)
FIELDS = ("compose", "post", "entries", "stage", "post_result", "stale", "graph_options")


class Undoable:
    """Undo and redo of a session (stviz.app.session.Session) on its `history`:
    the session keeps `layer` and the FIELDS, and `_sync_editor()` puts the
    layer on its editor."""

    # -- undo ----------------------------------------------------------------------------
    def _step(self, keys=(), whole=False) -> Step:
        """What a change is about to replace: the fields, and the constraints of
        layer `keys` with their places in the layer's order (whole=True: the
        layer object itself, which the change replaces by another and never
        changes again)."""
        fields = {f: getattr(self, f) for f in FIELDS}
        if whole:
            return Step(fields, layer=self.layer)
        keys = list(dict.fromkeys(keys))
        held = [k for k in keys if k in self.layer]
        at = {k: i for i, k in enumerate(self.layer)} if held else {}
        return Step(fields, points=[(k, self.layer.get(k), at.get(k)) for k in keys])

    def _restore(self, st: Step) -> Step:
        """Put step `st` back (the layer's order too); returns the step that undoes that."""
        back = self._step([k for k, _, _ in st.points], whole=st.layer is not None)
        for f in FIELDS:
            setattr(self, f, st.fields[f])
        if st.layer is not None:
            self.layer = st.layer
        if st.points:
            touched = {k for k, _, _ in st.points}
            items = [(k, c) for k, c in self.layer.items() if k not in touched]
            for k, c, i in sorted((p for p in st.points if p[1] is not None), key=lambda p: p[2]):
                items.insert(i, (k, c))
            self.layer.clear()
            self.layer.update(items)
        self.stage.layer = self.layer
        self._sync_editor()
        return back

    def checkpoint(self, keys=(), whole=False) -> None:
        """Start an undo step: the session is about to change the constraints of
        layer `keys` (whole=True: to put another layer in place of this one)."""
        self.history = self.history.push(self._step(keys, whole))
        self.saved = False

    def drop_checkpoint(self) -> None:
        """Forget the last checkpoint (the change it was for did not happen)."""
        st, self.history = self.history.pop_undo()
        self._restore(st)

    def undo(self) -> bool:
        if not self.history.depth:
            return False
        self._walk("undo")
        self.saved = False
        return True

    def redo(self) -> bool:
        if not self.history.redo_depth:
            return False
        self._walk("redo")
        self.saved = False
        return True

    def _walk(self, side: str) -> None:
        """Restore the steps on `side` ('undo' or 'redo') up to and including the
        first that is not silent, pushing what undoes each onto the other side."""
        while True:
            h = self.history
            st, h = h.pop_undo() if side == "undo" else h.pop_redo()
            back = replace(self._restore(st), silent=st.silent)
            self.history = h.push_redo(back) if side == "undo" else h.push_kept(back)
            if not st.silent:
                return

    def reread(self) -> None:
        """Before a save puts a re-read layer and entries in place of these: a
        silent step on each side, so undo and redo across the save come back to
        these exactly (the steps below them were taken against them)."""
        st = self._step(whole=True)
        st = replace(st, silent=True)
        h = self.history
        if h.undo is not None:
            h = h.push_kept(st)
        if h.redo is not None:
            h = h.push_redo(st)
        self.history = h

    @property
    def can_undo(self) -> bool:
        return bool(self.history.depth)
