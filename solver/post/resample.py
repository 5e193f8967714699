"""Paper §6.2 (end): smooth trajectories from the time-warped graph.

Each individual's trajectory is the non-uniform cubic interpolating spline
through its vertices v'_{i,j} at the new times t'_i (scipy's CubicSpline,
'not-a-knot' ends by default; two vertices give a straight segment, one a
single point), resampled at the clip's frame rate into a Motion with the
input's ids, fps and frame0, so `io.write_csv` exports it in the input layout.

Frames outside an individual's sampled planes (the graph samples every
`sample_every` frames, so up to that many frames at each end of a trajectory
have no vertex) are not dropped: they keep the original motion there, moved
by the displacement of the nearest end vertex and re-timed by the same
common time map (below).  Those end pieces are not collision-checked.

Time map: original time t maps to t' by the piecewise-linear function through
(times_i, t'_i), continued beyond the last plane with the last interval's
rate.  Output frame k is at t' = k / fps (frame0 added to its number).

The clip's endpoints survive: the new plane times are first put on the output
frame grid (`frame_grid`: each t'_i rounded to the nearest frame, a shift of
at most half a frame), so every vertex -- the first and the last plane, a
drag or pin, where an individual enters or leaves -- is a written frame, at
its position to rounding error; the frames an end piece adds (before an
individual's first or after its last plane) end exactly at that individual's
first and last source frame.  Without this a warped end at 4.99999 s dropped
the clip's last frame and the dragged end was never written.  The output is
bounded before it is allocated (MAX_FRAMES, MAX_POSITIONS).

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> graph = MotionGraph(two_rows())
>>> m = resample(graph, graph.pos, graph.times * 1.5)   # 50 % slower, at graph.motion.fps
>>> m.n_frames, m.fps
(136, 30.0)
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import StvizError
from ..graph import MotionGraph
from ..motion import Motion


#: Most frames a resampling may write (a 9-hour clip at 30 fps).
MAX_FRAMES = 1_000_000
#: Most positions (each individual's frames, summed) a resampling may write (800 MB of them).
MAX_POSITIONS = 50_000_000


def frame_grid(times, fps: float) -> np.ndarray:
    """Plane times t'_i moved onto the output frames k / fps (each to the
    nearest, at most half a frame away), so that each plane is a written
    frame.  Where planes come closer than one output frame (resampling far
    below the planes' rate) they cannot all be frames: then only the clip's
    length is rounded to whole frames (every t'_i scaled about t'_0 alike), so
    the first and the last plane still are."""
    t = np.asarray(times, float)
    k = np.round(t * fps)
    if len(t) < 2 or (np.diff(k) >= 1).all():
        return k / fps
    span = t[-1] - t[0]
    n = np.round(span * fps)
    if n < 1:                        # the whole clip within half a frame: one frame
        return t
    return k[0] / fps + (t - t[0]) * (n / fps / span)


def check_size(frames: float, individuals: int, fps: float, positions: float | None = None) -> None:
    """StvizError naming the limit when a resampling would write more than
    MAX_FRAMES frames or MAX_POSITIONS positions (checked before allocating).
    positions: the positions it writes (each individual's frames; default
    frames x individuals, the most there can be)."""
    if not frames <= MAX_FRAMES:
        raise StvizError(f"resampling at {fps:g} fps would write {frames:.4g} frames, more than "
                         f"solver.post.resample.MAX_FRAMES ({MAX_FRAMES}); give a lower fps")
    count = frames * individuals if positions is None else positions
    if not count <= MAX_POSITIONS:
        raise StvizError(f"resampling at {fps:g} fps would write {frames:.4g} frames of "
                         f"{individuals} individuals, {count:.4g} positions, more "
                         f"than solver.post.resample.MAX_POSITIONS ({MAX_POSITIONS}); give a lower fps")


class _Point:
    """A one-vertex 'spline'."""

    def __init__(self, p):
        self.p = np.asarray(p, float)

    def __call__(self, t):
        t = np.asarray(t, float)
        return np.broadcast_to(self.p, t.shape + (2,)).copy()


def trajectory_splines(graph: MotionGraph, positions, times, bc_type="not-a-knot") -> list:
    """One spline per individual through (times[i], v'_{i,j}) of its planes.

    Returns a list of N entries (spline, knot_times); spline(t) -> (..., 2) x, y;
    None for an individual without a vertex.
    """
    g = graph
    z = g.vertex_positions(positions)
    t = _check_times(g, times)
    out = []
    for j in range(g.N):
        vs = g.vertices_of(j)
        planes = g.vsample[vs]
        if not len(planes):
            out.append(None)
            continue
        p = z[vs]
        xy = np.stack([p.real, p.imag], axis=1)
        if len(planes) == 1:
            out.append((_Point(xy[0]), t[planes]))
        else:
            out.append((CubicSpline(t[planes], xy, bc_type=bc_type), t[planes]))
    return out


def _check_times(g, times):
    t = g.times.astype(float) if times is None else np.asarray(times, float)
    if t.shape != (g.T,):
        raise StvizError(f"times must have one entry per plane ({g.T}), got shape {t.shape}")
    if not np.isfinite(t).all() or (np.diff(t) <= 0).any():
        raise StvizError("times must be finite and strictly increasing")
    return t


def time_map(graph: MotionGraph, times):
    """(forward, inverse): original seconds -> new seconds and back (piecewise linear)."""
    g = graph
    t_old = g.times.astype(float)
    t_new = _check_times(g, times)
    if g.T == 1:
        return (lambda t: np.asarray(t, float) - t_old[0] + t_new[0],
                lambda t: np.asarray(t, float) - t_new[0] + t_old[0])
    r_end = (t_new[-1] - t_new[-2]) / (t_old[-1] - t_old[-2])
    r_beg = (t_new[1] - t_new[0]) / (t_old[1] - t_old[0])

    def fwd(t):
        t = np.asarray(t, float)
        y = np.interp(t, t_old, t_new)
        y = np.where(t > t_old[-1], t_new[-1] + (t - t_old[-1]) * r_end, y)
        return np.where(t < t_old[0], t_new[0] + (t - t_old[0]) * r_beg, y)

    def inv(t):
        t = np.asarray(t, float)
        y = np.interp(t, t_new, t_old)
        y = np.where(t > t_new[-1], t_old[-1] + (t - t_new[-1]) / r_end, y)
        return np.where(t < t_new[0], t_old[0] + (t - t_new[0]) / r_beg, y)

    return fwd, inv


def _written_runs(g, z, splines, ranges, tk, inv, t_src, frames_present):
    """(starts (N,), [N (L, 2) runs]) of `resample`: each individual's frames
    k0..k1 ((k0, k1, a, b) in `ranges`, written a..b-1), its spline inside
    its knots and the displaced original beyond them."""
    starts = np.zeros(g.N, np.int64)
    runs = []
    for j in range(g.N):
        if ranges[j] is None or ranges[j][3] <= ranges[j][2]:
            runs.append(np.zeros((0, 2)))
            continue
        spline, knots = splines[j]
        k0, k1, a, b = ranges[j]
        k = np.arange(a, b)
        out = np.full((len(k), 2), np.nan)
        t = tk[k]
        inside = (t >= knots[0] - 1e-12) & (t <= knots[-1] + 1e-12)
        out[inside] = spline(np.clip(t[inside], knots[0], knots[-1]))
        if (~inside).any():
            # end pieces: original motion, displaced with the nearest end vertex
            f, q = frames_present(j)
            # the end frames (rounded to whole frames) show the first / last source frame
            src = np.clip(inv(t[~inside]), t_src[f[0]], t_src[f[-1]])
            kk = k[~inside]
            src[(kk == k0) & (t[~inside] < knots[0])] = t_src[f[0]]
            src[(kk == k1) & (t[~inside] > knots[-1])] = t_src[f[-1]]
            x = np.interp(src, t_src[f], q[:, 0])
            y = np.interp(src, t_src[f], q[:, 1])
            vs = g.vertices_of(j)
            first, last = vs[0], vs[-1]
            before = t[~inside] < knots[0]
            shift = np.where(before, z[first] - g.pos[first], z[last] - g.pos[last])
            out[~inside, 0] = x + shift.real
            out[~inside, 1] = y + shift.imag
        starts[j] = a
        runs.append(out)
    return starts, runs


def resample(graph: MotionGraph, positions, times=None, fps: float | None = None,
             bc_type="not-a-knot", keep_ends: bool = True, on_grid: bool = True) -> Motion:
    """Splines through v' at t', sampled every 1/fps s (default the clip's fps).

    graph     : MotionGraph of the input motion (ids, fps, frame0, end frames).
    positions : (V,) complex or (T, N, 2) vertex positions v'.
    times     : (T,) new sample times t' (default: the original times).
    keep_ends : keep the frames before an individual's first / after its last
                plane (see module docstring); False ends each trajectory at
                its first and last vertex.
    on_grid   : move the planes onto the output frames first (frame_grid: the
                clip's ends and every constraint are written frames); False
                samples the splines exactly at k / fps, each individual from
                its first to its last whole frame inside its span (a change of
                rate that must not retime anything: ``export --output-fps``).
    Returns a Motion, NaN where an individual is absent.
    """
    g = graph
    m = g.motion
    fps = m.fps if fps is None else float(fps)
    if not (np.isfinite(fps) and fps > 0):
        raise StvizError(f"fps must be > 0, got {fps}")
    z = g.vertex_positions(positions)
    t_new = _check_times(g, times)
    if g.T > 1 and np.round((t_new[-1] - t_new[0]) * fps) < 1:
        raise StvizError(f"resampling at {fps:g} fps: the {t_new[-1] - t_new[0]:.3g} s clip would be "
                         f"a single frame, its last one lost; give at least "
                         f"{1.5 / (t_new[-1] - t_new[0]):.3g} fps")
    if on_grid:
        t_new = frame_grid(t_new, fps)
    # the ends of a span as whole frames: rounded onto the grid, else the frames inside
    first_k = (lambda t: int(np.round(t * fps))) if on_grid else (lambda t: math.ceil(t * fps - 1e-9))
    last_k = (lambda t: int(np.round(t * fps))) if on_grid else (lambda t: math.floor(t * fps + 1e-9))
    fwd, inv = time_map(g, t_new)
    splines = trajectory_splines(g, z, t_new, bc_type)
    t_src = m.times                                      # original seconds of each frame

    def frames_present(j):                               # (frames j has a position at, samples there)
        q = m.xy[m.offsets[j]:m.offsets[j + 1]]
        ok = ~np.isnan(q[:, 0])
        return m.starts[j] + np.nonzero(ok)[0], q[ok]
    # each individual's span in new time
    spans = []
    for j in range(g.N):
        if splines[j] is None:
            spans.append(None)
            continue
        knots = splines[j][1]
        lo, hi = knots[0], knots[-1]
        if keep_ends:
            f = frames_present(j)[0]
            lo, hi = min(lo, float(fwd(t_src[f[0]]))), max(hi, float(fwd(t_src[f[-1]])))
        spans.append((lo, hi))
    end = max(s[1] for s in spans if s is not None)
    check_size(np.round(end * fps) + 1, g.N, fps, positions=0)      # frames first: F is allocated below
    F = last_k(end) + 1
    tk = np.arange(F) / fps
    # each individual's written frames, counted before anything is allocated
    ranges = []
    for j in range(g.N):
        if spans[j] is None:
            ranges.append(None)
            continue
        lo, hi = spans[j]
        k0, k1 = first_k(lo), last_k(hi)        # the ends on whole frames (see frame_grid)
        if k1 < k0:                                      # a single instant between frames
            k0 = k1 = int(np.clip(round(lo * fps), 0, F - 1))
        ranges.append((k0, k1, max(k0, 0), min(k1, F - 1) + 1))
    check_size(F, g.N, fps, positions=sum(max(r[3] - r[2], 0) for r in ranges if r is not None))
    # run by run: memory follows the positions written, not frames x individuals
    starts, runs = _written_runs(g, z, splines, ranges, tk, inv, t_src, frames_present)
    return Motion.from_runs(list(m.ids), starts, runs, fps, m.frame0, None,
                            {**m.meta, "resampled_from": {"sample_every": g.sample_every,
                                                          "planes": g.T}}, m.clip, n_frames=F)
