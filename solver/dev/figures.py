"""The paper's §6 figure cases, rebuilt from synthetic motions, and their benchmark.

* Fig. 8: two groups of 15 walk head-on into each other (30 individuals, 450
  frames at 30 fps, graph sampled every 30 frames -> 15 planes, 450 vertices,
  as in Table 1's "two-groups bumping").  Collisions are resolved with the
  first and last frames held.
* Fig. 9: a circular group of 25 walks through an opening between two round
  obstacles that is narrower than the group (gap 1.2 m, group 4 m wide), so
  it must elongate to pass.

Each builder returns a `FigureCase`; `postprocess_benchmarks()` runs both and
returns one row per case for ``stviz bench``.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from ..graph import MotionGraph
from ..motion import Motion
from ..post.collisions import avoid_collisions
from ..post.obstacles import Circle
from ..post.postprocess import postprocess
from .synth import marching_group


@dataclass
class FigureCase:
    name: str
    graph: MotionGraph
    positions: np.ndarray      # (V,) complex input to the postprocess
    obstacles: list
    threshold: float           # metres


def fig8_two_groups(n_per_group: int = 15, n_frames: int = 450, fps: float = 30.0,
                    speed: float = 1.3, spacing: float = 1.0, lateral_offset: float = 0.25,
                    threshold: float = 0.8) -> FigureCase:
    """Fig. 8: group A walks +x, group B (a mirror copy, shifted sideways by
    `lateral_offset` m) walks -x along the same strip; they meet half-way."""
    a = marching_group(n_per_group, n_frames, fps=fps, speed=speed, spacing=spacing)
    length = speed * (n_frames - 1) / fps
    pa = a.positions
    pb = pa.copy()
    pb[..., 0] = length - pa[..., 0]
    pb[..., 1] = pa[..., 1] + lateral_offset
    m = Motion(np.concatenate([pa, pb], axis=1), list(range(2 * n_per_group)), fps)
    g = MotionGraph(m)
    return FigureCase("fig8 two groups bumping", g, g.pos.copy(), [], threshold)


def fig9_narrow_opening(n_frames: int = 600, fps: float = 30.0, speed: float = 1.3,
                        spacing: float = 1.0, gap: float = 1.2, radius: float = 4.0,
                        threshold: float = 0.6) -> FigureCase:
    """Fig. 9: a disc of 25 (a 7 x 7 grid cut to radius sqrt(8) spacings) walks
    +x through a `gap`-wide opening between two circles of `radius` half-way."""
    m = marching_group(49, n_frames, fps=fps, speed=speed, spacing=spacing, columns=7)
    off = m.positions[0] - m.positions[0].mean(axis=0)
    keep = [i for i in range(49) if (off[i] ** 2).sum() <= 8.0 * spacing ** 2 + 1e-9]
    m = m.select(keep)
    m = Motion(m.positions, list(range(len(keep))), fps)
    g = MotionGraph(m)
    xc = float(np.nanmean(m.positions[:, :, 0]))
    obstacles = [Circle((xc, gap / 2 + radius), radius, "north pillar"),
                 Circle((xc, -gap / 2 - radius), radius, "south pillar")]
    return FigureCase("fig9 narrow opening", g, g.pos.copy(), obstacles, threshold)


def walls_case(n_agents: int = 50, n_frames: int = 4000, fps: float = 25.0, speed: float = 1.3,
               outer_vertices: int = 200, holes: int = 10, threshold: float = 0.5) -> FigureCase:
    """A walkable area with walls and holes (issue 20's benchmark): a wavy
    `outer_vertices`-gon (radius 38 +- 3 m) with `holes` octagonal pillars
    (radius 1.5 m) on the 20 m circle; `n_agents` walk circles of radii
    8 .. 37.4 m (0.6 m apart) at `speed`, so those near 20 m meet the pillars
    and the outermost the wavy wall, and pushing them out meets their neighbours.
    Everyone starts and ends between pillars and inside the outer wall."""
    import shapely

    from ..post.walls import WalkableArea
    th = np.linspace(0, 2 * np.pi, outer_vertices, endpoint=False)
    rad = 38 + 3 * np.sin(7 * th)
    outer = np.stack([rad * np.cos(th), rad * np.sin(th)], axis=1)
    ang = 2 * np.pi * np.arange(holes) / holes
    pillars = [shapely.Point(20 * np.cos(a), 20 * np.sin(a)).buffer(1.5, quad_segs=2) for a in ang]
    area = WalkableArea(shapely.Polygon(outer, [np.asarray(p.exterior.coords) for p in pillars]),
                        name="pillared hall")
    R = 8.0 + 0.6 * np.arange(n_agents)
    t = np.arange(n_frames) / fps
    # start and end half-way between pillars (the arc is a whole number of pillar gaps)
    gaps = np.maximum(1, np.round(speed * t[-1] / R / (2 * np.pi / holes)))
    for _ in range(4):                  # an end too near the wavy wall: one pillar gap less
        end = R * np.exp(1j * (np.pi / holes + gaps * 2 * np.pi / holes))
        gaps = np.where(area.signed_distance(end) > threshold, gaps, np.maximum(1, gaps - 1))
    omega = gaps * (2 * np.pi / holes) / t[-1]
    phi = np.pi / holes + omega[None, :] * t[:, None]
    P = np.stack([R * np.cos(phi), R * np.sin(phi)], axis=2)
    m = Motion(P, list(range(n_agents)), fps)
    g = MotionGraph(m)
    return FigureCase(f"walls {outer_vertices}-gon, {holes} holes", g, g.pos.copy(), [area],
                      threshold)


def postprocess_benchmarks(repeat: int = 1, **options) -> list[dict]:
    """Run §6.1 on the Fig. 8 and Fig. 9 cases; one dict per case (best of `repeat`):
    name, individuals, frames, vertices, iterations (collision passes), seconds
    (collision avoidance), target_seconds, remaining collisions, remaining
    penetrations, reason, postprocess seconds (the whole §6 pipeline: collisions
    with spline rounds, time warping, resampling, frame check) and output frames
    clean.  Paper: 1997 iterations in ~4 s (Fig. 8) and 34733 in 163 s (Fig. 9);
    targets here 0.2 s and 8 s.  `options` go to avoid_collisions."""
    rows = []
    for case, target in ((fig8_two_groups(), 0.2), (fig9_narrow_opening(), 8.0), (walls_case(), 2.0)):
        best = None
        for _ in range(max(1, int(repeat))):
            t0 = _time.perf_counter()
            res = avoid_collisions(case.graph, case.positions, threshold=case.threshold,
                                   obstacles=case.obstacles, **options)
            dt = _time.perf_counter() - t0
            if best is None or dt < best[0]:
                best = (dt, res)
        dt, res = best
        g = case.graph
        t0 = _time.perf_counter()
        full = postprocess(g, case.positions, case.obstacles, case.threshold)
        t_full = _time.perf_counter() - t0
        rows.append({
            "name": case.name,
            "individuals": g.N,
            "frames": g.motion.n_frames,
            "vertices": g.V,
            "iterations": res.iterations,
            "seconds": round(dt, 4),
            "target_seconds": target,
            "remaining collisions": len(res.remaining_pairs),
            "remaining penetrations": len(res.remaining_penetrations),
            "reason": res.reason,
            "postprocess seconds": round(t_full, 4),
            "output frames clean": full.frames_ok,
        })
    return rows
