"""Parsed trajectory rows -> Motion: the checks and the frame lattice shared by
the text readers (CSV, ETH/UCY).

Frame numbers are divided by their stride (the most common step between
consecutive distinct frame numbers) and snapped onto one lattice, so that row
``i`` of ``Motion.positions`` is annotated frame ``frame0 + i`` in stride
units.  Every problem raises StvizError naming the file and, where there is
one, the line, individual and frame.
"""
from __future__ import annotations

import math
import re
import warnings

import numpy as np

from ..errors import StvizError
from ..motion import Motion
from ..validate import MAX_COORD, MAX_FRAME
from .reading import too_many_rows

#: Most samples a reader will hold (the individuals' runs, first to last frame,
#: summed; a dense-array reader: F * N cells).
_MAX_CELLS = 100_000_000
#: Most frames (first to last) a reader accepts: the graph has a plane table of
#: this length.
_MAX_FRAMES = 20_000_000
#: Frame numbers closer than this are one frame (steps are rounded to 9 decimals).
FRAME_RESOLUTION = 1e-9


class SnapWarning(UserWarning):
    """Frame numbers had to be moved onto the stride lattice while reading."""



class Lines:
    """The 1-based line number of each of M rows, kept per block: a run of
    consecutive lines (one number) or an explicit array.  ``lines[r]`` is row
    r's line; ``len(lines)`` is M."""

    def __init__(self, runs=(), n=0):
        self.runs = list(runs)            # (first row, first line or None, array or None)
        self.n = n

    @classmethod
    def of(cls, values) -> "Lines":
        if isinstance(values, Lines):
            return values
        arr = np.asarray(values, dtype=np.int64).ravel()
        return cls([(0, None, arr)], len(arr)) if len(arr) else cls()

    def append(self, first_line, m, array=None):
        self.runs.append((self.n, first_line, array))
        self.n += m

    def __len__(self):
        return self.n

    def __getitem__(self, r):
        r = int(r)
        if r < 0:
            r += self.n
        if not 0 <= r < self.n:
            raise IndexError(r)
        lo, hi = 0, len(self.runs) - 1
        while lo < hi:                    # the last run starting at or before r
            mid = (lo + hi + 1) // 2
            if self.runs[mid][0] <= r:
                lo = mid
            else:
                hi = mid - 1
        row0, first, arr = self.runs[lo]
        return int(arr[r - row0]) if arr is not None else first + (r - row0)

    def array(self) -> np.ndarray:
        out = np.empty(self.n, np.int64)
        for k, (row0, first, arr) in enumerate(self.runs):
            stop = self.runs[k + 1][0] if k + 1 < len(self.runs) else self.n
            out[row0:stop] = arr if arr is not None else np.arange(first, first + stop - row0)
        return out


class _Rows:
    """Parsed data rows of a file, M of them, in file order.

    lines  : M 1-based line numbers (``lines[r]``; an array or a Lines).
    frames : (M,) float, frame number as written.
    ``agents`` : M raw id strings -- or, with `codes`, the distinct ids.
    xy     : (M, 2) float positions.
    codes  : optional (M,) int, index into `agents` of each row's id.
    """

    def __init__(self, lines, frames, agents, xy, codes=None):
        self.lines = Lines.of(lines)
        self.frames = np.asarray(frames, dtype=np.float64)
        self.agents = agents
        self.xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        self.codes = None if codes is None else np.asarray(codes)


class MixedIds(Exception):
    """A streaming reader met ids of another kind than the blocks before (numbers,
    then names): it reads the file again, every id as written."""


class RowCollector:
    """Rows arriving block by block (a streaming reader): numeric arrays are kept
    as they come, individual ids as codes into one table of distinct keys (in order
    of first appearance; all ints or all strings, else MixedIds).  Refuses more
    than `max_rows` rows, naming the line where the limit was passed."""

    def __init__(self, name, max_rows=None):
        self.name, self.max_rows = name, max_rows
        self.parts = []
        self.lines = Lines()
        self.table: dict = {}
        self.kind = None
        self.n = 0

    def add(self, lines, frames, xy, keys, local_codes=None):
        """One block: `lines` the first line of consecutive rows (an int) or (m,)
        line numbers; (m,) frames, (m, 2) xy; keys the id key of each row, or
        (with local_codes) the block's distinct keys and each row's index."""
        frames = np.asarray(frames, np.float64)
        m = len(frames)
        if not m:
            return
        if self.max_rows is not None and self.n + m > self.max_rows:
            r = self.max_rows - self.n
            line = lines + r if isinstance(lines, (int, np.integer)) else int(np.asarray(lines)[r])
            raise too_many_rows(self.name, self.max_rows, line)
        if local_codes is None:
            keys, local_codes = codes_of(keys)
        if keys:
            kind = isinstance(keys[0], str)
            if self.kind is None:
                self.kind = kind
            if any(isinstance(k, str) != self.kind for k in keys):
                raise MixedIds()
        table = self.table
        remap = np.fromiter((table.setdefault(a, len(table)) for a in keys), np.int64, len(keys))
        if isinstance(lines, (int, np.integer)):
            self.lines.append(int(lines), m)
        else:
            self.lines.append(None, m, np.asarray(lines, np.int64))
        self.parts.append((frames, np.asarray(xy, np.float64).reshape(-1, 2),
                           remap[np.asarray(local_codes)]))
        self.n += m

    def rows(self) -> _Rows:
        if not self.parts:
            return _Rows([], [], [], np.zeros((0, 2)), [])
        parts, self.parts = self.parts, []
        frames = np.concatenate([p[0] for p in parts])
        xy = np.concatenate([p[1] for p in parts])
        codes = np.concatenate([p[2] for p in parts])
        del parts
        return _Rows(self.lines, frames, list(self.table), xy, codes)


def motion_from_rows(rows, ids, codes, fps, name, format, interpolate=False) -> Motion:
    """Rows (file order) of one file, with individual `ids` and per-row `codes`, as a Motion."""
    _check_finite(rows, ids, codes, name)
    _check_increasing(rows, name)
    stride = _stride(rows, ids, codes, name)
    n_agents = len(ids)
    span = (rows.frames[-1] - rows.frames[0]) / stride     # frames increase: first is smallest
    if span + 1 > _MAX_FRAMES:
        raise StvizError(
            f"{name}: frames {fmt_num(rows.frames[0])}..{fmt_num(rows.frames[-1])} with stride "
            f"{fmt_num(stride)} give {math.floor(span) + 1} frames (at most {_MAX_FRAMES}); "
            f"too large")
    _, offset, k, shift = _snap(rows.frames, stride)

    k_min = int(k[0])
    index = k
    index -= k_min                         # (M,) frame index of each row
    n_frames = int(index.max()) + 1
    frame0 = int(math.floor(rows.frames[0] / stride + 0.5))
    frame_offset = as_num(k_min * stride + offset - frame0 * stride)

    starts, lengths, count = run_extents(index, codes, n_agents)
    if (count > lengths).any():                # more rows than frames in someone's run
        _check_duplicates(rows, index, codes, ids, stride, name)
    if int(lengths.sum()) > _MAX_CELLS:
        n = int(np.argmax(lengths))
        raise StvizError(f"{name}: the individuals' runs (first to last frame) hold "
                         f"{int(lengths.sum())} samples (at most {_MAX_CELLS}; individual "
                         f"{ids[n]} spans {int(lengths[n])} frames); too large")

    moved = shift > 1e-9 * stride
    snap = {"stride": as_num(stride), "max_shift": as_num(float(shift.max())),
            "rows_moved": int(moved.sum())}
    if snap["rows_moved"]:
        warnings.warn(
            f"{name}: {snap['rows_moved']} rows moved onto the stride-{snap['stride']} frame "
            f"lattice (annotation phase shift; largest move {snap['max_shift']} frames, "
            f"first at line {int(rows.lines[np.argmax(moved)])})",
            SnapWarning, stacklevel=2)

    offsets, xy = place_rows(index, codes, rows.xy, starts, lengths)
    if np.count_nonzero(~np.isnan(xy[:, 0])) != len(index):   # positions are finite: two rows on one cell
        _check_duplicates(rows, index, codes, ids, stride, name)

    def source_frame(i):                   # frame number in the file of row index i
        return fmt_num((frame0 + i) * stride + frame_offset)

    filled = fill_run_gaps(starts, offsets, xy, count, ids, interpolate, source_frame, name)
    meta = {"format": format, "stride": as_num(stride), "frame_offset": frame_offset,
            "snap": snap, "interpolated": filled}
    return Motion.from_runs(ids, starts, xy, fps, frame0, name, meta, offsets=offsets,
                            n_frames=n_frames)


def run_extents(index, codes, n_agents):
    """(M,) frame index and individual of each row -> each individual's run:
    (N,) first frame, (N,) length (first to last frame; 0 without rows), (N,) rows."""
    count = np.bincount(codes, minlength=n_agents)
    first = np.full(n_agents, np.iinfo(np.int64).max, np.int64)
    last = np.full(n_agents, -1, np.int64)
    np.minimum.at(first, codes, index)
    np.maximum.at(last, codes, index)
    here = count > 0
    return np.where(here, first, 0), np.where(here, last - first + 1, 0), count


def place_rows(index, codes, xy, starts, lengths):
    """The rows' positions in their runs: (offsets (N+1,), (S, 2) samples, NaN in gaps).
    Rows must be distinct (individual, frame) cells (a later row overwrites)."""
    offsets = np.zeros(len(starts) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    out = np.full((int(offsets[-1]), 2), np.nan)
    out[offsets[codes] + index - starts[codes]] = xy
    return offsets, out


def fill_run_gaps(starts, offsets, xy, count, ids, interpolate, source_frame, name) -> int:
    """Raise on (or, with ``interpolate``, fill linearly) gaps in each individual's
    run, naming the first gap's frames.  xy (S, 2) is modified in place; `count`
    (N,) the rows each individual has.  Returns the number of filled samples."""
    gappy = np.nonzero(count != np.diff(offsets))[0]
    if gappy.size == 0:
        return 0
    if not interpolate:
        n = int(gappy[0])
        lo = int(starts[n])
        hi = lo + int(offsets[n + 1] - offsets[n]) - 1
        present = ~np.isnan(xy[offsets[n]:offsets[n + 1], 0])
        missing = np.nonzero(~present)[0]
        start = int(missing[0])
        stop = start
        while stop + 1 < len(present) and not present[stop + 1]:
            stop += 1
        start, stop = start + lo, stop + lo
        more = f"; {gappy.size - 1} other individual(s) have gaps too" if gappy.size > 1 else ""
        raise StvizError(
            f"{name}: individual {ids[n]} is missing at frames {source_frame(start)}..{source_frame(stop)} "
            f"(frame indices {start}..{stop}) between its frames {source_frame(lo)} and "
            f"{source_frame(hi)}{more}; pass interpolate=True to fill gaps linearly")
    filled = 0
    for n in gappy:
        seg = xy[offsets[n]:offsets[n + 1]]
        rows = np.arange(starts[n], starts[n] + len(seg))
        known = ~np.isnan(seg[:, 0])
        t_known, t_fill = rows[known], rows[~known]
        for c in range(2):
            seg[~known, c] = np.interp(t_fill, t_known, seg[known, c])
        filled += t_fill.size
    return filled


#: A number as the text readers take it (and as pandas' C parser does): ASCII
#: decimal digits, an optional sign, point and exponent, or nan / inf / infinity
#: (refused later as not finite), surrounded by spaces or tabs.  Python's float()
#: also takes ``1_000``, other scripts' digits and other Unicode spaces; these are
#: refused, so both reading paths agree.
NUMBER_RE = re.compile(r"[ \t]*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
                       r"|(?i:nan|inf|infinity))[ \t]*")
#: Integer text (an id, a frame number): optional sign, ASCII digits.
INT_RE = re.compile(r"[+-]?[0-9]+")
#: Largest integer id a reader keeps (int64: what the writers' integer columns hold).
MAX_INT_ID = 2 ** 63 - 1


def parse_number(text, what, name, line, context=""):
    if NUMBER_RE.fullmatch(text):
        return float(text)
    from ..validate import show
    raise StvizError(f"{name}: line {line}: unparsable {what} {show(text.strip())}{context}")


def int_key(text, name, line, what="individual id"):
    """An integer written as `text` (INT_RE) as an int, within +-MAX_INT_ID, else a
    StvizError naming the line (Python refuses int() of more than 4300 digits)."""
    t = text.strip()
    if len(t.lstrip("+-").lstrip("0")) > 19 or abs(int(t)) > MAX_INT_ID:
        at = line if isinstance(line, str) else f"line {line}"
        raise StvizError(f"{name}: {at}: {what} {_short(t)} is an integer beyond the "
                         f"64-bit range (+-{MAX_INT_ID})")
    return int(t)


def _short(text, n=24):
    """Long text shortened for a message (a 5000-digit number: its start and length)."""
    from ..validate import show
    return show(text) if len(text) <= n else f"{show(text[:n])[:-1]}...' ({len(text)} characters)"



def codes_of(keys):
    """Distinct keys in order of first appearance, and (M,) code of each key."""
    table = {}
    codes = np.fromiter((table.setdefault(k, len(table)) for k in keys), dtype=np.int64, count=len(keys))
    return list(table), codes



def _check_finite(rows, ids, codes, name):
    """Positions finite and within +-MAX_COORD metres; frame numbers within +-MAX_FRAME."""
    xy = rows.xy
    with np.errstate(invalid="ignore", over="ignore"):      # inf - inf is NaN: checked below
        fine = xy.size == 0 or (np.fmax.reduce(xy, axis=None) <= MAX_COORD
                                and np.fmin.reduce(xy, axis=None) >= -MAX_COORD
                                and not np.isnan(np.add.reduce(xy, axis=None)))
    bad = None if fine else ~(np.abs(xy) <= MAX_COORD).all(axis=1)   # NaN fails the comparison
    if bad is not None and bad.any():
        r = int(np.argmax(bad))
        x, y = (fmt_num(v) for v in rows.xy[r])
        if np.isfinite(rows.xy[r]).all():
            what = f"position ({x}, {y}) beyond +-{MAX_COORD:g} m (coordinates must be metres)"
        else:
            what = ("NaN" if np.isnan(rows.xy[r]).any() else "infinite") + f" position ({x}, {y})"
        raise StvizError(f"{name}: line {rows.lines[r]}: individual {ids[codes[r]]} frame "
                         f"{fmt_num(rows.frames[r])}: {what}")
    fr = rows.frames
    far = None if fr.size == 0 or (fr.max() <= MAX_FRAME and fr.min() >= -MAX_FRAME) else \
        np.abs(fr) > MAX_FRAME
    if far is not None and far.any():
        r = int(np.argmax(far))
        raise StvizError(f"{name}: line {rows.lines[r]}: individual {ids[codes[r]]}: frame number "
                         f"{fmt_num(rows.frames[r])} beyond +-{MAX_FRAME:g}")


def _check_increasing(rows, name):
    drop = np.diff(rows.frames) < 0
    if drop.any():
        r = int(np.argmax(drop)) + 1
        raise StvizError(f"{name}: frames not in increasing order at line {rows.lines[r]} "
                         f"(frame {fmt_num(rows.frames[r])} after {fmt_num(rows.frames[r - 1])})")


def _stride(rows, ids, codes, name) -> float:
    """The most common positive step between consecutive distinct frame numbers
    (sorted ascending), rounded to 9 decimals (1 if there is only one frame)."""
    frames = rows.frames
    new = np.r_[True, frames[1:] != frames[:-1]]
    distinct = frames[new]
    if distinct.size <= 1:
        return 1.0
    steps, counts = np.unique(np.round(np.diff(distinct), 9), return_counts=True)
    stride = float(steps[np.argmax(counts)])   # ties: the smallest step
    if stride < FRAME_RESOLUTION:
        j = int(np.nonzero(new)[0][int(np.argmin(np.diff(distinct)) + 1)])
        raise StvizError(f"{name}: line {rows.lines[j]}: individual {ids[codes[j]]}: frame numbers "
                         f"{fmt_num(frames[j - 1])} and {fmt_num(frames[j])} differ by less than "
                         f"{FRAME_RESOLUTION:g}; frame numbers must be at least that far apart")
    return stride


def _snap(frames, stride=None):
    """Lattice of (M,) frame numbers sorted ascending with step `stride` (default:
    the most common positive step between consecutive distinct frame numbers,
    rounded to 9 decimals; 1 if there is only one).

    Returns (stride, offset, k, shift): the lattice step, its offset (first
    frame mod stride), (M,) int lattice index k of each frame (nearest point
    k * stride + offset) and (M,) distance moved.
    """
    if stride is None:
        distinct = np.unique(frames)
        stride = 1.0
        if distinct.size > 1:
            steps, counts = np.unique(np.round(np.diff(distinct), 9), return_counts=True)
            stride = float(steps[np.argmax(counts)])
        if not stride >= FRAME_RESOLUTION or not (np.abs(frames) <= MAX_FRAME).all():
            raise StvizError(f"frame numbers {fmt_num(distinct[0])}..{fmt_num(distinct[-1])} "
                             f"beyond +-{MAX_FRAME:g} or less than {FRAME_RESOLUTION:g} apart")
    offset = float(frames[0] % stride)
    k = frames - offset
    k /= stride
    k += 0.5
    np.floor(k, out=k)
    shift = k * stride
    shift += offset
    shift -= frames
    np.abs(shift, out=shift)
    return stride, offset, k.astype(np.int64), shift


def _check_duplicates(rows, index, codes, ids, stride, name):
    """Two rows of one individual on one frame index (as written, or after snapping)."""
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
        raise StvizError(f"{name}: duplicate rows for individual {agent} at frame {fmt_num(fa)} "
                         f"(lines {rows.lines[a]} and {rows.lines[b]})")
    raise StvizError(f"{name}: individual {agent}: frames {fmt_num(fa)} (line {rows.lines[a]}) and "
                     f"{fmt_num(fb)} (line {rows.lines[b]}) snap to the same frame on the "
                     f"stride-{fmt_num(stride)} lattice (duplicate rows)")


def is_number(text) -> bool:
    return NUMBER_RE.fullmatch(text) is not None


def as_num(v):
    """A float as int when it is integral (for meta and messages)."""
    v = float(v)
    return int(v) if math.isfinite(v) and abs(v) < 2 ** 53 and v == int(v) else v


def fmt_num(v) -> str:
    v = as_num(v)
    return str(v) if isinstance(v, int) else repr(v)



def with_id_fallback(read, blocks, name, max_rows):
    """read(blocks, name, max_rows, mode): ids as numbers first ('number'); a file
    that turns out to mix them with names is read again, ids as written ('text')."""
    try:
        return read(blocks, name, max_rows, "number")
    except MixedIds:
        return read(blocks, name, max_rows, "text")
