"""Paper §3: clips on a shared timeline; split, merge, copy; and §5's stitch on clips.

A scene is a :class:`Timeline` of clips (solver.clip.Clip: a Motion in its own
local coordinates plus where it plays on the shared timeline).  Every
operation returns new clips and never changes its inputs, so undo is "keep
the old timeline" and the scene's composition is a list of plain dicts
replayed by :func:`apply_op`:

>>> from solver.dev.synth import two_rows
>>> tl = Timeline([Clip(two_rows(), "walk")])
>>> tl = apply_op(tl, {"op": "split_time", "clip": "walk", "frame": 45})
>>> tl.names
['walk.1', 'walk.2']
>>> tl = apply_op(tl, {"op": "stitch", "clips": ["walk.1", "walk.2"]})
>>> tl.motion().positions.shape     # every clip on one frame axis, NaN where absent
(91, 5, 2)

Frames in operations are *timeline* frames (clip.start + row of the clip).
Individuals in operations (``agents`` of split_group) are the ids of that
clip's own Motion.

Stitching (:func:`stitch`; the numerics are stitching.py's) works on the graph:
matching and alignment at the boundary frames, the intermediate graph W~ of
Eq. 11, temporal features copied from each clip, then §4's two-step solve
(Editor with temporal_c); the solved displacement of the samples is
interpolated in time onto every frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .clip import Clip
from .errors import StvizError
from .motion import Motion, as_complex, as_xy
from typing import TYPE_CHECKING

if TYPE_CHECKING:     # the stitching (the whole solver) is imported where a stitch runs
    from .stitching import MotionStitch
from .validate import check_int, check_point


def check_same_fps(clips):
    fps = {c.motion.fps for c in clips}
    if len(fps) > 1:
        raise StvizError("clips play on one timeline only at one frame rate: "
                         + ", ".join(f"{c.name!r} at {c.motion.fps:g} fps" for c in clips))


def _unique_ids(clips) -> list[list]:
    """Ids per clip, unique across clips: an id (compared as text) held by more than
    one clip becomes '<clip name>:<id>' in every clip that holds it."""
    count: dict[str, int] = {}
    for c in clips:
        for a in set(map(str, c.motion.ids)):
            count[a] = count.get(a, 0) + 1
    out, taken = [], set()
    for c in clips:
        ids = []
        for a in c.motion.ids:
            new = f"{c.name}:{a}" if count[str(a)] > 1 else a
            k = 2
            while str(new) in taken:          # a renamed id may meet an existing one
                new = f"{c.name}:{a}#{k}"
                k += 1
            taken.add(str(new))
            ids.append(new)
        out.append(ids)
    return out


def _union_runs(clips, frame_of: Clip):
    """The runs of several clips in the local coordinates of `frame_of`, on the
    timeline frames [first start, last stop): (starts, offsets, xy, frames, ids,
    first), without a frames x individuals table."""
    first = min(c.start for c in clips)
    stop = max(c.stop for c in clips)
    ids = _unique_ids(clips)
    starts, lengths, xys = [], [], []
    for c in clips:
        m = c.motion
        xy = m.xy
        same = c.angle == frame_of.angle and c.translation == frame_of.translation
        if not same:
            xy = as_xy(frame_of.to_local(c.to_world(as_complex(xy))))
        else:
            xy = as_xy(as_complex(xy))       # the complex round trip the dense union made
        starts.append(m.starts + np.where(m.lengths > 0, c.start - first, 0))
        lengths.append(m.lengths)
        xys.append(xy)
    lengths = np.concatenate(lengths) if lengths else np.zeros(0, np.int64)
    offsets = np.zeros(len(lengths) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return (np.concatenate(starts), offsets, np.concatenate(xys), stop - first,
            [a for i in ids for a in i], first)


# -- the timeline ------------------------------------------------------------------
class Timeline:
    """Several clips playing together (§3 shared timeline); immutable.

    All clips share one frame rate.  `motion()` places every clip on one frame
    axis; ids clashing between clips are prefixed with the clip name.
    """

    def __init__(self, clips=()):
        clips = tuple(clips)
        for c in clips:
            if not isinstance(c, Clip):
                raise StvizError(f"a Timeline holds Clips, got {type(c).__name__}")
        names = [c.name for c in clips]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise StvizError(f"clip names must be unique in a timeline: {', '.join(map(repr, dup))}")
        check_same_fps(clips)
        self.clips = clips

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.clips]

    @property
    def fps(self) -> float | None:
        return self.clips[0].motion.fps if self.clips else None

    def __len__(self):
        return len(self.clips)

    def __iter__(self):
        return iter(self.clips)

    def __getitem__(self, name: str) -> Clip:
        return self.clip(name)

    def clip(self, name: str) -> Clip:
        for c in self.clips:
            if c.name == name:
                return c
        raise StvizError(f"no clip named {name!r} (clips: {', '.join(map(repr, self.names)) or 'none'})")

    def span(self) -> tuple[int, int]:
        """(first frame, one past the last) over all clips."""
        if not self.clips:
            raise StvizError("the timeline has no clips")
        return min(c.start for c in self.clips), max(c.stop for c in self.clips)

    def add(self, *clips: Clip) -> "Timeline":
        return Timeline(self.clips + clips)

    def remove(self, name: str) -> "Timeline":
        self.clip(name)
        return Timeline(c for c in self.clips if c.name != name)

    def replace(self, old, new) -> "Timeline":
        """Clips named in `old` taken out; `new` clips put where the first of them was."""
        old = [old] if isinstance(old, str) else list(old)
        for n in old:
            self.clip(n)
        at = min(self.names.index(n) for n in old)
        keep = [c for c in self.clips if c.name not in old]
        before = [c for c in self.clips[:at] if c.name not in old]
        return Timeline(before + list(new) + keep[len(before):])

    def fresh_name(self, base: str) -> str:
        """`base`, or `base-2`, `base-3`, ... whichever no clip has."""
        name, k = base, 2
        while name in self.names:
            name, k = f"{base}-{k}", k + 1
        return name

    def ids(self) -> dict[str, list]:
        """Timeline id of every individual, per clip name (the ids `motion()` uses)."""
        return dict(zip(self.names, _unique_ids(self.clips)))

    def motion(self) -> Motion:
        """Every clip placed (world coordinates) on one frame axis.

        Row 0 is timeline frame `span()[0]` (also the Motion's frame0); NaN
        where an individual is absent.  Its `clip` names each column's clip.
        """
        self.span()                                   # (raises on an empty timeline)
        world = [c.replace(motion=c.placed(), translation=0j, angle=0.0) for c in self.clips]
        starts, offsets, xy, F, ids, first = _union_runs(world, world[0])
        clip_of = [c.name for c in self.clips for _ in range(c.motion.n_individuals)]
        return Motion.from_runs(ids, starts, xy, self.fps, first, "timeline", clip=clip_of,
                                offsets=offsets, n_frames=F)

    def __repr__(self):
        return "Timeline(" + ", ".join(map(repr, self.clips)) + ")"


# -- split and merge (§3) ---------------------------------------------------------
def _check_names(names, n, default):
    if names is None:
        return default
    names = list(names)
    if len(names) != n:
        raise StvizError(f"expected {n} names, got {names!r}")
    return names


def split_time(clip: Clip, frame: int, names=None) -> tuple[Clip, Clip]:
    """Cut a clip at timeline frame `frame`, which belongs to both halves:
    the first plays frames start..frame, the second frame..stop-1 (so stitching
    them back has T = t + t' - 1).  Individuals absent from a half are dropped
    from it.  Both keep the placement; names default '<name>.1', '<name>.2'.

    The two graphs meet in a plane at `frame` when frame - start is a multiple
    of the sampling step (MotionGraph samples rows 0, s, 2s, ...); stitch()
    lays its own sample lattice through the joint, so it needs no such care.
    """
    f = check_int(frame, f"clip {clip.name!r}: split frame")
    if not clip.start < f < clip.stop - 1:
        raise StvizError(f"clip {clip.name!r}: split frame {f} must lie strictly inside its frames "
                         f"{clip.start}..{clip.stop - 1}")
    n1, n2 = _check_names(names, 2, [f"{clip.name}.1", f"{clip.name}.2"])
    r = f - clip.start
    halves = []
    for nm, (lo, hi), st in ((n1, (0, r + 1), clip.start), (n2, (r, clip.motion.n_frames), f)):
        m = clip.motion.window(lo, hi)
        if m.n_individuals == 0:
            raise StvizError(f"clip {clip.name!r}: nobody is present in frames {st}..{st + hi - lo - 1}")
        halves.append(clip.replace(motion=m, name=nm, start=st))
    return halves[0], halves[1]


def _trim(clip: Clip) -> Clip:
    """Drop leading and trailing frames where nobody is present."""
    m = clip.motion
    here = m.lengths > 0                      # runs start and end on a sample
    if not here.any():
        raise StvizError(f"clip {clip.name!r}: nobody in it is present at any frame")
    lo, hi = int(m.starts[here].min()), int((m.starts + m.lengths)[here].max())
    if (lo, hi) == (0, clip.motion.n_frames):
        return clip
    return clip.replace(motion=clip.motion.window(lo, hi), start=clip.start + lo)


def split_group(clip: Clip, agents, names=None) -> tuple[Clip, Clip]:
    """Divide a clip into the chosen individuals and the rest (both non-empty), each
    its own clip (so its own graph and formation edges).  Frames where nobody of a
    subgroup is present are trimmed from its ends.  Names default '<name>.1' (chosen),
    '<name>.2' (the rest)."""
    m = clip.motion
    agents = [agents] if isinstance(agents, (str, int, np.integer)) else list(agents)
    idx = []
    for a in agents:
        try:
            idx.append(m.index_of(a))
        except StvizError:
            raise StvizError(f"clip {clip.name!r}: no individual with id {a!r}") from None
    idx = sorted(set(idx))
    rest = [i for i in range(m.n_individuals) if i not in idx]
    if not idx or not rest:
        raise StvizError(f"clip {clip.name!r}: split_group needs at least one chosen individual and "
                         f"at least one other (chose {len(idx)} of {m.n_individuals})")
    n1, n2 = _check_names(names, 2, [f"{clip.name}.1", f"{clip.name}.2"])
    return tuple(_trim(clip.replace(motion=m.select([m.ids[i] for i in part]), name=nm))
                 for nm, part in ((n1, idx), (n2, rest)))


def merge(clips, name: str | None = None) -> Clip:
    """One clip holding the individuals of all `clips` over the union of their
    frames (NaN where absent), in the placement of the first clip.  Ids clashing
    between clips are prefixed with the clip name.  Its graph's formation edges
    across the groups come from the triangulation of the union in each plane:
    MotionGraph(merged.motion) re-triangulates.  Clips need not overlap in time."""
    clips = list(clips)
    if not clips:
        raise StvizError("merge needs at least one clip")
    check_same_fps(clips)
    base = clips[0]
    starts, offsets, xy, F, ids, first = _union_runs(clips, base)
    m0 = base.motion
    labels = [c.motion.clip for c in clips]          # per-individual clip names, when all have them
    m = Motion.from_runs(ids, starts, xy, m0.fps, m0.frame0 - (base.start - first),
                         "merge of " + ", ".join(c.name for c in clips), dict(m0.meta),
                         None if None in labels else [n for lab in labels for n in lab],
                         offsets=offsets, n_frames=F)
    return base.replace(motion=m, name=name or "+".join(c.name for c in clips), start=first)


# -- stitching (§5, numerics in stitching.py) ---------------------------------------
@dataclass
class ClipStitch:
    """What stitch() made.

    clip      : the stitched clip: a's name-space, placement and start, Fa + Fb - 1 frames.
    aligned_b : b with the rigid alignment folded into its placement (b's start kept).
    details   : the stitch.MotionStitch (matching, boundary_rms, intermediate W~, graph,
                editor, samples, joint_sample ...), in a's local coordinates.
    """
    clip: Clip
    aligned_b: Clip
    details: MotionStitch

    @property
    def matching(self) -> list:
        """[(id in a, id in b)] of the individuals joined at the boundary."""
        return self.details.matching

    @property
    def boundary_rms(self) -> float:
        return self.details.boundary_rms


def stitch(a: Clip, b: Clip, name: str | None = None, **options) -> ClipStitch:
    """§5: clip b played after clip a, as one clip of Fa + Fb - 1 frames (see
    stitch.stitch_motions for the method and `options`: alpha, beta,
    sample_every, prune_factor, blend_frames, match, align, joint, velocity_blend).

    Works in a's local coordinates (b placed, then brought into them), so the
    result keeps a's placement and start; b's start is ignored (it plays right
    after a, the joint frame belonging to both).  Matched individuals keep a's
    ids; b's others keep theirs, prefixed '<b name>:' where they clash.
    """
    check_same_fps([a, b])
    unknown = set(options) - set(STITCH_OPTIONS)
    if unknown:
        raise StvizError(f"stitch has no option {sorted(unknown)[0]!r} "
                         f"(options: {', '.join(STITCH_OPTIONS)})")
    m = b.motion                                        # its runs, in a's frame
    mb = Motion.from_runs(list(m.ids), m.starts, as_xy(a.to_local(b.to_world(as_complex(m.xy)))),
                          m.fps, m.frame0, m.source, offsets=m.offsets, n_frames=m.n_frames)
    from .stitching import stitch_motions
    st = stitch_motions(a.motion, mb, names=(f"clip {a.name!r}", f"clip {b.name!r}"),
                        frames=(a.stop - 1, b.start), prefix=b.name, **options)
    r, t = st.rotation, st.translation
    # world of aligned b: Ta(r Ta^-1(Tb x) + t) = r e_b x + r (t_b - t_a) + e_a t + t_a
    aligned_b = b.replace(angle=b.angle + float(np.angle(r)),
                          translation=complex(r * (b.translation - a.translation)
                                              + a.rotation * t + a.translation))
    clip = a.replace(motion=st.motion, name=name or f"{a.name}~{b.name}")
    return ClipStitch(clip, aligned_b, st)


STITCH_OPTIONS = ("alpha", "beta", "sample_every", "prune_factor", "blend_frames", "match", "align",
                  "joint", "velocity_blend")


# -- composition entries: operations as plain dicts ---------------------------------
_REQUIRED = object()


def _get(op, key, default=_REQUIRED):
    if key in op:
        return op[key]
    if default is _REQUIRED:
        raise StvizError(f"operation {op.get('op')!r} needs {key!r}: {op!r}")
    return default


def _names(tl: Timeline, op, defaults):
    names = _get(op, "names", None)
    if names is None:
        return [tl.fresh_name(d) for d in defaults]
    return _check_names(names, len(defaults), defaults)


def _op_split_time(tl, op):
    c = tl.clip(_get(op, "clip"))
    names = _names(tl, op, [f"{c.name}.1", f"{c.name}.2"])
    return tl.replace(c.name, split_time(c, _get(op, "frame"), names))


def _op_split_group(tl, op):
    c = tl.clip(_get(op, "clip"))
    names = _names(tl, op, [f"{c.name}.1", f"{c.name}.2"])
    return tl.replace(c.name, split_group(c, _get(op, "agents"), names))


def _op_merge(tl, op):
    clips = [tl.clip(n) for n in _get(op, "clips")]
    name = _get(op, "name", None) or tl.fresh_name("+".join(c.name for c in clips))
    return tl.replace([c.name for c in clips], [merge(clips, name)])


def _op_stitch(tl, op):
    pair = list(_get(op, "clips"))
    if len(pair) != 2:
        raise StvizError(f"stitch needs two clips, got {pair!r}")
    a, b = (tl.clip(n) for n in pair)
    name = _get(op, "name", None) or tl.fresh_name(f"{a.name}~{b.name}")
    opts = {k: v for k, v in op.items() if k not in ("op", "clips", "name")}
    return tl.replace([a.name, b.name], [stitch(a, b, name, **opts).clip])


def _op_duplicate(tl, op):
    c = tl.clip(_get(op, "clip"))
    name = _get(op, "name", None) or tl.fresh_name(f"{c.name}.copy")
    return tl.add(c.duplicate(name))


def _op_place(tl, op):
    c = tl.clip(_get(op, "clip"))
    ch = {}
    if "start" in op:
        ch["start"] = op["start"]
    if "translation" in op:
        ch["translation"] = check_point(op["translation"], f"clip {c.name!r}: translation")
    if "angle" in op:
        ch["angle"] = op["angle"]
    return tl.replace(c.name, [c.replace(**ch)])


def _op_move(tl, op):
    c = tl.clip(_get(op, "clip"))
    return tl.replace(c.name, [c.moved(op.get("by", (0.0, 0.0)), op.get("rotate", 0.0),
                                       op.get("about"), op.get("shift", 0))])


def _op_remove(tl, op):
    return tl.remove(_get(op, "clip"))


def _op_rename(tl, op):
    c = tl.clip(_get(op, "clip"))
    return tl.replace(c.name, [c.replace(name=_get(op, "name"))])


def carried(before: Timeline, op: dict, after: Timeline, clip: str, agent, frame: int):
    """Where composition `op` (taking `before` to `after`) puts what clip `clip`
    held of its individual `agent` (the clip's own id) at timeline frame
    `frame`: a list of (clip name, timeline frame), [] when it is gone, None
    when this op does not say (merge, stitch: the caller matches ids).

    split_time: the half that plays that frame (both at the cut frame, which
    belongs to both); split_group: the individual's part; rename: the new
    name; a clip that keeps its name (move, place, duplicate, other clips'
    ops) keeps it, its frames shifted with its start."""
    kind = op.get("op")
    if kind in ("merge", "stitch"):
        names = {str(n) for n in op.get("clips", ())}
        if clip in names:
            return None
    if kind in ("split_time", "split_group") and clip == op.get("clip"):
        c = before.clip(clip)
        names = _names(before, op, [f"{c.name}.1", f"{c.name}.2"])
        if kind == "split_time":
            f = int(op["frame"])
            which = [names[0]] if frame < f else [names[1]] if frame > f else list(names)
        else:
            chosen = {str(a) for a in ([op["agents"]] if isinstance(op["agents"], (str, int))
                                       else op["agents"])}
            which = [names[0] if str(agent) in chosen else names[1]]
        return [(n, int(frame)) for n in which
                if str(agent) in {str(a) for a in after.clip(n).motion.ids}]
    if kind == "rename" and clip == op.get("clip"):
        clip_after = str(op["name"])
    else:
        clip_after = clip
    if clip_after not in after.names:
        return []
    shift = after.clip(clip_after).start - before.clip(clip).start
    return [(clip_after, int(frame) + int(shift))]


# name: (function, required keys, optional keys)
OPS = {
    "split_time": (_op_split_time, {"clip", "frame"}, {"names"}),
    "split_group": (_op_split_group, {"clip", "agents"}, {"names"}),
    "merge": (_op_merge, {"clips"}, {"name"}),
    "stitch": (_op_stitch, {"clips"}, {"name", *STITCH_OPTIONS}),          # clips: [a, b]
    "duplicate": (_op_duplicate, {"clip"}, {"name"}),
    "place": (_op_place, {"clip"}, {"start", "translation", "angle"}),    # absolute
    "move": (_op_move, {"clip"}, {"by", "rotate", "about", "shift"}),     # relative
    "remove": (_op_remove, {"clip"}, set()),
    "rename": (_op_rename, {"clip", "name"}, set()),
}


def apply_op(timeline: Timeline, op: dict) -> Timeline:
    """Apply one operation, a plain dict {'op': name, ...} (see OPS), and return the
    new timeline (the old one is unchanged).  New clips take the place of the
    ones they came from; default names are made unique in the timeline."""
    if not isinstance(op, dict) or "op" not in op:
        raise StvizError(f"an operation is a dict with an 'op' key, got {op!r}")
    if op["op"] not in OPS:
        raise StvizError(f"unknown operation {op['op']!r} (known: {', '.join(OPS)})")
    fn, required, optional = OPS[op["op"]]
    missing = sorted(required - set(op))
    if missing:
        raise StvizError(f"operation {op['op']!r} needs {missing[0]!r}: {op!r}")
    extra = sorted(set(op) - required - optional - {"op"})
    if extra:
        raise StvizError(f"operation {op['op']!r} has no option {extra[0]!r} "
                         f"(options: {', '.join(sorted(required | optional))})")
    return fn(timeline, op)
