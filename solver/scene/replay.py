"""Replaying a scene: sources -> composition -> constraints -> postprocess.

    timeline = composed(scene)                       # sources + [[compose]] (§3, §5)
    stage = edit_stage(scene, timeline)              # one graph, every clip a group;
                                                     # the constraint layer solved (§4)
    tl = stage.timeline()                            # the solve written into the clips
    for op in scene.post:                            # [[post]] in order (§6), holding
        tl, result, graph = apply_post(...)          # every pin and drag

The editing session (stviz.session) runs exactly these functions, so what the
window shows, what `stviz apply` writes and what `stviz review` measures are
the same numbers, bit for bit.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..clip import Clip
from ..compose import Timeline, apply_op
from ..editor import Editor, unconverged_message
from ..errors import StvizError
from ..graph import MotionGraph
from ..metrics import same_frames
from ..motion import Motion
from .layer import Layer, Resolver, constrain, held_points, resolve
from .schema import POINT_OPS
from .schema import Scene

FRAME_ROUNDS = 3   # collision re-runs when the written frames still come too close


def graph_for(scene: Scene, motion: Motion, sample_every=None, groups=True) -> MotionGraph:
    """The scene's graph of `motion`: its sampling and [graph] options; with
    groups, each clip (motion.clip) is a group of its own (§3)."""
    labels = motion.clip if groups else None
    g = MotionGraph(motion, sample_every=sample_every or scene.sample_every,
                    prune_factor=scene.graph.get("prune_factor"), groups=labels,
                    prune_length=scene.graph.get("prune_length"))
    for key, fn in (("removed_edges", g.remove_edge), ("added_edges", g.add_edge)):
        for k, (a, b, s) in enumerate(scene.graph.get(key, [])):
            try:
                fn(a, b, s)
            except StvizError as e:
                raise StvizError(f"{scene.where}: [graph] {key}[{k}]: {e}") from None
    return g


def compose(timeline: Timeline, ops, where="compose") -> Timeline:
    """Apply composition entries in order; errors name the entry."""
    for k, op in enumerate(ops):
        try:
            timeline = apply_op(timeline, {kk: (tuple(v) if kk == "translation" else v)
                                           for kk, v in op.items()})
        except StvizError as e:
            raise StvizError(f"{where}[{k}] ({op.get('op')}): {e}") from None
    return timeline


def composed(scene: Scene, ops=None) -> Timeline:
    """The scene's sources after its composition entries (or `ops`)."""
    return compose(scene.timeline(), scene.compose if ops is None else ops,
                   where=f"{scene.where}: compose")


def write_back(tl: Timeline, motion: Motion) -> Timeline:
    """Split an edited timeline motion back into its clips (positions only)."""
    first = tl.span()[0]
    col = 0
    clips = []
    for c in tl.clips:
        n = c.motion.n_individuals
        lo = c.start - first               # the clip's frames and individuals, as runs
        starts, offsets, xy = motion._runs_of(np.arange(col, col + n), lo, lo + c.motion.n_frames)
        clips.append(c.with_placed_runs(starts, offsets, xy))
        col += n
    return Timeline(clips)


@dataclass
class Stage:
    """The constraint solve of a scene: the composed timeline, its graph, the
    resolved layer and the solved editor."""
    timeline_before: Timeline
    graph: MotionGraph
    resolver: Resolver
    layer: Layer
    editor: Editor
    seconds: float = 0.0
    #: what --clamp moved (one line per pin or drag), empty otherwise
    notes: list = field(default_factory=list)

    @property
    def held(self) -> list:
        return held_points(self.layer)

    def motion(self) -> Motion:
        """The edited timeline motion at every frame."""
        if not self.layer:
            return self.timeline_before.motion()
        return self.graph.displaced_motion(self.editor.positions)

    def timeline(self) -> Timeline:
        if not self.layer:
            return self.timeline_before
        return write_back(self.timeline_before, self.motion())


def _solve_exactly(ed: Editor, scene: Scene):
    """The exact solve, or a StvizError naming the residual reached and the cap
    when it stopped unconverged (a replay never writes what it did not solve)."""
    ed.solve_in_place()                  # not solve(): its (T, N, 2) return is planes x individuals
    if ed.stats.state == "unconverged":
        raise StvizError(f"{scene.where}: constraints: {unconverged_message(ed.stats)}")


def edit_stage(scene: Scene, timeline: Timeline, layer: Layer | None = None,
               solve: bool = True) -> Stage:
    """Graph of `timeline`, the scene's constraint layer (or `layer`) on an Editor
    with the scene's [solver] weights, solved."""
    t = time.perf_counter()
    g = graph_for(scene, timeline.motion())
    res = Resolver(timeline, g)
    if layer is None:
        layer = resolve(scene.constraints, res, where=f"{scene.where}: constraints")
    notes = []
    if scene.walkable is not None and layer:
        layer, notes = keep_points_inside(scene, layer, g)
    ed = Editor(g, **scene.solver)
    if scene.reach is not None:           # [scene] reach: every constraint's default (issue 20)
        ed.set_reach(scene.reach)
    constrain(ed, layer, res, where=f"{scene.where}: constraints")
    if solve and layer:
        _solve_exactly(ed, scene)
    return Stage(timeline, g, res, layer, ed, time.perf_counter() - t, notes)


def keep_points_inside(scene: Scene, layer: Layer, g: MotionGraph):
    """The pins and drags against the scene's walkable area: a target outside it
    is a StvizError naming the individual and frame; with ``scene.clamp`` every
    target outside or nearer a wall than the body radius (threshold / 2) is moved
    to the nearest point that radius inside, and (layer, notes) says which."""
    from ..post.walls import nearest_inside
    area = scene.walkable
    points = [c for c in layer.values() if c.kind in POINT_OPS]
    if not points:
        return layer, []
    col = {str(a): n for n, a in enumerate(g.ids)}
    row = {int(f): k for k, f in enumerate(g.sample_frames + g.motion.frame0)}
    z = np.array([complex(*c.value) if c.value is not None
                  else g.pos[g.vid_at(row[c.frame], col[str(c.agent)])] for c in points])
    if not scene.clamp:
        out = ~area.contains_xy(z.real, z.imag)
        if out.any():
            k = int(np.nonzero(out)[0][0])
            c = points[k]
            raise StvizError(
                f"{scene.where}: constraints: the {c.kind} of individual {c.agent} at frame {c.frame} "
                f"puts it at ({z[k].real:.4g}, {z[k].imag:.4g}), outside the {area.name} "
                f"({int(out.sum())} such point{'s' if out.sum() != 1 else ''}); move it inside, or give "
                f"--clamp to move such points to the nearest place inside")
        return layer, []
    q = nearest_inside(area, z, scene.threshold / 2)
    moved = np.nonzero(q != z)[0]
    if not len(moved):
        return layer, []
    layer = layer.copy()
    notes = []
    for k in moved:
        c = points[k]
        layer[c.key] = replace(c, value=(float(q[k].real), float(q[k].imag)))
        notes.append(f"--clamp: the {c.kind} of individual {c.agent} at frame {c.frame} moved from "
                     f"({z[k].real:.4g}, {z[k].imag:.4g}) to ({q[k].real:.4g}, {q[k].imag:.4g}), "
                     f"{abs(q[k] - z[k]):.3g} m, to stay {scene.threshold / 2:g} m inside the {area.name}")
    return layer, notes


@dataclass
class SceneResult:
    scene: Scene
    original: Motion                 # the sources on the timeline, before any edit
    composed: Timeline               # after composition
    stage: Stage                     # the constraint solve
    timeline: Timeline               # after every edit
    post: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def motion(self) -> Motion:
        return self.timeline.motion()

    @property
    def stages(self) -> list:
        """The constraint solves (one, or none without constraints)."""
        return [self.stage] if self.stage.layer else []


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
    P = motion.at(rows[ok], cols[ok])
    z = P[:, 0] + 1j * P[:, 1]
    fine = np.isfinite(z)
    out[np.nonzero(ok)[0][fine]] = z[fine]
    return out


def _held_vertices(g: MotionGraph, held) -> list:
    """The vertices of g at the (timeline id, timeline frame) pairs `held`."""
    m = g.motion
    row = {int(f): k for k, f in enumerate(g.sample_frames + m.frame0)}
    ids = {str(a): n for n, a in enumerate(m.ids)}
    hv = []
    for a, f in held or ():
        k, n = row.get(int(f)), ids.get(str(a))
        v = g.vid_at(k, n) if k is not None and n is not None else -1
        if v >= 0:
            hv.append(int(v))
    return hv


def apply_post(scene: Scene, tl: Timeline, op: dict, progress=None, original=None, held=()):
    """One postprocess entry ('collisions', 'timewarp', 'postprocess') on timeline `tl`.

    progress : callable(stage, iteration, info) -> False to cancel (solver.post.postprocess);
    original : the motion before the constraints (its speeds are what the time
               warp restores), used where it has the same ids and frames as `tl`;
    held     : (timeline id, timeline frame) pairs kept fixed: the pins and drags.
    Returns (new timeline, PostprocessResult, graph)."""
    from ..post.postprocess import options_from_spec, postprocess, retry_threshold
    opts = options_from_spec({k: v for k, v in op.items() if k not in ("op", "sample_every")},
                             where=op["op"])
    opts.setdefault("obstacles", scene.obstacles)
    opts.setdefault("threshold", scene.threshold)
    from ..post.walls import bind, check_source_inside, walkable_of
    opts["obstacles"] = bind(opts["obstacles"], opts["threshold"])   # body radius: threshold / 2
    area = walkable_of(opts["obstacles"]) if op["op"] != "timewarp" else None
    if area is not None and original is not None:
        check_source_inside(area, original, scene.where)
    if op["op"] == "collisions":
        opts.update(timewarp=False, resample=False)
    elif op["op"] == "timewarp":
        opts.update(threshold=1e-6, obstacles=[])
    g = graph_for(scene, tl.motion(), op.get("sample_every"), groups=False)
    z0 = positions_at(g, original) if original is not None and same_frames(original, g.motion) else None
    hv = _held_vertices(g, held)
    pr = postprocess(g, g.pos, progress=progress, original=z0, held=hv or None, **opts)
    from ..post.postprocess import check_finite
    what = f"{scene.where}: the {op['op']} entry's result"
    if pr.motion is not None:
        check_finite(pr.motion, what)
        return Timeline([Clip(pr.motion, "result", tl.span()[0])]), pr, g
    out = check_finite(g.displaced_motion(pr.positions), what)
    if op["op"] == "collisions":
        # The pass makes the straight segments between planes safe; the written
        # frames keep the source's detail between planes, which can come closer.
        # Check them, and re-run from the result with the threshold raised by
        # the shortfall (as postprocess does for its splines), a few rounds.
        from ..post.postprocess import check_frames
        thr, clr = opts["threshold"], opts.get("clearance", 0.0)
        fc = check_frames(out, opts["threshold"], opts["obstacles"])
        for _ in range(FRAME_ROUNDS):
            if (fc["pair_frames"] == 0 and fc["inside_frames"] == 0) or not pr.collisions.converged:
                break
            thr, clr = retry_threshold(thr, clr, opts["threshold"], fc, opts.get("clearance", 0.0))
            again = postprocess(g, pr.positions, progress=progress, original=z0, held=hv or None,
                                **{**opts, "threshold": thr, "clearance": clr,
                                   "patience": min(opts.get("patience", 200), 20),
                                   "max_seconds": min(opts.get("max_seconds", 60.0), 10.0)})
            met = _met_at(again.collisions, opts["threshold"], opts.get("clearance", 0.0))
            if met is None:
                break
            again.collisions = met
            again.threshold = pr.threshold
            pr = again
            out = g.displaced_motion(pr.positions)
            fc = check_frames(out, opts["threshold"], opts["obstacles"])
        pr.frame_check = fc           # the written frames, as solver.post.postprocess.unresolved judges them
    return write_back(tl, out), pr, g


def _met_at(cr, threshold: float, clearance: float):
    """A re-run at a raised threshold, judged at the scene's own: converged
    as it is, or stuck only on contacts (among held vertices, e.g. a start
    formation 0.72 m apart under a raised 0.75 m) that keep the scene's
    threshold and clearance -- then a copy with no contact left at the scene's
    threshold.  None when a contact breaks the scene's rules."""
    import dataclasses

    from ..post.obstacles import INSIDE_TOL
    if cr.converged:
        return cr
    if cr.reason != "stuck":
        return None
    for c in cr.remaining:
        if c.kind == "pair" and c.distance < threshold * (1 - 1e-9):
            return None
        if c.kind == "obstacle" and c.distance + clearance > INSIDE_TOL:
            return None
    return dataclasses.replace(cr, converged=True, reason="resolved", remaining=[], threshold=threshold)


def run_post(scene: Scene, tl: Timeline, original: Motion, held, ops=None, progress=None):
    """The postprocess entries in order; returns (timeline, [record dicts])."""
    records = []
    for k, op in enumerate(scene.post if ops is None else ops):
        t = time.perf_counter()
        try:
            tl, pr, g = apply_post(scene, tl, op, progress=progress, original=original, held=held)
        except StvizError as e:          # say which entry: 'resampling at 1e+06 fps would ...'
            if str(e).startswith(scene.where):
                raise
            raise StvizError(f"{scene.where}: post[{k}] ({op['op']}): {e}") from None
        records.append({"op": op["op"], "graph": g, "result": pr, "seconds": time.perf_counter() - t})
    return tl, records


def run_scene(scene: Scene, progress=None) -> SceneResult:
    """Replay the scene (see the module docstring); the same file gives the same
    result bit for bit."""
    t0 = time.perf_counter()
    say = progress or (lambda msg: None)
    original = scene.timeline().motion()
    if scene.compose:
        say(f"composing: {len(scene.compose)} operations")
    tl = composed(scene)
    stage = edit_stage(scene, tl, solve=False)
    if stage.layer:
        say(f"solving {len(stage.layer)} constraints on {stage.graph}")
        _solve_exactly(stage.editor, scene)
    edited = stage.timeline()
    ref = tl.motion()
    for op in scene.post:
        say(f"{op['op']} on the timeline")
    final, records = run_post(scene, edited, ref, stage.held)
    return SceneResult(scene, original, tl, stage, final, records, time.perf_counter() - t0)
