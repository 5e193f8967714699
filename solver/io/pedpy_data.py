"""PedPy's TrajectoryData <-> Motion, shared by the readers that go through PedPy.

:func:`load_with_pedpy` calls one of PedPy's loaders, turns whatever it
raises on bad input into one StvizError line naming the file and the cause,
and re-issues PedPy's log warnings as Python warnings naming the file.
:func:`motion_from_trajectory_data` converts the (id, frame, x, y) rows with
the rules of the other readers: frame numbers divided by their stride, ids in
order of first appearance (by frame, then id), duplicate rows and NaN refused,
gaps an error naming individual and frames unless ``interpolate``.

PedPy (and pandas, shapely, h5py) come with the ``interop`` extra and are
imported only when such a file is read.
"""
from __future__ import annotations

import logging
import math
import re
import sqlite3
import warnings
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..motion import Motion
from .files import check_readable
from ..validate import MAX_COORD, MAX_FRAME, check_fps
from .rows import (_MAX_CELLS, _MAX_FRAMES, SnapWarning, _snap, as_num, fill_run_gaps, fmt_num,
                   place_rows, run_extents)

#: How to get the optional dependencies (pedpy, h5py, usd-core).
INTEROP_HINT = "pip install -e '.[interop]'"


class PedPyWarning(UserWarning):
    """PedPy logged a warning while reading a file (e.g. on resampling Vadere steps)."""


def import_pedpy(name, what):
    try:
        import pedpy
    except ImportError:
        raise StvizError(f"{name}: {what} needs PedPy, which is not installed ({INTEROP_HINT})") from None
    return pedpy


def one_line(exc, name) -> str:
    """An exception's message as one line, without PedPy's repeated file name and advice."""
    text = " ".join(str(exc).split())
    if isinstance(exc, KeyError):
        text = f"missing {text}"
    for form in {str(Path(name).resolve()), str(name)}:
        text = text.replace(form, "the file")
    text = re.sub(r"\s*Please check your (trajectory )?file[^.]*\.?", "", text)
    text = re.sub(r"\s*Original error:", ";", text)
    if "ufunc 'points'" in text:          # TrajectoryData could not make its shapely points
        text = "x or y values that are not numbers (or are missing)"
    return text.strip() or type(exc).__name__


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def load_with_pedpy(path, what, load):
    """``load()`` (a PedPy loader bound to ``path``) -> its TrajectoryData.

    Raises StvizError ``"<path>: cannot read <what> file: <cause>"`` for what
    PedPy, pandas, sqlite3, h5py or the file system raise on bad input.
    """
    name = str(path)
    check_readable(path, "trajectory file")
    pedpy = import_pedpy(name, f"reading a {what} file")
    logger = logging.getLogger("pedpy")
    handler = _Collect()
    logger.addHandler(handler)
    propagate, logger.propagate = logger.propagate, False
    try:
        traj = load()
    except (pedpy.PedPyError, ValueError, KeyError, TypeError, IndexError, AttributeError,
            OSError, sqlite3.Error) as exc:               # pandas' errors are ValueErrors
        raise StvizError(f"{name}: cannot read {what} file: {one_line(exc, name)}") from exc
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate
    for msg in handler.messages:
        warnings.warn(f"{name}: PedPy: {' '.join(msg.split())}", PedPyWarning, stacklevel=3)
    return traj


#: Largest |id| of the formats with integer ids (float64 holds integers exactly up to 2**53).
MAX_ID = float(2 ** 53)


def check_columns(name, frames, ids, xy):
    """Refuse frame numbers beyond +-MAX_FRAME, ids beyond +-MAX_ID and positions
    beyond +-MAX_COORD metres (the text readers' bounds), naming the row
    (1-based, in the order given); NaN is left for motion_from_trajectory_data."""
    for what, v, bound in (("frame number", frames, MAX_FRAME), ("id", ids, MAX_ID)):
        far = np.abs(v) > bound
        if far.any():
            r = int(np.argmax(far))
            raise StvizError(f"{name}: {what} {fmt_num(v[r])} beyond +-{bound:g} (row {r + 1}: "
                             f"id {fmt_num(ids[r])}, frame {fmt_num(frames[r])})")
    far = (np.abs(xy) > MAX_COORD).any(axis=1)
    if far.any():
        r = int(np.argmax(far))
        raise StvizError(f"{name}: row {r + 1}: individual {fmt_num(ids[r])} frame {fmt_num(frames[r])}: "
                         f"position ({fmt_num(xy[r, 0])}, {fmt_num(xy[r, 1])}) beyond "
                         f"+-{MAX_COORD:g} m (coordinates must be metres)")


def motion_from_trajectory_data(traj, name, fmt, *, fps=None, interpolate=False, meta=None,
                                time_based=False) -> Motion:
    """A Motion from PedPy TrajectoryData (columns id, frame, x, y; frame_rate).

    ``fps`` given must agree with the file's frame rate.  Frame numbers are
    divided by their stride (the most common step), so Motion.fps =
    frame_rate / stride and row i is frame number (frame0 + i) * stride +
    frame_offset.  ``time_based``: the loader made frames from a time column
    (frame = round(t * fps), fps = round(1 / mean time step)), which a
    duplicate-row error then explains.
    """
    file_fps = check_fps(traj.frame_rate, f"{name}: fps")
    if fps is not None:
        fps = check_fps(fps, f"{name}: fps")
        if not math.isclose(fps, file_fps, rel_tol=1e-9):
            raise StvizError(f"{name}: fps={fmt_num(fps)} given, but the file says "
                             f"{fmt_num(file_fps)} frames per second")
    data = traj.data
    try:
        frames = data["frame"].to_numpy(dtype=np.float64)
        ids_raw = data["id"].to_numpy(dtype=np.float64)
        xy = data[["x", "y"]].to_numpy(dtype=np.float64)
    except (KeyError, TypeError, ValueError) as exc:
        raise StvizError(f"{name}: {fmt} data lacks numeric id, frame, x, y ({one_line(exc, name)})") from exc
    return motion_from_columns(ids_raw, frames, xy, file_fps, name, fmt, interpolate=interpolate,
                               meta=meta, time_based=time_based)


def motion_from_columns(ids_raw, frames, xy, file_fps, name, fmt, *, interpolate=False, meta=None,
                        time_based=False) -> Motion:
    """A Motion from (M,) integral ids and frame numbers and (M, 2) positions at
    ``file_fps`` frames per second (see :func:`motion_from_trajectory_data`)."""
    if not len(frames):
        raise StvizError(f"{name}: no trajectory rows")
    for what, v in (("frame", frames), ("id", ids_raw)):
        bad = ~np.isfinite(v) | (v != np.round(v))
        if bad.any():
            r = int(np.argmax(bad))
            raise StvizError(f"{name}: {what} {fmt_num(v[r])} is not an integer (row {r + 1}: "
                             f"id {fmt_num(ids_raw[r])}, frame {fmt_num(frames[r])})")
    order = np.lexsort((ids_raw, frames))
    frames, ids_raw, xy = frames[order], np.asarray(ids_raw)[order].astype(np.int64), xy[order]
    bad = ~np.isfinite(xy).all(axis=1)
    if bad.any():
        r = int(np.argmax(bad))
        raise StvizError(f"{name}: individual {ids_raw[r]} frame {fmt_num(frames[r])}: "
                         f"{'NaN' if np.isnan(xy[r]).any() else 'infinite'} position")
    uniq, first, inverse = np.unique(ids_raw, return_index=True, return_inverse=True)
    by_first = np.argsort(first)
    ids = [int(a) for a in uniq[by_first]]                 # order of first appearance
    rank = np.empty(len(uniq), np.int64)
    rank[by_first] = np.arange(len(uniq))
    codes = rank[inverse.ravel()]

    try:
        stride, offset, k, shift = _snap(frames)
    except StvizError as exc:
        raise StvizError(f"{name}: {exc}") from None
    k_min = int(k.min())
    index = k - k_min
    n_frames, n_agents = int(index.max()) + 1, len(ids)
    starts, lengths, count = run_extents(index, codes, n_agents)
    if n_frames > _MAX_FRAMES or int(lengths.sum()) > _MAX_CELLS:
        raise StvizError(f"{name}: {n_frames} frames, runs of {int(lengths.sum())} samples "
                         f"(at most {_MAX_FRAMES} frames, {_MAX_CELLS} samples); too large")
    key = np.sort(index * n_agents + codes)
    same = key[1:] == key[:-1]
    if same.any():
        f, n = divmod(int(key[1:][same][0]), n_agents)
        why = (f" (PedPy made frames from the time column at {fmt_num(file_fps)} fps, the "
               f"rounded inverse of the mean time step, which gaps or uneven steps make wrong)"
               if time_based else "")
        raise StvizError(f"{name}: duplicate rows for individual {ids[n]} at frame "
                         f"{fmt_num((k_min + f) * stride + offset)}{why}")
    moved = shift > 1e-9 * stride
    if moved.any():
        warnings.warn(f"{name}: {int(moved.sum())} rows moved onto the stride-{fmt_num(stride)} "
                      f"frame lattice (largest move {fmt_num(float(shift.max()))} frames)",
                      SnapWarning, stacklevel=3)
    frame0 = int(math.floor(frames[0] / stride + 0.5))
    frame_offset = as_num(k_min * stride + offset - frame0 * stride)
    offsets, runs = place_rows(index, codes, xy, starts, lengths)
    filled = fill_run_gaps(starts, offsets, runs, count, ids, interpolate,
                           lambda i: fmt_num((frame0 + i) * stride + frame_offset), name)
    out = {"format": fmt, "stride": as_num(stride), "frame_offset": frame_offset,
           "snap": {"stride": as_num(stride), "max_shift": as_num(float(shift.max())),
                    "rows_moved": int(moved.sum())},
           "interpolated": filled, "file_fps": as_num(file_fps)}
    out.update(meta or {})
    return Motion.from_runs(ids, starts, runs, file_fps / stride, frame0, name, out,
                            offsets=offsets, n_frames=n_frames)


def integer_ids(motion):
    """(ids, names): the motion's ids when all are integers (names None), else
    1..N in N order with the original ids as names, for formats whose id
    column holds integers."""
    if all(isinstance(a, (int, np.integer)) and not isinstance(a, bool) for a in motion.ids):
        return [int(a) for a in motion.ids], None
    return list(range(1, motion.n_agents + 1)), [str(a) for a in motion.ids]


def trajectory_data(motion, ids=None):
    """PedPy TrajectoryData of ``motion``: one row per present (frame, individual),
    frame = frame0 + row index, id = ``ids`` (default :func:`integer_ids`)."""
    pedpy = import_pedpy(motion.source or "motion", "PedPy's measures")
    import pandas as pd
    ids = integer_ids(motion)[0] if ids is None else ids
    f_idx, n_idx, xy = motion.samples_by_frame()                # runs: memory follows the samples
    df = pd.DataFrame({"id": np.asarray(ids, dtype=np.int64)[n_idx],
                       "frame": (f_idx + motion.frame0).astype(np.int64),
                       "x": xy[:, 0], "y": xy[:, 1]})
    return pedpy.TrajectoryData(data=df, frame_rate=motion.fps)
