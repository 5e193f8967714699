"""Parsed trajectory rows -> Motion: the checks and the frame lattice shared by
the text readers (CSV, ETH/UCY).

Frame numbers are divided by their stride (the most common step between
consecutive distinct frame numbers) and snapped onto one lattice, so that row
``i`` of ``Motion.positions`` is annotated frame ``frame0 + i`` in stride
units.  Every problem raises StvizError naming the file and, where there is
one, the line, agent and frame.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import StvizError
from ..motion import Motion

#: Largest positions array a reader will allocate (F * N cells).
_MAX_CELLS = 100_000_000


class SnapWarning(UserWarning):
    """Frame numbers had to be moved onto the stride lattice while reading."""



class _Rows:
    """Parsed data rows of a file, M of them, in file order.

    lines  : (M,) int, 1-based line number of each row.
    frames : (M,) float, frame number as written.
    agents : M raw id strings.
    xy     : (M, 2) float positions.
    """

    def __init__(self, lines, frames, agents, xy):
        self.lines = np.asarray(lines, dtype=np.int64)
        self.frames = np.asarray(frames, dtype=np.float64)
        self.agents = agents
        self.xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)



def motion_from_rows(rows, ids, codes, fps, name, format, interpolate=False) -> Motion:
    """Rows (file order) of one file, with agent `ids` and per-row `codes`, as a Motion."""
    _check_finite(rows, ids, codes, name)
    _check_increasing(rows, name)
    stride, offset, k, shift = _snap(rows.frames)

    k_min = int(k[0])                      # frames increase, so row 0 is smallest
    index = k - k_min                      # (M,) frame index of each row
    n_frames = int(index.max()) + 1
    n_agents = len(ids)
    if n_frames * n_agents > _MAX_CELLS:
        raise StvizError(
            f"{name}: frames {fmt_num(rows.frames[0])}..{fmt_num(rows.frames[-1])} with stride "
            f"{fmt_num(stride)} give {n_frames} frames x {n_agents} individuals; too large")
    frame0 = int(math.floor(rows.frames[0] / stride + 0.5))
    frame_offset = as_num(k_min * stride + offset - frame0 * stride)

    _check_duplicates(rows, index, codes, ids, stride, name)

    moved = shift > 1e-9 * stride
    snap = {"stride": as_num(stride), "max_shift": as_num(float(shift.max())),
            "rows_moved": int(moved.sum())}
    if snap["rows_moved"]:
        warnings.warn(
            f"{name}: {snap['rows_moved']} rows moved onto the stride-{snap['stride']} frame "
            f"lattice (annotation phase shift; largest move {snap['max_shift']} frames, "
            f"first at line {int(rows.lines[np.argmax(moved)])})",
            SnapWarning, stacklevel=2)

    positions = np.full((n_frames, n_agents, 2), np.nan)
    positions[index, codes] = rows.xy

    def source_frame(i):                   # frame number in the file of row index i
        return fmt_num((frame0 + i) * stride + frame_offset)

    filled = fill_gaps(positions, ids, interpolate, source_frame, name)
    meta = {"format": format, "stride": as_num(stride), "frame_offset": frame_offset,
            "snap": snap, "interpolated": filled}
    return Motion(positions, ids, fps, frame0, name, meta)


def check_fps(fps, name) -> float:
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise StvizError(f"{name}: fps must be a number > 0, got {fps!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise StvizError(f"{name}: fps must be > 0, got {fps!r}")
    return value



def parse_number(text, what, name, line, context=""):
    try:
        return float(text)
    except ValueError:
        raise StvizError(f"{name}: line {line}: unparsable {what} {text.strip()!r}{context}") from None



def codes_of(keys):
    """Distinct keys in order of first appearance, and (M,) code of each key."""
    table = {}
    codes = np.fromiter((table.setdefault(k, len(table)) for k in keys), dtype=np.int64, count=len(keys))
    return list(table), codes



def _check_finite(rows, ids, codes, name):
    bad = ~np.isfinite(rows.xy).all(axis=1)
    if bad.any():
        r = int(np.argmax(bad))
        what = "NaN" if np.isnan(rows.xy[r]).any() else "infinite"
        raise StvizError(f"{name}: line {rows.lines[r]}: agent {ids[codes[r]]} frame "
                         f"{fmt_num(rows.frames[r])}: {what} position ({rows.xy[r, 0]!r}, {rows.xy[r, 1]!r})")


def _check_increasing(rows, name):
    drop = np.diff(rows.frames) < 0
    if drop.any():
        r = int(np.argmax(drop)) + 1
        raise StvizError(f"{name}: frames not in increasing order at line {rows.lines[r]} "
                         f"(frame {fmt_num(rows.frames[r])} after {fmt_num(rows.frames[r - 1])})")


def _snap(frames):
    """Stride lattice of (M,) frame numbers sorted ascending.

    Returns (stride, offset, k, shift): the most common positive step between
    consecutive distinct frame numbers (1 if there is only one), the lattice
    offset (first frame mod stride), (M,) int lattice index k of each frame
    (nearest point k * stride + offset) and (M,) distance moved.
    """
    distinct = np.unique(frames)
    if distinct.size > 1:
        steps, counts = np.unique(np.round(np.diff(distinct), 9), return_counts=True)
        stride = float(steps[np.argmax(counts)])   # ties: the smallest step
    else:
        stride = 1.0
    offset = float(frames[0] % stride)
    k = np.floor((frames - offset) / stride + 0.5).astype(np.int64)
    shift = np.abs(frames - (k * stride + offset))
    return stride, offset, k, shift


def _check_duplicates(rows, index, codes, ids, stride, name):
    """Two rows of one agent on one frame index (as written, or after snapping)."""
    n = len(ids)
    key = index * n + codes
    order = np.argsort(key, kind="stable")
    same = key[order[1:]] == key[order[:-1]]
    if not same.any():
        return
    clash = np.nonzero(same)[0]
    # report the clash whose later row comes first in the file
    j = clash[np.argmin(order[clash + 1])]
    a, b = int(order[j]), int(order[j + 1])
    agent = ids[codes[a]]
    fa, fb = rows.frames[a], rows.frames[b]
    if fa == fb:
        raise StvizError(f"{name}: duplicate rows for agent {agent} at frame {fmt_num(fa)} "
                         f"(lines {rows.lines[a]} and {rows.lines[b]})")
    raise StvizError(f"{name}: agent {agent}: frames {fmt_num(fa)} (line {rows.lines[a]}) and "
                     f"{fmt_num(fb)} (line {rows.lines[b]}) snap to the same frame on the "
                     f"stride-{fmt_num(stride)} lattice (duplicate rows)")


def fill_gaps(positions, ids, interpolate, source_frame, name) -> int:
    """Raise on (or, with ``interpolate``, fill) gaps in each agent's presence.

    positions : (F, N, 2), modified in place.  Returns the number of filled cells.
    """
    present = ~np.isnan(positions[..., 0])                     # (F, N)
    n_frames = present.shape[0]
    first = np.argmax(present, axis=0)                         # (N,)
    last = n_frames - 1 - np.argmax(present[::-1], axis=0)     # (N,)
    gappy = np.nonzero(present.sum(axis=0) != last - first + 1)[0]
    if gappy.size == 0:
        return 0
    if not interpolate:
        n = int(gappy[0])
        lo, hi = int(first[n]), int(last[n])
        missing = np.nonzero(~present[lo:hi + 1, n])[0] + lo
        stop = missing[0]
        while stop + 1 <= hi and not present[stop + 1, n]:
            stop += 1
        start = int(missing[0])
        more = f"; {gappy.size - 1} other individual(s) have gaps too" if gappy.size > 1 else ""
        raise StvizError(
            f"{name}: agent {ids[n]} is missing at frames {source_frame(start)}..{source_frame(stop)} "
            f"(frame indices {start}..{stop}) between its frames {source_frame(lo)} and "
            f"{source_frame(hi)}{more}; pass interpolate=True to fill gaps linearly")
    filled = 0
    for n in gappy:
        rows = np.arange(first[n], last[n] + 1)
        known = present[rows, n]
        t_known, t_fill = rows[known], rows[~known]
        for c in range(2):
            positions[t_fill, n, c] = np.interp(t_fill, t_known, positions[t_known, n, c])
        filled += t_fill.size
    return filled


def is_number(text) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def as_num(v):
    """A float as int when it is integral (for meta and messages)."""
    v = float(v)
    return int(v) if math.isfinite(v) and v == int(v) else v


def fmt_num(v) -> str:
    v = as_num(v)
    return str(v) if isinstance(v, int) else repr(v)

