"""Vadere trajectories (``postvis.traj``, Vadere >= 2.0).

Space-separated, one row per footstep; PedPy's parser keeps pedestrianId,
simTime, startX and startY (columns matched by substring, so Vadere's
``-PID`` suffixes do not matter).  The event-driven steps are then sampled
linearly at a constant frame rate, PedPy's rule (each pedestrian from the
first frame at or after its first step to the last at or before its last,
frame = round(time * fps)), done here with numpy, in bounded memory: the file
carries no frame rate, so ``fps`` is required, and a rate or a step that
would make more frames than the read limits is refused before anything is
allocated.

Checks: at most max_rows data lines (reading.read_limits) before the parse;
times finite, each pedestrian's strictly increasing; positions finite; the
sampled rows at most max_rows and the (frames x pedestrians) grid at most
rows._MAX_CELLS.
"""
from __future__ import annotations

import math
import types
import warnings
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..validate import MAX_FRAME, check_fps
from .files import check_readable
from .reading import TextBlocks, current_limits, too_many_rows
from .pedpy_data import check_columns, load_with_pedpy, motion_from_trajectory_data
from .rows import _MAX_CELLS, fmt_num

FORMAT = "vadere"
#: Largest move (m) sampling may cost the fastest pedestrian before a warning
#: (PedPy's threshold).
DEVIATION_WARNING = 0.1


class ResampleWarning(UserWarning):
    """Sampling event-driven steps at the given frame rate may move positions noticeably."""


def looks_like(head: str, name: str) -> bool:
    """A ``.traj`` file, or a first data line naming pedestrianId and simTime."""
    if Path(name).suffix.lower() == ".traj":
        return True
    first = next((ln for ln in head.splitlines() if ln.strip() and not ln.startswith("#")), "")
    return "pedestrianId" in first and "simTime" in first


def read_vadere(path, fps=None, interpolate=False):
    name = str(path)
    if fps is None:
        raise StvizError(f"{name}: Vadere trajectories are event-driven and carry no frame rate; "
                         f"pass fps (the rate to sample them at; --fps on the command line)")
    fps = check_fps(fps, f"{name}: fps")
    check_readable(path, "trajectory file")
    _check_line_count(path, name)

    def load():
        from pedpy.io.vadere_loader import _load_trajectory_data_from_vadere
        try:
            return _load_trajectory_data_from_vadere(trajectory_file=Path(path))
        except OverflowError:
            raise ValueError("a pedestrianId or number too large for a 64-bit integer") from None

    steps = load_with_pedpy(path, "Vadere", load)
    data = resample(steps, fps, name)
    traj = types.SimpleNamespace(data=data, frame_rate=fps)
    wkt = topography_wkt(path)
    return motion_from_trajectory_data(traj, name, FORMAT, interpolate=interpolate,
                                       meta={"walkable_wkt": wkt} if wkt else None)


class TopographyWarning(UserWarning):
    """The Vadere scenario beside a trajectory file could not be read as a walkable area."""


#: largest Vadere scenario file read for its topography (bytes)
MAX_SCENARIO_BYTES = 64 * 1024 * 1024


def topography_wkt(path):
    """The walkable area of the Vadere topography beside ``path`` (Vadere writes its
    ``*.scenario`` into each output folder), as WKT through PedPy's
    ``load_walkable_area_from_vadere_scenario``; None when the folder holds no
    scenario or several.  A scenario PedPy cannot read gives a
    TopographyWarning naming it (the trajectories are still read)."""
    folder = Path(path).resolve().parent
    try:
        found = sorted(p for p in folder.glob("*.scenario") if p.is_file())
    except OSError:
        return None
    if len(found) != 1:
        return None
    scen = found[0]
    try:
        if scen.stat().st_size > MAX_SCENARIO_BYTES:
            raise ValueError(f"larger than {MAX_SCENARIO_BYTES // 2**20} MB")
        check_readable(scen, "Vadere scenario")
        import pedpy
        area = pedpy.load_walkable_area_from_vadere_scenario(scen)
        return area.polygon.wkt
    except Exception as e:          # noqa: BLE001 - PedPy raises many kinds on a bad scenario
        from ..validate import escape
        warnings.warn(f"{scen}: its topography is not used as the walkable area "
                      f"({escape(str(e))[:200]})", TopographyWarning, stacklevel=2)
        return None


def _check_line_count(path, name):
    """Refuse a file of more than max_rows data lines (lines not starting with '#',
    after the header) before PedPy's parser reads it whole."""
    limit = current_limits().max_rows
    if limit is None:
        return
    seen = 0                                   # non-comment lines so far, the header included
    for line, block in TextBlocks(path, name):
        lines = block.split(b"\n")
        if block.endswith(b"\n"):
            lines.pop()
        comments = block.count(b"\n#") + block.startswith(b"#")
        if seen + len(lines) - comments - 1 <= limit:
            seen += len(lines) - comments
            continue
        for k, text in enumerate(lines):
            if not text.startswith(b"#"):
                seen += 1
                if seen - 1 > limit:
                    raise too_many_rows(name, limit, line + k)


def _check_steps(ids, t, xy, fps, name):
    """StvizError naming the data row of a step whose time or position is not
    finite, or whose time at ``fps`` is a frame beyond MAX_FRAME."""
    for what, bad in (("simTime", ~np.isfinite(t)), ("position", ~np.isfinite(xy).all(axis=1))):
        if bad.any():
            r = int(np.argmax(bad))
            value = fmt_num(t[r]) if what == "simTime" else f"({fmt_num(xy[r, 0])}, {fmt_num(xy[r, 1])})"
            raise StvizError(f"{name}: data row {r + 1} (pedestrian {ids[r]}): {what} {value} "
                             f"is not a finite number")
    far = np.abs(t) * fps > MAX_FRAME
    if far.any():
        r = int(np.argmax(far))
        raise StvizError(f"{name}: data row {r + 1} (pedestrian {ids[r]}): simTime {fmt_num(t[r])} "
                         f"s at {fmt_num(fps)} fps is frame {fmt_num(t[r] * fps)}, beyond "
                         f"+-{MAX_FRAME:g}")
    check_columns(name, np.round(t * fps), ids, xy)


def resample(steps, fps, name):
    """DataFrame id, frame, x, y: each pedestrian's steps (DataFrame id, time, x, y)
    sampled linearly at ``fps`` (PedPy's rule), within the read limits."""
    import pandas as pd
    try:
        ids = steps["id"].to_numpy(dtype=np.int64)
        t = steps["time"].to_numpy(dtype=np.float64)
        xy = steps[["x", "y"]].to_numpy(dtype=np.float64)
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise StvizError(f"{name}: Vadere data lacks numeric pedestrianId, simTime, startX, "
                         f"startY ({exc})") from None
    row = np.arange(len(t))
    _check_steps(ids, t, xy, fps, name)
    order = np.lexsort((row, ids))                       # each pedestrian's steps in file order
    ids, t, xy, row = ids[order], t[order], xy[order], row[order]
    start = np.r_[0, np.nonzero(ids[1:] != ids[:-1])[0] + 1]
    stop = np.r_[start[1:], len(ids)]
    same = ids[1:] == ids[:-1]
    back = same & (np.diff(t) <= 0)
    if back.any():
        j = int(np.argmax(back))
        what = "repeats" if t[j + 1] == t[j] else "goes back from"
        raise StvizError(f"{name}: pedestrian {ids[j]}: simTime {what} {fmt_num(t[j])} "
                         f"(data rows {row[j] + 1} and {row[j + 1] + 1}); each pedestrian's "
                         f"steps must be in increasing time")
    # PedPy's frames: from ceil(t_first * fps) to floor(t_last * fps), rounded to 14 decimals
    k0 = np.ceil(np.round(t[start] * fps, 14))
    k1 = np.floor(np.round(t[stop - 1] * fps, 14))
    counts = k1 - k0 + 1
    short = (stop - start < 2) | (counts < 1)
    if short.any():
        p = int(np.argmax(short))
        more = f" ({int(short.sum()) - 1} other pedestrian(s) too)" if short.sum() > 1 else ""
        raise StvizError(f"{name}: pedestrian {ids[start[p]]}'s steps ({fmt_num(t[start[p]])}.."
                         f"{fmt_num(t[stop[p] - 1])} s) are too short in time to be sampled at "
                         f"{fmt_num(fps)} fps{more}")
    total = float(counts.sum())
    limit = current_limits().max_rows
    longest = int(np.argmax(counts))
    why = (f"pedestrian {ids[start[longest]]} alone spans {fmt_num(counts[longest])} frames "
           f"({fmt_num(t[start[longest]])}..{fmt_num(t[stop[longest] - 1])} s)")
    if limit is not None and total > limit:
        raise StvizError(f"{name}: sampling the Vadere steps at {fmt_num(fps)} fps makes "
                         f"{fmt_num(total)} rows, more than {limit} data rows ({why}); lower "
                         f"--fps, or pass max_rows= to read_motion, or --max-rows N (0: no "
                         f"limit) on the command line")
    span = float(k1.max() - k0.min() + 1)
    if span * len(start) > _MAX_CELLS:
        raise StvizError(f"{name}: sampling the Vadere steps at {fmt_num(fps)} fps makes "
                         f"{fmt_num(span)} frames x {len(start)} pedestrians, more than "
                         f"{_MAX_CELLS} cells ({why}); lower --fps")
    _warn_deviation(ids, t, xy, same, fps, name)
    # every sample: its pedestrian p, frame k, time k / fps; its left step found by
    # merging samples and steps in (pedestrian, time) order (a step before a sample
    # at the same time), then linear interpolation to the next step of that pedestrian
    n = int(total)
    reps = counts.astype(np.int64)
    ped = np.repeat(np.arange(len(start)), reps)
    first = np.cumsum(reps) - reps
    k = k0.astype(np.int64)[ped] + (np.arange(n) - first[ped])
    tau = k / fps
    step_ped = np.repeat(np.arange(len(start)), stop - start)
    kind = np.r_[np.zeros(len(t), np.int8), np.ones(n, np.int8)]
    merged = np.lexsort((kind, np.r_[t, tau], np.r_[step_ped, ped]))
    is_step = merged < len(t)
    last_step = np.maximum.accumulate(np.where(is_step, merged, -1))
    left = np.empty(n, np.int64)
    left[merged[~is_step] - len(t)] = last_step[~is_step]
    np.maximum(left, start[ped], out=left)         # k0 / fps may fall an ulp before the first step
    right = np.minimum(left + 1, stop[ped] - 1)
    dt = t[right] - t[left]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(dt > 0, (tau - t[left]) / dt, 0.0)
    out_xy = xy[left] + w[:, None] * (xy[right] - xy[left])
    out_id, out_frame = ids[start][ped], k
    return pd.DataFrame({"id": out_id, "frame": out_frame, "x": out_xy[:, 0], "y": out_xy[:, 1]})


def _warn_deviation(ids, t, xy, same, fps, name):
    """PedPy's check: the fastest step speed / fps above DEVIATION_WARNING metres."""
    if not same.any():
        return
    with np.errstate(over="ignore", invalid="ignore"):
        speed = np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)
    speed = np.where(same, speed, 0.0)
    j = int(np.argmax(speed))
    fastest = round(float(speed[j]), 2)
    deviation = round(fastest / fps, 2)
    if deviation > DEVIATION_WARNING and math.isfinite(deviation):
        warnings.warn(f"{name}: sampled at {fmt_num(fps)} fps, positions may deviate up to "
                      f"{deviation} m from the Vadere steps (pedestrian {ids[j]} walks "
                      f"{fastest} m/s); a higher --fps keeps closer", ResampleWarning, stacklevel=4)
