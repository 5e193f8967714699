"""Measurements of an edit on motions and graphs: distortion, scale, heading,
speed and clearance.  Arrays in, numbers out; the measures of a whole scene
run are solver.scene.measures'.  The measures of a Motion work on its runs
(memory follows the samples present, not frames x individuals)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .graph import MotionGraph
from .motion import Motion
from .post.obstacles import as_obstacles


def triangle_scale_error(g: MotionGraph, z: np.ndarray) -> float:
    """Mean |area'/area - 1| over the graph's plane triangles (Fig. 3)."""
    tri = g.triangles
    if not len(tri):
        return 0.0
    area = lambda p: 0.5 * np.abs(((p[:, 1] - p[:, 0]).conj() * (p[:, 2] - p[:, 0])).imag)
    a0, a1 = area(g.pos[tri]), area(np.asarray(z)[tri])
    ok = a0 > 1e-9 * max(a0.max(), 1e-300)
    return float(np.mean(np.abs(a1[ok] / a0[ok] - 1))) if ok.any() else 0.0


def heading_gap_deg(g: MotionGraph, z: np.ndarray) -> float:
    """At the last plane: |turn of the formation - turn of the heading| in degrees
    (Fig. 5: with the spatiotemporal term the formation turns with its motion)."""
    t = g.T - 1
    if t <= 0:
        return 0.0
    v1 = g.plane(t)
    v0 = g.pred[v1]
    both = v0 >= 0
    if both.sum() < 2:
        return 0.0
    a, b = v1[both], v0[both]
    z = np.asarray(z)
    heading = lambda p1, p0: np.angle(np.mean(p1) - np.mean(p0))
    turn = heading(z[a], z[b]) - heading(g.pos[a], g.pos[b])
    c0 = g.pos[a] - g.pos[a].mean()
    c1 = z[a] - z[a].mean()
    formation = np.angle(np.sum(np.conj(c0) * c1))
    gap = np.angle(np.exp(1j * (formation - turn)))
    return float(abs(np.degrees(gap)))


def mean_speeds(m: Motion) -> dict:
    """Per individual: path length / time present (m/s), keyed by id (run by
    run: memory follows the samples, not frames x individuals)."""
    out = {}
    for n, a in enumerate(m.ids):
        p = m.xy[m.offsets[n]:m.offsets[n + 1]]
        ok = ~np.isnan(p[:, 0])
        if ok.sum() < 2:
            continue
        q = p[ok]
        out[a] = float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum() / ((ok.sum() - 1) / m.fps))
    return out


def speed_ratio(original: Motion, edited: Motion, min_speed: float = 0.1) -> dict:
    """Edited / original mean speed per individual present in both (walkers
    slower than `min_speed` in the original are left out): max and mean."""
    s0, s1 = mean_speeds(original), mean_speeds(edited)
    r = [s1[a] / s0[a] for a in s0 if a in s1 and s0[a] >= min_speed]
    if not r:
        return {"max": 1.0, "mean": 1.0, "min": 1.0, "individuals": 0}
    return {"max": float(max(r)), "mean": float(np.mean(r)), "min": float(min(r)), "individuals": len(r)}


def speed_jump(m: Motion) -> float:
    """The largest frame-to-frame change in speed of any individual (m/s):
    max over n, f of | |p(f+1) - p(f)| - |p(f) - p(f-1)| | * fps.  Popping
    (a velocity step at a graph plane) shows here as a spike."""
    return speed_jump_at(m)[0]


def speed_changes(m: Motion) -> np.ndarray:
    """(F-2, N) | |p(f+1) - p(f)| - |p(f) - p(f-1)| | * fps: row f is the change of
    speed at frame f + 1 (m/s per frame), NaN where someone is absent (dense,
    F x N: for small motions; `sample_speed_changes` gives the same values
    run by run)."""
    a, f, n = sample_speed_changes(m)
    out = np.full((max(m.n_frames - 2, 0), m.n_agents), np.nan)
    out[f, n] = a
    return out


def sample_speed_changes(m: Motion):
    """`speed_changes` at the samples where it is defined: ((K,) values, (K,) rows
    f (the change at frame f + 1), (K,) individuals), in the runs' order; NaN
    where a gap touches the three frames.  Memory follows the samples."""
    xy = m.xy
    n_of, f_of = m.run_index()
    if len(xy) < 3:
        return np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64)
    v = np.linalg.norm(np.diff(xy, axis=0), axis=1) * m.fps     # (S-1,): sample k to k + 1
    a = np.abs(np.diff(v))                                      # (S-2,): around sample k + 1
    k = np.nonzero(n_of[:-2] == n_of[2:])[0]                    # three samples of one run
    return a[k], f_of[k], n_of[k]


def speed_jump_at(m: Motion) -> tuple:
    """(speed_jump(m), individual id, frame row f) of the largest change; (0, None,
    None) when there is none (the first by frame, then N order, on ties)."""
    if m.n_frames < 3:
        return 0.0, None, None
    a, f, n = sample_speed_changes(m)
    ok = ~np.isnan(a)
    if not ok.any():
        return 0.0, None, None
    a, f, n = a[ok], f[ok], n[ok]
    top = np.nonzero(a == a.max())[0]
    j = top[np.lexsort((n[top], f[top]))[0]]
    return float(a[j]), m.ids[n[j]], int(f[j] + 1)


def plane_step_ratio(m: Motion, plane_rows) -> float:
    """Popping, measured: the largest frame-to-frame change in speed at the graph's
    planes (the frames next to a plane row) divided by the largest one anywhere
    else in the same motion.  A velocity step at the planes (linear
    interpolation between them) makes it large; a C1 motion keeps it near or
    below 1, whatever the edit does to the speeds between the planes."""
    if m.n_frames < 4:
        return 1.0
    a, rows, _ = sample_speed_changes(m)
    at = np.zeros(m.n_frames - 2, bool)
    f = (np.asarray(plane_rows, int).reshape(-1, 1) + np.array([-2, -1, 0])).ravel()
    at[f[(f >= 0) & (f < len(at))]] = True             # the changes that use a plane's frame
    if not at.any() or at.all():
        return 1.0
    fin = ~np.isnan(a)
    on_v, off_v = a[fin & at[rows]], a[fin & ~at[rows]]
    on = float(on_v.max()) if len(on_v) else 0.0
    off = float(off_v.max()) if len(off_v) else 0.0
    return float(on / off) if off > 0 else (1.0 if on == 0 else float("inf"))


def frames_of_samples(m: Motion):
    """The samples present, grouped by frame: (frames (G,) rows that have
    anyone, bounds (G + 1,), individuals (K,), (K, 2) xy); frame frames[g]'s
    individuals (in N order) are individuals[bounds[g]:bounds[g + 1]]."""
    f, n, xy = m.samples_by_frame()
    frames, first = np.unique(f, return_index=True)
    return frames, np.r_[first, len(f)], n, xy


def close_pairs(original: Motion, edited: Motion, threshold: float, tolerance: float = 0.02) -> dict:
    """Pairs closer than `threshold` in the edited motion, each compared with the
    same two individuals in the original at the same frame (the motions have
    the same ids and frames).  A pair is *new* when the original had it at or
    beyond the threshold, or when the edit brought it more than `tolerance`
    metres closer; the others (couples walking together in real data) were
    already that close.

    Returns {'frames': frames with any pair below the threshold, 'new_frames':
    frames with a new one, 'closest': the smallest such distance (m, None if
    none), 'closest_new', 'pairs' / 'new_pairs': distinct (a, b) pairs,
    'most_closer': the most the edit brought an old pair closer (m)}."""
    frames = new_frames = 0
    closest = closest_new = np.inf
    most_closer = 0.0
    pairs, new_pairs = set(), set()
    rows, bounds, who, xy = frames_of_samples(edited)
    for g, f in enumerate(rows):
        idx = who[bounds[g]:bounds[g + 1]]
        if len(idx) < 2:
            continue
        p = xy[bounds[g]:bounds[g + 1]]
        ab = cKDTree(p).query_pairs(threshold * (1 - 1e-9), output_type="ndarray")
        if not len(ab):
            continue
        i, j = idx[ab[:, 0]], idx[ab[:, 1]]
        de = np.linalg.norm(p[ab[:, 0]] - p[ab[:, 1]], axis=1)
        do = np.linalg.norm(original.at(f, i) - original.at(f, j), axis=1)   # NaN where one was absent
        new = ~(do < threshold) | (de < do - tolerance)
        frames += 1
        closest = min(closest, float(de.min()))
        pairs |= {(edited.ids[a], edited.ids[b]) for a, b in zip(i, j)}
        if (~new).any():
            most_closer = max(most_closer, float(np.max(do[~new] - de[~new])))
        if new.any():
            new_frames += 1
            closest_new = min(closest_new, float(de[new].min()))
            new_pairs |= {(edited.ids[a], edited.ids[b]) for a, b in zip(i[new], j[new])}
    fin = lambda x: float(x) if np.isfinite(x) else None
    return {"frames": frames, "new_frames": new_frames, "closest": fin(closest),
            "closest_new": fin(closest_new), "pairs": len(pairs), "new_pairs": len(new_pairs),
            "most_closer": most_closer, "tolerance": tolerance}


def per_frame(m: Motion, obstacles=()) -> dict:
    """Per frame: mean speed (m/s), closest pair distance and smallest distance
    to an obstacle (negative inside), NaN where undefined."""
    obstacles = as_obstacles(obstacles)
    F = m.n_frames
    speed = np.full(F, np.nan)
    if F > 1:
        xy = m.xy
        n_of, f_of = m.run_index()
        v = np.linalg.norm(np.diff(xy, axis=0), axis=1) * m.fps          # sample k to k + 1
        k = np.nonzero((n_of[:-1] == n_of[1:]) & ~np.isnan(v))[0]
        rows = f_of[k] + 1
        total = np.bincount(rows, weights=v[k], minlength=F)
        count = np.bincount(rows, minlength=F)
        with np.errstate(all="ignore"):
            speed = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        speed[0] = np.nan
    pair = np.full(F, np.nan)
    obst = np.full(F, np.nan)
    from .post.postprocess import frame_depths
    depths = frame_depths(m, obstacles)
    rows, bounds, _, xy = frames_of_samples(m)
    pair[rows] = closest_in_groups(bounds, xy)
    if obstacles:
        obst[rows] = -depths[rows]
    return {"speed": speed, "clearance": pair, "obstacle_clearance": obst}


def closest_in_groups(bounds, xy) -> np.ndarray:
    """(G,) the distance between the two closest points of each group of (K, 2)
    points xy[bounds[g]:bounds[g + 1]] (NaN for a group of fewer than two).

    One k-d tree for all groups: group g is lifted to the height g * step, with
    step larger than any distance within a group, so each point's nearest other
    point is in its own group; a point's height difference to its own group is
    exactly 0, so every distance is the plane one to the last bit."""
    bounds = np.asarray(bounds)
    size = np.diff(bounds)
    out = np.full(len(size), np.nan)
    if not len(xy):
        return out
    xy = np.asarray(xy, dtype=np.float64)
    step = 2.0 * float(np.ptp(xy, axis=0).max()) + 1.0
    lifted = np.column_stack([xy, np.repeat(np.arange(len(size)) * step, size)])
    d, _ = cKDTree(lifted).query(lifted, k=2)
    nonempty = size > 0
    least = np.full(len(size), np.nan)
    least[nonempty] = np.minimum.reduceat(d[:, 1], bounds[:-1][nonempty])
    many = size >= 2
    out[many] = least[many]
    return out


def same_frames(a: Motion, b: Motion) -> bool:
    """The two motions have the same individuals on the same frames."""
    return (a.n_frames, a.n_agents) == (b.n_frames, b.n_agents) and list(a.ids) == list(b.ids) \
        and a.frame0 == b.frame0
