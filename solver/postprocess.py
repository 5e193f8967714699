"""Paper §6: the postprocess pipeline -- collisions, time warping, resampling.

    edited vertex positions (the Editor's result)
      -> §6.1 collision and obstacle avoidance   (collisions.avoid_collisions)
      -> §6.2 time warping, Eq. 12               (timewarp.time_warp)
      -> splines through v' at t', at the fps    (resample.resample)
      -> Motion, ready for io.write_csv

>>> ed = Editor(g); ed.pin(0, 0); ed.drag(0, g.T - 1, (30, 4)); ed.solve()
>>> res = postprocess(g, ed.positions, obstacles=[Circle((10, 0), 2)], threshold=0.5,
...                   held=list(ed.fixed))
>>> res.ok, res.report()
>>> write_csv(res.motion, "out.csv")

The splines leave the piecewise-linear trajectories between vertices, so the
resampled frames are checked again (``res.frame_check``): how many output
frames have a pair closer than the threshold or a point inside an obstacle.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from .collisions import CollisionResult, as_vertex_positions, avoid_collisions
from .errors import StvizError
from .graph import MotionGraph
from .motion import Motion
from .obstacles import as_obstacles
from .resample import resample as _resample
from .timewarp import TimeWarp, speed_deviation, time_warp


@dataclass
class PostprocessResult:
    """positions  : (V,) complex after collision avoidance.
    times      : (T,) sample times t' (the original times if time warping is off).
    motion     : resampled Motion (None if resampling is off).
    collisions : CollisionResult; timewarp : TimeWarp or None.
    speed_deviation : {'before', 'after'}: (N,) RMS speed error per individual (m/s)
                 of the collision-free positions at the original and at the new times.
    frame_check : pairs closer than the threshold and points inside obstacles
                 counted over the resampled frames.
    timings    : seconds per stage and in total.
    """
    positions: np.ndarray
    times: np.ndarray
    motion: Motion | None
    collisions: CollisionResult
    timewarp: TimeWarp | None
    speed_deviation: dict
    frame_check: dict
    timings: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """No collision or penetration remains on the piecewise-linear trajectories."""
        return self.collisions.converged

    def positions_array(self, graph: MotionGraph) -> np.ndarray:
        return graph.to_array(self.positions)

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
                         f"inside an obstacle")
        lines.append("timings: " + ", ".join(f"{k} {v:.3f} s" for k, v in self.timings.items()))
        return "\n".join(lines)


def check_frames(motion: Motion, threshold: float, obstacles=()) -> dict:
    """Count frames of a Motion where two individuals are closer than `threshold`
    or one is inside an obstacle; also the smallest distance met."""
    obstacles = as_obstacles(obstacles)
    P = motion.positions
    pair_frames = inside_frames = 0
    closest = np.inf
    for f in range(motion.n_frames):
        here = ~np.isnan(P[f, :, 0])
        p = P[f, here]
        if len(p) >= 2:
            tree = cKDTree(p)
            d, _ = tree.query(p, k=2)
            closest = min(closest, float(d[:, 1].min()))
            if threshold > 0 and d[:, 1].min() < threshold * (1 - 1e-9):
                pair_frames += 1
        if obstacles and len(p):
            z = p[:, 0] + 1j * p[:, 1]
            if any(ob.contains(z).any() for ob in obstacles):
                inside_frames += 1
    return {"pair_frames": pair_frames, "inside_frames": inside_frames, "closest": closest}


def postprocess(graph: MotionGraph, positions=None, obstacles=(), threshold: float = 0.5,
                held=None, timewarp: bool = True, smoothness: float = 0.1,
                max_factor: float = 4.0, resample: bool = True, fps: float | None = None,
                progress=None, **collision_options) -> PostprocessResult:
    """Run §6 on edited positions.

    graph     : the MotionGraph the positions belong to.
    positions : (V,) complex (``editor.positions``) or (T, N, 2) (``editor.solve()``).
    obstacles : Obstacle objects or dicts; threshold : metres between individuals.
    held      : vertices to keep fixed, e.g. ``list(editor.fixed)`` (the pins).
    timewarp, smoothness, max_factor : §6.2 (see timewarp.time_warp).
    resample, fps : §6.2's splines at `fps` (default the clip's).
    progress  : callable(stage, iteration, info) -> False to cancel; stages
                'collisions' (each pass), 'timewarp', 'resample' (once each).
    collision_options : passed to collisions.avoid_collisions (max_iterations,
                max_seconds, patience, hold, max_move, margin).
    """
    t0 = _time.perf_counter()
    g = graph
    if not isinstance(g, MotionGraph):
        raise StvizError(f"postprocess needs a MotionGraph, got {type(g).__name__}")
    obstacles = as_obstacles(obstacles)
    z = as_vertex_positions(g, positions)
    col = avoid_collisions(g, z, threshold=threshold, obstacles=obstacles, held=held,
                           progress=progress, **collision_options)
    t1 = _time.perf_counter()
    tw = None
    times = g.times.astype(float)
    if timewarp and col.reason != "cancelled":
        tw = time_warp(g, col.positions, smoothness=smoothness, max_factor=max_factor)
        times = tw.times
        if progress is not None:
            progress("timewarp", 0, {"duration": float(times[-1] - times[0]),
                                     "energy_before": tw.energy_before, "energy_after": tw.energy_after})
    t2 = _time.perf_counter()
    dev = {"before": speed_deviation(g, col.positions),
           "after": speed_deviation(g, col.positions, times)}
    motion, fc = None, {}
    if resample and col.reason != "cancelled":
        motion = _resample(g, col.positions, times, fps=fps)
        fc = check_frames(motion, threshold, obstacles)
        if progress is not None:
            progress("resample", 0, {"frames": motion.n_frames, **fc})
    t3 = _time.perf_counter()
    timings = {"collisions_s": t1 - t0, "timewarp_s": t2 - t1, "resample_s": t3 - t2,
               "total_s": t3 - t0}
    return PostprocessResult(col.positions, times, motion, col, tw, dev, fc, timings)
