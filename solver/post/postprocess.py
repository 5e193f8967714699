"""Paper §6: the postprocess pipeline -- collisions, time warping, resampling.

    edited vertex positions (the Editor's result)
      -> §6.1 collision and obstacle avoidance   (collisions.avoid_collisions)
      -> §6.2 time warping, Eq. 12               (timewarp.time_warp)
      -> splines through v' at t', at the fps    (resample.resample)
      -> Motion, ready for io.write_csv

>>> from solver import Circle, Editor, MotionGraph
>>> from solver.dev.synth import two_rows
>>> g = MotionGraph(two_rows())
>>> ed = Editor(g); ed.pin(0, 0); ed.drag(0, g.T - 1, (4.0, 0.6)); _ = ed.solve()
>>> res = postprocess(g, ed.positions, obstacles=[Circle((1.5, -3.0), 0.5)], threshold=0.5,
...                   held=list(ed.fixed))
>>> res.ok, res.frames_ok, res.motion.n_individuals
(True, True, 5)

The splines leave the piecewise-linear trajectories between vertices, so the
resampled frames are measured again (``res.frame_check``); where they come
closer than the threshold or into an obstacle, collision avoidance runs again
with a raised threshold / clearance (``spline_rounds``).
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from .collisions import CollisionResult, avoid_collisions
from ..errors import StvizError
from ..graph import MotionGraph
from ..motion import Motion
from .obstacles import INSIDE_TOL, as_obstacles
from .walls import bind
from .resample import frame_grid, resample as _resample
from .timewarp import TimeWarp, speed_deviation, time_warp
from ..validate import MAX_DISTANCE, MAX_FRAME, check_fps, check_int, check_number


@dataclass
class PostprocessResult:
    """positions  : (V,) complex after collision avoidance.
    times      : (T,) sample times t' (the original times if time warping is off).
    motion     : resampled Motion (None if resampling is off).
    collisions : CollisionResult; timewarp : TimeWarp or None.
    speed_deviation : {'before', 'after'}: (N,) RMS speed error per individual (m/s)
                 of the collision-free positions at the original and at the new times.
    frame_check : the resampled frames measured (see `check_frames`).
    timings    : seconds per stage and in total.
    rounds     : one dict per spline round: threshold and clearance used, passes,
                 converged, and the frame check.  The result is the last round
                 whose collision avoidance converged (or round 0).
    """
    positions: np.ndarray
    times: np.ndarray
    motion: Motion | None
    collisions: CollisionResult
    timewarp: TimeWarp | None
    speed_deviation: dict
    frame_check: dict
    timings: dict = field(default_factory=dict)
    rounds: list = field(default_factory=list)
    threshold: float = 0.5       # what was asked (the rounds may have raised it)
    clearance: float = 0.0

    @property
    def ok(self) -> bool:
        """No collision or penetration remains on the piecewise-linear trajectories."""
        return self.collisions.converged

    @property
    def frames_ok(self) -> bool:
        """The resampled frames keep the threshold and stay outside the obstacles."""
        fc = self.frame_check
        return bool(fc) and fc["pair_frames"] == 0 and fc["inside_frames"] == 0

    def report(self) -> str:
        lines = [self.collisions.report()]
        if self.timewarp is not None:
            tw = self.timewarp
            b, a = self.speed_deviation["before"], self.speed_deviation["after"]
            lines.append(f"time warping: duration {self.times[-1] - self.times[0]:.2f} s, "
                         f"Eq. 12 energy {tw.energy_before:.4g} -> {tw.energy_after:.4g}, "
                         f"mean speed error {np.nanmean(b):.3f} -> {np.nanmean(a):.3f} m/s")
        if self.motion is not None:
            fc = self.frame_check
            lines.append(f"resampled: {self.motion.n_frames} frames at {self.motion.fps:g} fps; "
                         f"{fc['pair_frames']} frames with a pair closer than the threshold "
                         f"(closest {fc['closest']:.3f} m), {fc['inside_frames']} with a point "
                         f"inside an obstacle; {len(self.rounds)} spline round(s)")
        lines.append("timings: " + ", ".join(f"{k} {v:.3f} s" for k, v in self.timings.items()))
        return "\n".join(lines)


def retry_threshold(thr: float, clr: float, threshold: float, fc: dict, clearance: float = 0.0):
    """The threshold and clearance of the next collision round when the written
    frames (check_frames result `fc`) still come closer than `threshold`, or
    into an obstacle: each raised by 1.5x the shortfall (plus 1 mm)."""
    if fc["pair_frames"]:
        thr += 1.5 * (threshold - fc["closest"])
    if fc["inside_frames"]:
        clr += 1.5 * (fc["deepest"] + clearance) + 1e-3
    return thr, clr


#: points an obstacle's depth is taken of at once (frame_depths)
DEPTH_CHUNK = 1 << 17


def frame_depths(positions, obstacles, near: float | None = None, segments: bool = False) -> np.ndarray:
    """(F,) the largest depth inside any of `obstacles` of the individuals present
    on each frame of `positions`, a Motion (its runs: memory follows the
    samples) or (F, N, 2) (NaN: absent), -inf on a frame without anyone: the
    depths of every frame's points taken together, in chunks of DEPTH_CHUNK
    points (the same numbers as frame by frame).

    near: a walkable area's depths below -near are not searched for (-inf);
    segments: a walkable area's walls are also tested on the straight segments
    between consecutive frames (a crossing between two frames counts on the
    earlier one)."""
    if isinstance(positions, Motion):
        m = positions
        F = m.n_frames
        f, _, xy = m.samples_by_frame()                        # by frame, then N order
        n_of, f_of = m.run_index()
        ok = ~np.isnan(m.xy[:, 0])
        k = np.nonzero((n_of[:-1] == n_of[1:]) & ok[:-1] & ok[1:])[0]   # k, k + 1: one run
        k = k[np.lexsort((n_of[k], f_of[k]))]
        seg = (f_of[k], m.xy[k], m.xy[k + 1])
    else:
        P = np.asarray(positions)
        F = P.shape[0]
        here = ~np.isnan(P[:, :, 0])
        f, i = np.nonzero(here)
        xy = P[f, i]
        seg = None
    out = np.full(F, -np.inf)
    if not obstacles:
        return out

    def depth(ob, z):
        if near is not None and getattr(ob, "unbounded", False):
            return ob.depth(z, near=near)
        return ob.depth(z)
    for a in range(0, len(f), DEPTH_CHUNK):
        ff = f[a:a + DEPTH_CHUNK]
        z = xy[a:a + DEPTH_CHUNK, 0] + 1j * xy[a:a + DEPTH_CHUNK, 1]
        d = depth(obstacles[0], z)
        for ob in obstacles[1:]:
            d = np.maximum(d, depth(ob, z))
        np.maximum.at(out, ff, d)
    walls = [ob for ob in obstacles if getattr(ob, "unbounded", False)] if segments else []
    if walls and seg is None:
        both = here[:-1] & here[1:]
        fs, i = np.nonzero(both)
        seg = (fs, P[fs, i], P[fs + 1, i])
    if walls and len(seg[0]):
        fs, p0, p1 = seg
        z0, z1 = p0[:, 0] + 1j * p0[:, 1], p1[:, 0] + 1j * p1[:, 1]
        for ob in walls:
            _, d = ob.deepest_on_segments(z0, z1, near=0.0)
            np.maximum.at(out, fs, d)
    return out


def check_frames(motion: Motion, threshold: float, obstacles=(), clearance: float = 0.0) -> dict:
    """Measure a Motion frame by frame: frames where two individuals are closer
    than `threshold` (pair_frames), frames where one is inside an obstacle grown
    by `clearance` (inside_frames), the smallest distance between two
    individuals (closest) and the largest depth inside an obstacle (deepest,
    negative when everyone stays outside)."""
    obstacles = bind(as_obstacles(obstacles), threshold)
    pair_frames = inside_frames = 0
    closest, deepest = np.inf, -np.inf
    frames, pairs = [], set()
    cut = threshold * (1 - 1e-9)
    ob_depth = frame_depths(motion, obstacles, near=clearance + 0.5, segments=True) if obstacles else None
    f_all, n_all, xy_all = motion.samples_by_frame()              # by frame, then N order
    rows, first = np.unique(f_all, return_index=True)
    bounds = np.r_[first, len(f_all)]
    for g, f in enumerate(rows):
        here = n_all[bounds[g]:bounds[g + 1]]
        p = xy_all[bounds[g]:bounds[g + 1]]
        bad = False
        if len(p) >= 2:
            tree = cKDTree(p)
            d, _ = tree.query(p, k=2)
            closest = min(closest, float(d[:, 1].min()))
            if threshold > 0 and d[:, 1].min() < cut:
                pair_frames += 1
                bad = True
                for a, b in tree.query_pairs(cut, output_type="ndarray"):
                    if np.hypot(*(p[a] - p[b])) < cut:
                        pairs.add(frozenset((here[a], here[b])))
        if obstacles and len(p):
            depth = float(ob_depth[f])
            deepest = max(deepest, depth)
            if depth + clearance > INSIDE_TOL:
                inside_frames += 1
                bad = True
        if bad:
            frames.append(motion.frame0 + int(f))
    return {"pair_frames": pair_frames, "inside_frames": inside_frames, "closest": closest,
            "deepest": deepest, "pairs": len(pairs), "frames": frames}


def postprocess(graph: MotionGraph, positions=None, obstacles=(), threshold: float = 0.5,
                held=None, timewarp: bool = True, smoothness: float = 0.1,
                max_factor: float = 4.0, resample: bool = True, fps: float | None = None,
                clearance: float = 0.0, spline_rounds: int = 3, progress=None,
                original=None, **collision_options) -> PostprocessResult:
    """Run §6 on edited positions.

    graph     : the MotionGraph the positions belong to.
    positions : (V,) complex (``editor.positions``) or (T, N, 2) (``editor.solve()``).
    obstacles : Obstacle objects or dicts; threshold : metres between individuals;
                clearance : metres from obstacles.
    held      : vertices to keep fixed, e.g. ``list(editor.fixed)`` (the pins and
                drags).  The editor's other linear constraints (velocity, line,
                relative position) are not re-imposed by the postprocess.
    timewarp, smoothness, max_factor : §6.2 (see timewarp.time_warp).
    original  : (V,) complex positions whose speeds the time warp restores (the
                motion before editing); default graph.pos.
    resample, fps : §6.2's splines at `fps` (default the clip's).
    spline_rounds : the splines bulge away from the piecewise-linear
                trajectories the collision passes made safe; if the resampled
                frames come closer than the threshold (or into an obstacle),
                collision avoidance is run again from its result with the
                threshold (clearance) raised by 1.5x the shortfall, then
                re-timed and resampled, at most this many times.
    progress  : callable(stage, iteration, info) -> False to cancel; stages
                'collisions' (each pass), 'timewarp', 'resample' (once per round).
    collision_options : passed to collisions.avoid_collisions (max_iterations,
                max_seconds, patience, hold, max_move, max_rows, margin).
    """
    t0 = _time.perf_counter()
    g = graph
    if not isinstance(g, MotionGraph):
        raise StvizError(f"postprocess needs a MotionGraph, got {type(g).__name__}")
    if int(spline_rounds) != spline_rounds or spline_rounds < 0:
        raise StvizError(f"spline_rounds must be an integer >= 0, got {spline_rounds}")
    if fps is not None:
        fps = check_fps(fps, "fps")
    # a walkable area keeps the body radius of the threshold asked (the spline
    # rounds raise the threshold between individuals, not the walls' radius)
    obstacles = bind(as_obstacles(obstacles), threshold)
    z = g.vertex_positions(positions)
    thr, clr = float(threshold), float(clearance)
    rounds = []
    t_col = t_tw = t_rs = 0.0
    for k in range(int(spline_rounds) + 1):
        ta = _time.perf_counter()
        col = avoid_collisions(g, z, threshold=thr, obstacles=obstacles, held=held,
                               clearance=clr, progress=progress, **collision_options)
        tb = _time.perf_counter()
        tw = None
        times = g.times.astype(float)
        if timewarp and col.reason != "cancelled":
            tw = time_warp(g, col.positions, smoothness=smoothness, max_factor=max_factor,
                           original=original)
            times = frame_grid(tw.times, g.motion.fps if fps is None else fps) if resample else tw.times
            if progress is not None:
                progress("timewarp", k, {"duration": float(times[-1] - times[0]),
                                         "energy_before": tw.energy_before,
                                         "energy_after": tw.energy_after})
        tc = _time.perf_counter()
        motion, fc = None, {}
        if resample and col.reason != "cancelled":
            motion = _resample(g, col.positions, times, fps=fps)
            fc = check_frames(motion, threshold, obstacles, clearance)
            if progress is not None:
                progress("resample", k, {"frames": motion.n_frames, **fc})
        td = _time.perf_counter()
        t_col, t_tw, t_rs = t_col + tb - ta, t_tw + tc - tb, t_rs + td - tc
        rounds.append({"threshold": thr, "clearance": clr, "passes": col.iterations,
                       "converged": col.converged, **fc})
        if k and not col.converged:
            # the raised threshold cannot be met (pins, held ends): keep the previous
            # round, which met at least the requested one
            break
        kept = (col, tw, times, motion, fc)
        if (motion is None or not col.converged or k == spline_rounds
                or (fc["pair_frames"] == 0 and fc["inside_frames"] == 0)):
            break
        thr, clr = retry_threshold(thr, clr, threshold, fc, clearance)
        z = col.positions
    col, tw, times, motion, fc = kept
    dev = {"before": speed_deviation(g, col.positions, original=original),
           "after": speed_deviation(g, col.positions, times, original=original)}
    timings = {"collisions_s": t_col, "timewarp_s": t_tw, "resample_s": t_rs,
               "total_s": _time.perf_counter() - t0}
    return PostprocessResult(col.positions, times, motion, col, tw, dev, fc, timings, rounds,
                             float(threshold), float(clearance))


# -- the one rule for the results commands report ------------------------------------------
#: postprocess entries that promise a threshold between individuals and clearance
#: from the obstacles (a 'timewarp' entry only re-times)
KEEPS_CLEARANCE = ("collisions", "postprocess")


def unresolved(records) -> list[dict]:
    """What the postprocess entries that promise clearance (KEEPS_CLEARANCE) did
    not achieve, one dict per such entry: `records` as solver.scene.replay.run_post
    returns them (op, graph, result).  An entry is unresolved when its
    collision passes stopped with contacts left (any reason: max_iterations,
    max_seconds, stalled, stuck on held or pinned vertices) or when the frames
    it wrote come closer than its threshold or into an obstacle.  Each dict:
    index, op, reason, threshold, pairs (individual pairs closer than the
    threshold), closest (m), penetrations, deepest (m), frames (frame numbers
    with a problem, as written, or of the remaining contacts).  Empty when every
    such entry kept its promise: the one test `stviz apply`, `export`, `shot`
    and `movie` apply before they report a result.
    """
    out = []
    kept = None                      # the threshold the last clearance entry achieved
    for k, rec in enumerate(records):
        pr = rec["result"]
        if rec["op"] not in KEEPS_CLEARANCE:
            # a later re-timing (its splines) must not undo what an earlier pass achieved
            if kept is not None and pr.motion is not None:
                fc = check_frames(pr.motion, kept)
                if fc["pair_frames"]:
                    out.append({"index": k, "op": rec["op"], "reason": "retimed", "threshold": kept,
                                "pairs": fc["pairs"], "closest": fc["closest"], "penetrations": 0,
                                "deepest": None, "frames": fc["frames"]})
            continue
        kept = pr.threshold
        col, fc = pr.collisions, pr.frame_check or {}
        g = rec["graph"]
        cp, cx = col.remaining_pairs, col.remaining_penetrations
        if col.converged and not fc.get("pair_frames") and not fc.get("inside_frames"):
            continue
        closest = min([c.distance for c in cp] +
                      ([fc["closest"]] if fc.get("pair_frames") else []), default=None)
        deep = [c.distance for c in cx] + ([fc["deepest"]] if fc.get("inside_frames") else [])
        frames = list(fc.get("frames") or
                      sorted({int(round(c.frame)) + g.motion.frame0 for c in col.remaining}))
        out.append({"index": k, "op": rec["op"], "reason": col.reason, "threshold": pr.threshold,
                    "pairs": max(len({frozenset(map(str, c.agents)) for c in cp}), fc.get("pairs", 0)),
                    "closest": closest, "penetrations": max(len(cx), fc.get("inside_frames", 0)),
                    "deepest": max(deep, default=None), "frames": frames})
    return out


def describe_unresolved(p: dict) -> str:
    """One line for an `unresolved` entry: what remains, where, and why the passes stopped."""
    parts = []
    if p["pairs"]:
        parts.append(f"{p['pairs']} pair{'s' if p['pairs'] != 1 else ''} of individuals closer than "
                     f"{p['threshold']:g} m (closest {p['closest']:.3g} m)")
    if p["penetrations"]:
        parts.append(f"{p['penetrations']} point{'s' if p['penetrations'] != 1 else ''} inside an "
                     f"obstacle (deepest {p['deepest']:.3g} m)")
    f = p["frames"]
    where = (f" on {len(f)} frame{'s' if len(f) != 1 else ''} ({_ranges(f)})" if f else "")
    why = _REASON_TEXT.get(p["reason"], p["reason"])
    if p["reason"] == "retimed":
        return f"post[{p['index']}] ({p['op']}) left {' and '.join(parts)}{where}: {why}"
    return (f"post[{p['index']}] ({p['op']}) left {' and '.join(parts) or 'contacts'}{where}; "
            f"the passes stopped: {why}")


_REASON_TEXT = {
    "resolved": "resolved between the planes, but the written frames come closer",
    "retimed": "the time warp's splines brought them closer than an earlier collisions entry left them",
    "stuck": "stuck (the contacts left involve only held vertices: pins, drags, a trajectory's "
             "first or last vertex)",
    "stalled": "stalled (the violation stopped shrinking: the threshold is larger than the "
               "space allows?)",
    "max_iterations": "max_iterations reached",
    "max_seconds": "max_seconds reached",
    "cancelled": "cancelled",
}


def _ranges(frames, most=4) -> str:
    """'3-7, 12, 20-31' (at most `most` runs, then '...')."""
    runs, start, prev = [], None, None
    for f in frames:
        if start is None:
            start = prev = f
        elif f == prev + 1:
            prev = f
        else:
            runs.append((start, prev))
            start = prev = f
    if start is not None:
        runs.append((start, prev))
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs[:most])
    return "frames " + text + (", ..." if len(runs) > most else "")


def check_finite(motion: Motion, what: str) -> Motion:
    """StvizError naming `what`, the individual and the frame when the motion
    has a position that is not finite (an overflow) or beyond
    validate.MAX_COORD: no command writes such a result."""
    from ..validate import MAX_COORD
    P = motion.xy                                   # the runs' samples: no frames x individuals table
    x, y = P[:, 0], P[:, 1]
    with np.errstate(invalid="ignore"):
        bad = np.isinf(x) | np.isinf(y) | (np.isnan(x) != np.isnan(y)) | (np.abs(x) > MAX_COORD) \
            | (np.abs(y) > MAX_COORD)
    if bad.any():
        n, f = motion.run_index()
        k = np.nonzero(bad)[0]
        k0 = int(k[np.lexsort((n[k], f[k]))[0]])     # the first by frame, then N order
        j, f = int(n[k0]), int(f[k0])
        raise StvizError(f"{what} gives individual {motion.ids[j]} at frame {motion.frame0 + f} "
                         f"the position ({P[k0, 0]:.4g}, {P[k0, 1]:.4g}), not finite or beyond "
                         f"+-{MAX_COORD:g} m ({int(bad.sum())} such positions); nothing written")
    return motion


#: keys a scene's [[post]] entry may give for the postprocess, with their types
SPEC_KEYS = {
    "threshold": float, "clearance": float, "obstacles": list, "timewarp": bool,
    "smoothness": float, "max_factor": float, "resample": bool, "fps": float,
    "spline_rounds": int, "hold": str, "max_iterations": int, "max_seconds": float,
    "patience": int, "max_move": float, "max_rows": int, "margin": float,
}


#: upper bounds of the time warp's options: beyond them its system overflows
_BOUNDS = {"smoothness": 1e6, "max_factor": 1e6}

#: options that are distances (metres), at most validate.MAX_DISTANCE
_DISTANCES = ("threshold", "clearance", "max_move", "margin")


def options_from_spec(spec: dict, where: str = "postprocess") -> dict:
    """Keyword arguments of `postprocess` from a plain dict (a scene's [[post]] entry).

    Unknown keys and values of the wrong type raise StvizError naming the key;
    obstacles may be dicts (obstacles.obstacle_from_dict).  The ranges are
    checked by postprocess itself.

    >>> opts = options_from_spec({"threshold": 0.6, "timewarp": False,
    ...                           "obstacles": [{"type": "circle", "center": [0, 0], "radius": 1}]})
    >>> opts["threshold"], opts["obstacles"][0].radius
    (0.6, 1.0)
    """
    if not isinstance(spec, dict):
        raise StvizError(f"{where}: options must be a mapping, got {type(spec).__name__}")
    out = {}
    for key, val in spec.items():
        if key not in SPEC_KEYS:
            raise StvizError(f"{where}: unknown option {key!r} (known: {', '.join(sorted(SPEC_KEYS))})")
        kind = SPEC_KEYS[key]
        if val is None and key in ("fps", "max_move"):
            out[key] = None
            continue
        if kind is float and isinstance(val, (int, float)) and not isinstance(val, bool):
            if key == "fps":
                out[key] = check_fps(val, f"{where}: option 'fps'")
            else:
                hi = MAX_DISTANCE if key in _DISTANCES else _BOUNDS.get(key)
                out[key] = check_number(val, f"{where}: option {key!r}", hi=hi)
        elif kind is int and isinstance(val, int) and not isinstance(val, bool):
            out[key] = check_int(val, f"{where}: option {key!r}", lo=-MAX_FRAME, hi=MAX_FRAME)
        elif kind in (bool, str, list) and isinstance(val, kind):
            out[key] = val
        else:
            raise StvizError(f"{where}: option {key!r} must be {kind.__name__}, got {val!r}")
    if "obstacles" in out:
        out["obstacles"] = as_obstacles(out["obstacles"])
    return out
