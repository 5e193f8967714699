"""Crowd measures of a motion through PedPy, for the review: density and mean
speed over time in a measurement area, the speed-density scatter (fundamental
diagram), and whether an edit kept the crowd's speed-density relation.

Plain numbers and arrays; no plotting (stviz draws them).  Needs PedPy (a
default dependency; :func:`available` says whether it can be imported, and
without it the functions raise StvizError naming what to install).

    from solver.scene.replay import run_scene
    from solver.scene.document import load_scene
    from solver.scene.crowd_measures import scene_measures, summary
    r = scene_measures(run_scene(load_scene("scenes/bumping.toml")))
    r["comparison"]["kept"], r["comparison"]["max_rel_shift"]   # the check
    r["original"]["time"], r["original"]["local_density"]      # series to plot
    summary(r)                                                  # numbers for metrics.json

PedPy methods used (pedpy.methods): compute_individual_speed (central
difference over +-n frames, n = round(speed_window * fps / 2), one-sided at the
ends of a trajectory), compute_mean_speed_per_frame and compute_classic_density
in the measurement area M, compute_individual_voronoi_polygons (cells clipped
to the walkable area W and to a cutoff circle) and compute_voronoi_density.
Densities are per walkable square metre: PedPy divides by A(M), and this
module multiplies by A(M) / A(M & W), which is 1 when no obstacle cuts M.
"""
from __future__ import annotations

import hashlib
import threading
import time
from collections import OrderedDict

import numpy as np

from ..io.pedpy_data import import_pedpy, integer_ids, trajectory_data
from ..io.walkable import walkable_polygon

#: metres the measurement area reaches beyond the outermost positions
AREA_MARGIN = 0.5
#: Voronoi cells are cut to a circle of this radius (m): density >= 1/(pi r^2)
CUTOFF = 2.0
#: seconds between evaluated frames (Voronoi cells are the cost: ~2.5 ms a frame for 50 people)
SAMPLE_DT = 0.5
#: seconds over which an individual speed is taken (PedPy's 2 n / fps)
SPEED_WINDOW = 0.5


def available() -> bool:
    """PedPy can be imported (the review shows the measures only then)."""
    try:
        import pedpy  # noqa: F401
    except ImportError:
        return False
    return True


def measurement_area(motions, margin=AREA_MARGIN):
    """The default measurement area: convex hull of every present position of
    ``motions`` grown by ``margin`` (shapely Polygon, convex as PedPy requires)."""
    import shapely
    from scipy.spatial import ConvexHull, QhullError
    xy = np.ascontiguousarray(np.concatenate([m.xy[~np.isnan(m.xy[:, 0])] for m in motions]),
                              dtype=np.float64)
    # the distinct rows, in np.unique(axis=0)'s order: (x, y) read as one complex
    # number sorts by x, then y, as the rows do, and costs a fraction of the rows' sort
    pts = np.unique(xy.view(np.complex128).ravel()).view(np.float64).reshape(-1, 2)
    try:
        ring = pts[ConvexHull(pts).vertices]
        hull = shapely.Polygon(ring)
    except (QhullError, ValueError):                  # fewer than 3 points, or all on a line
        hull = shapely.MultiPoint(pts).convex_hull
    return hull.buffer(margin, quad_segs=4).convex_hull


#: :func:`crowd_measures` results this process keeps, by content (see :func:`measures_key`):
#: the scenes of a review that share a source and leave it unchanged measure it once
#: (Fig. 3 and its variant without scale compensation, for one)
CACHE_SIZE = 8
_CACHE: OrderedDict = OrderedDict()
_LOCK = threading.Lock()          # the two motions of a scene are measured in two threads

#: measure a scene's two motions at once, the edit in a second thread (GEOS, which
#: does most of PedPy's work, runs without Python's lock, so the two overlap on two
#: cores); the numbers are the same either way.  stviz's --jobs workers turn it off.
THREADS = True


def measures_key(motion, area, walkable, sample_dt, cutoff, speed_window) -> str:
    """What :func:`crowd_measures` reads, as one SHA-256: the motion's runs (starts,
    offsets, positions), frames, rate, first frame number and ids, the two areas
    (their WKB: every coordinate exactly) and the parameters.  Equal keys, equal
    measures; anything else (a moved position, another area) is another key."""
    import shapely
    h = hashlib.sha256()
    h.update(repr((int(motion.n_frames), float(motion.fps), int(motion.frame0),
                   integer_ids(motion)[0], float(sample_dt), float(cutoff), float(speed_window),
                   motion.xy.shape, len(motion.starts))).encode())
    for a in (motion.starts, motion.offsets, motion.xy):
        h.update(np.ascontiguousarray(a).tobytes())
    for g in (area, walkable):
        w = shapely.to_wkb(g)
        h.update(len(w).to_bytes(8, "little") + w)
    return h.hexdigest()


def _copy(m: dict) -> dict:
    return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in m.items()}


def clear_cache() -> None:
    """Forget the measures this process kept."""
    _CACHE.clear()


def crowd_measures(motion, *, area, walkable, sample_dt=SAMPLE_DT, cutoff=CUTOFF,
                   speed_window=SPEED_WINDOW, cache=True) -> dict:
    """:func:`measure_motion`, kept for the process by content (:func:`measures_key`;
    the last CACHE_SIZE): the same motion in the same areas is measured once.
    Each call gets its own copy of the arrays.  cache=False measures afresh."""
    if not cache:
        return measure_motion(motion, area=area, walkable=walkable, sample_dt=sample_dt, cutoff=cutoff,
                              speed_window=speed_window)
    key = measures_key(motion, area, walkable, sample_dt, cutoff, speed_window)
    with _LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
    if hit is None:
        hit = measure_motion(motion, area=area, walkable=walkable, sample_dt=sample_dt,
                             cutoff=cutoff, speed_window=speed_window)
        with _LOCK:
            _CACHE[key] = hit
            while len(_CACHE) > CACHE_SIZE:
                _CACHE.popitem(last=False)
    return _copy(hit)


def measure_motion(motion, *, area, walkable, sample_dt=SAMPLE_DT, cutoff=CUTOFF,
                   speed_window=SPEED_WINDOW) -> dict:
    """PedPy's measures of ``motion`` in measurement area ``area`` (convex shapely
    Polygon) with walkable area ``walkable`` (shapely Polygon, may have holes).

    Returns a dict of arrays over the K evaluated frames (every
    round(sample_dt * fps)-th frame from the first):
      frames (K,) frame numbers (frame0 + row), time (K,) s from the clip start,
      count (K,) people inside M, classic_density (K,), voronoi_density (K,) 1/m^2,
      speed (K,) mean individual speed of the people inside M (NaN when empty), m/s,
      local_density (K,) mean individual Voronoi density of the people inside M
        (the density people feel; the M-wide densities fall with M's size);
    and over the M evaluated (individual, frame) samples inside M:
      individual_density (M,) 1/A(Voronoi cell) in 1/m^2, individual_speed (M,) m/s;
    plus area_m2, walkable_m2 (of M & W), every (frames), frame_step (speed) and
    outside_walkable (samples inside an obstacle: no Voronoi cell, left out of
    the Voronoi density and the scatter).
    """
    pedpy = import_pedpy(motion.source or "motion", "crowd measures")
    import shapely
    every = max(1, int(round(sample_dt * motion.fps)))
    frame_step = max(1, int(round(speed_window * motion.fps / 2)))
    ids, _ = integer_ids(motion)
    traj = trajectory_data(motion, ids=ids)
    speed = pedpy.compute_individual_speed(
        traj_data=traj, frame_step=frame_step,
        speed_calculation=pedpy.SpeedCalculation.BORDER_SINGLE_SIDED)
    frames = motion.frame0 + np.arange(0, motion.n_frames, every)
    keep = traj.data.frame.isin(frames)
    sub = pedpy.TrajectoryData(traj.data.loc[keep, ["id", "frame", "x", "y"]], traj.frame_rate)
    speed = speed[speed.frame.isin(frames)]
    ma = pedpy.MeasurementArea(area)
    wa = pedpy.WalkableArea(walkable)
    walk_m2 = float(shapely.intersection(ma.polygon, wa.polygon).area)
    per_walk = ma.area / walk_m2

    def on(df, col):                                  # values at `frames` (0 where PedPy has none)
        return df.set_index("frame")[col].reindex(frames, fill_value=0.0).to_numpy(dtype=float, copy=True)

    classic = on(pedpy.compute_classic_density(traj_data=sub, measurement_area=ma), "density")
    walking = shapely.within(sub.data.point, wa.polygon)    # PedPy cannot place a cell inside an obstacle
    in_walk = sub if walking.all() else pedpy.TrajectoryData(
        sub.data.loc[walking, ["id", "frame", "x", "y"]], traj.frame_rate)
    cells = pedpy.compute_individual_voronoi_polygons(
        traj_data=in_walk, walkable_area=wa, cut_off=pedpy.Cutoff(radius=cutoff, quad_segments=3))
    vor, cells_in = pedpy.compute_voronoi_density(individual_voronoi_data=cells, measurement_area=ma)
    mean_speed = on(pedpy.compute_mean_speed_per_frame(
        traj_data=sub, individual_speed=speed, measurement_area=ma), "speed")
    inside = sub.data[shapely.within(sub.data.point, ma.polygon)]
    count = inside.groupby("frame").size().reindex(frames, fill_value=0).to_numpy()
    mean_speed[count == 0] = np.nan
    ind = inside[["id", "frame"]].merge(cells[["id", "frame", "density"]], on=["id", "frame"]) \
                                 .merge(speed[["id", "frame", "speed"]], on=["id", "frame"])
    local = ind.groupby("frame")["density"].mean().reindex(frames).to_numpy(dtype=float, copy=True)
    return {
        "frames": frames, "time": (frames - motion.frame0) / motion.fps, "count": count,
        "classic_density": classic * per_walk, "voronoi_density": on(vor, "density") * per_walk,
        "speed": mean_speed, "local_density": local,
        "individual_density": ind["density"].to_numpy(dtype=float),
        "individual_speed": ind["speed"].to_numpy(dtype=float),
        "area_m2": float(ma.area), "walkable_m2": walk_m2, "every": every, "frame_step": frame_step,
        "outside_walkable": int((~walking).sum()),
    }


def compare_fundamental_diagrams(before: dict, after: dict, *, n_bins=8, min_samples=20,
                                 tolerance=0.1) -> dict:
    """Did the edit keep the speed-density relation?

    The individual (density, speed) samples of both motions are binned by
    density, at most ``n_bins`` bins with edges at quantiles of the pooled
    densities (fewer bins when there are fewer than 4 * min_samples samples a
    bin); in every bin where both motions have at least ``min_samples``
    samples, shift = mean speed after - mean speed before (m/s) and
    rel_shift = shift / mean speed before.  ``kept``: at least one bin
    compared and every compared |rel_shift| <= ``tolerance`` (0.1: the edited
    crowd walks within 10 % of the original's speed at the same density).
    """
    d0, v0 = before["individual_density"], before["individual_speed"]
    d1, v1 = after["individual_density"], after["individual_speed"]
    pooled = np.concatenate([d0, d1])
    bins = int(np.clip(len(pooled) // (4 * min_samples), 1, n_bins))
    edges = np.unique(np.quantile(pooled, np.linspace(0, 1, bins + 1))) if len(pooled) else np.zeros(1)
    nb = max(len(edges) - 1, 1)

    def per_bin(d, v):
        k = np.clip(np.searchsorted(edges, d, side="right") - 1, 0, nb - 1)
        n = np.bincount(k, minlength=nb)
        s = np.bincount(k, weights=v, minlength=nb)
        with np.errstate(invalid="ignore", divide="ignore"):
            return n, s / n

    n0, m0 = per_bin(d0, v0)
    n1, m1 = per_bin(d1, v1)
    ok = (n0 >= min_samples) & (n1 >= min_samples) & (m0 > 0)
    shift = np.where(ok, m1 - m0, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(ok, shift / m0, np.nan)
    compared = int(ok.sum())
    w = np.where(ok, np.minimum(n0, n1), 0)
    pick = lambda a, f: float(f(a[ok])) if compared else float("nan")
    return {"edges": edges, "count_before": n0, "count_after": n1, "speed_before": m0,
            "speed_after": m1, "shift": shift, "rel_shift": rel, "compared": compared,
            "max_abs_shift": pick(np.abs(shift), np.max),
            "max_rel_shift": pick(np.abs(rel), np.max),
            "mean_shift": float(np.sum(np.nan_to_num(shift) * w) / w.sum()) if compared else float("nan"),
            "tolerance": tolerance,
            "kept": bool(compared and np.all(np.abs(rel[ok]) <= tolerance))}


def review_measures(original, edited, *, obstacles=(), area=None, walkable=None,
                    tolerance=0.1, **kw) -> dict:
    """Measures of the original and the edited motion in the same areas, and
    their comparison; what the review shows.

    area     : convex polygon [(x, y), ...] or shapely Polygon; default
               :func:`measurement_area` of both motions.
    walkable : polygon (may have holes); default the scene's walkable area among
               the obstacles (solver.post.walls.WalkableArea; of several pieces the
               one holding most of the measurement area, PedPy takes one polygon),
               else the bounding box of both motions and the obstacles grown by
               1 m; minus the other obstacles.
    kw: crowd_measures options (sample_dt, cutoff, speed_window, cache).
    Returns {"original", "edited"} (see :func:`crowd_measures`), "comparison"
    (see :func:`compare_fundamental_diagrams`), "area" ((k, 2) outline),
    "walkable_wkt", "seconds".
    """
    t = time.perf_counter()
    import_pedpy(original.source or "motion", "crowd measures")
    motions = [original, edited]
    area = measurement_area(motions) if area is None else _polygon(area)
    walkable = walkable_polygon(motions, obstacles) if walkable is None else _polygon(walkable)
    if walkable.geom_type == "MultiPolygon":
        # PedPy's WalkableArea is one polygon: the piece that holds most of the measurement area
        walkable = max(walkable.geoms, key=lambda piece: piece.intersection(area).area)
    if THREADS:
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(1, thread_name_prefix="crowd-measures") as pool:
            later = pool.submit(crowd_measures, edited, area=area, walkable=walkable, **kw)
            a = crowd_measures(original, area=area, walkable=walkable, **kw)
            b = later.result()
    else:
        a = crowd_measures(original, area=area, walkable=walkable, **kw)
        b = crowd_measures(edited, area=area, walkable=walkable, **kw)
    return {"original": a, "edited": b,
            "comparison": compare_fundamental_diagrams(a, b, tolerance=tolerance),
            "area": np.asarray(area.exterior.coords), "walkable_wkt": walkable.wkt,
            "seconds": time.perf_counter() - t}


def _polygon(p):
    import shapely
    return p if isinstance(p, shapely.Polygon) else shapely.Polygon(p)


def scene_measures(result, **kw) -> dict:
    """:func:`review_measures` of a scene run (solver.scene.replay.SceneResult): the
    sources before any edit against the result, in the scene's
    ``[scene] measurement_area`` when it gives one, around its obstacles."""
    return review_measures(result.original, result.motion, obstacles=result.scene.obstacles,
                           area=result.scene.measurement_area, **kw)


def summary(measures: dict) -> dict:
    """The numbers of :func:`review_measures` for metrics.json (plain floats and ints)."""
    out = {}
    for key in ("original", "edited"):
        m = measures[key]
        out[key] = {"mean_classic_density": _mean(m["classic_density"]),
                    "mean_voronoi_density": _mean(m["voronoi_density"]),
                    "mean_local_density": _mean(m["local_density"]),
                    "mean_speed": _mean(m["speed"]), "samples": int(len(m["individual_speed"])),
                    "outside_walkable": m["outside_walkable"]}
    c = measures["comparison"]
    out["area_m2"] = measures["original"]["area_m2"]
    out["walkable_m2"] = measures["original"]["walkable_m2"]
    out["speed_density"] = {"kept": c["kept"], "tolerance": c["tolerance"], "bins": c["compared"],
                            "max_abs_shift": c["max_abs_shift"], "max_rel_shift": c["max_rel_shift"],
                            "mean_shift": c["mean_shift"]}
    out["seconds"] = measures["seconds"]
    return out


def _mean(a) -> float | None:
    a = np.asarray(a, float)
    return float(np.nanmean(a)) if np.isfinite(a).any() else None
