"""JuPedSim's trajectory output: the SQLite database written by
``jupedsim.SqliteTrajectoryWriter``."""
from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..motion import Motion
from ..validate import MAX_COORD, MAX_FRAME, show
from .files import SQLITE_MAGIC, check_readable, current_limits, peek
from .rows import _MAX_CELLS, check_fps, codes_of, fill_gaps

_DEFAULT = object()


#: Table and columns read_jupedsim needs (JuPedSim's SqliteTrajectoryWriter
#: also writes ori_x, ori_y and the tables metadata, geometry, frame_data).
JUPEDSIM_TABLE = "trajectory_data"
JUPEDSIM_COLUMNS = ("frame", "id", "pos_x", "pos_y")


def read_jupedsim(path, fps=None, interpolate=False, *, max_rows=_DEFAULT, progress=_DEFAULT) -> Motion:
    """Read JuPedSim's trajectory output (SQLite) into a :class:`Motion`.

    The file is the database ``jupedsim.SqliteTrajectoryWriter`` writes
    (database version 2 in JuPedSim 1.x): table
    ``trajectory_data(frame INTEGER, id INTEGER, pos_x REAL, pos_y REAL,
    ori_x REAL, ori_y REAL)``, one row per agent per written frame, and table
    ``metadata(key TEXT, value TEXT)`` with ``fps`` (written frames per second,
    i.e. ``1 / (dt * every_nth_frame)``) and ``version``.  Only ``frame``,
    ``id``, ``pos_x`` and ``pos_y`` are read; the database is opened read-only
    and nothing is written to it.

    Parameters
    ----------
    path : str or path-like
    fps : float, optional
        Overrides the ``fps`` in the file's metadata (required when the file
        has none).
    interpolate : bool
        Fill gaps in an individual's presence linearly instead of raising
        (JuPedSim itself never writes gaps: an agent is present from the frame
        it is added until it is removed).
    max_rows : int or None
        Refuse more rows than this (default: files.MAX_ROWS or what
        files.read_limits set; None: no limit).  At most max_rows + 1 rows are
        fetched, in batches, and a query that runs SQLITE_STEPS_PER_ROW virtual
        machine steps per allowed row without finishing (a view that never
        ends, or never yields) is stopped: a hostile database costs no more
        than the limit.
    progress : callable or None
        ``progress(name, rows fetched, None, 'rows')`` after each batch.

    Returns
    -------
    Motion
        ``positions`` (F, N, 2) float64 in metres, NaN where absent, row ``i``
        is JuPedSim frame ``frame0 + i`` (frame0 = first frame with a row);
        ``ids`` are JuPedSim's integer agent ids in order of first appearance
        (by frame, then id); ``meta`` holds ``format='jupedsim'``, ``stride=1``,
        ``frame_offset=0``, ``snap``, ``interpolated`` and ``jupedsim`` =
        ``{'version', 'fps', 'geometry_wkt'}`` as found in the file (None when
        absent).

    Raises
    ------
    StvizError
        Naming the file: not an SQLite database, no ``trajectory_data`` table
        or a missing column, no rows, non-numeric or non-integral frame
        numbers or ids, NaN/infinite positions, duplicate (frame, id) rows,
        gaps (unless ``interpolate``), no usable fps.
    """
    name = str(path)
    lim = current_limits()
    max_rows = lim.max_rows if max_rows is _DEFAULT else max_rows
    progress = lim.progress if progress is _DEFAULT else progress
    check_readable(path, "trajectory file")
    if fps is not None:
        fps = check_fps(fps, name)
    if peek(path, name, len(SQLITE_MAGIC)) != SQLITE_MAGIC:
        raise StvizError(f"{name}: not a JuPedSim trajectory file (not an SQLite database; "
                         f"JuPedSim's SqliteTrajectoryWriter output starts with {SQLITE_MAGIC!r})")
    try:
        uri = Path(path).resolve().as_uri() + "?mode=ro"
        con = sqlite3.connect(uri, uri=True)
    except (sqlite3.Error, OSError, ValueError) as exc:
        raise StvizError(f"{name}: cannot open SQLite database: {exc}") from exc
    budget = _StepBudget(max_rows)
    con.set_progress_handler(budget, _STEP_CALLBACK)
    try:
        data, info = _jupedsim_query(con, name, max_rows, progress)
    except sqlite3.Error as exc:
        if budget.spent:
            raise StvizError(f"{name}: the SQLite query ran {budget.limit} steps without "
                             f"finishing (a view that never ends?); the limit follows max_rows "
                             f"(--max-rows)") from None
        raise StvizError(f"{name}: cannot read SQLite database: {exc}") from exc
    finally:
        con.close()

    if fps is None:
        if info["fps"] is None:
            raise StvizError(f"{name}: JuPedSim file has no fps in its metadata table; pass fps")
        fps = check_fps(info["fps"], name)

    frames, ids_raw, xy = _jupedsim_arrays(data, name)
    ids, codes = codes_of(ids_raw)
    bad = ~(np.abs(xy) <= MAX_COORD).all(axis=1)
    if bad.any():
        r = int(np.argmax(bad))
        what = ("NaN" if np.isnan(xy[r]).any() else "infinite") + " position" \
            if not np.isfinite(xy[r]).all() else f"position beyond +-{MAX_COORD:g} m"
        raise StvizError(f"{name}: agent {ids_raw[r]} frame {frames[r]}: {what} "
                         f"({show(xy[r, 0])}, {show(xy[r, 1])})")
    frame0 = int(frames[0])                 # rows are sorted by (frame, id)
    index = frames - frame0
    n_frames = int(index[-1]) + 1
    n_agents = len(ids)
    if n_frames * n_agents > _MAX_CELLS:
        raise StvizError(f"{name}: frames {frame0}..{int(frames[-1])} give {n_frames} frames x "
                         f"{n_agents} individuals; too large")
    key = index * n_agents + codes
    same = key[1:] == key[:-1]
    if same.any():
        r = int(np.argmax(same))
        raise StvizError(f"{name}: duplicate rows for agent {ids_raw[r]} at frame {frames[r]} "
                         f"in table {JUPEDSIM_TABLE}")

    positions = np.full((n_frames, n_agents, 2), np.nan)
    positions[index, codes] = xy
    filled = fill_gaps(positions, ids, interpolate, lambda i: str(frame0 + int(i)), name)
    meta = {"format": "jupedsim", "stride": 1, "frame_offset": 0,
            "snap": {"stride": 1, "max_shift": 0, "rows_moved": 0}, "interpolated": filled,
            "jupedsim": {"version": info["version"], "fps": info["fps"],
                         "geometry_wkt": info["geometry_wkt"]}}
    return Motion(positions, ids, fps, frame0, name, meta)


def _jupedsim_query(con, name, max_rows=None, progress=None):
    """Rows (frame, id, pos_x, pos_y) as an (M, 4) object array in table order,
    at most max_rows of them; and the metadata found."""
    tables = {str(r[0]).lower(): str(r[0]) for r in
              con.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view') LIMIT 10000")}
    if JUPEDSIM_TABLE not in tables:
        have = ", ".join(sorted(tables.values())) or "none"
        raise StvizError(f"{name}: not a JuPedSim trajectory file: no table {JUPEDSIM_TABLE} "
                         f"(tables: {have})")
    cols = {str(r[1]).lower() for r in con.execute(f"PRAGMA table_info({JUPEDSIM_TABLE})")}
    missing = [c for c in JUPEDSIM_COLUMNS if c not in cols]
    if missing:
        raise StvizError(f"{name}: not a JuPedSim trajectory file: table {JUPEDSIM_TABLE} lacks "
                         f"column(s) {', '.join(missing)} (need {', '.join(JUPEDSIM_COLUMNS)})")
    info = {"version": None, "fps": None, "geometry_wkt": None}
    if "metadata" in tables:
        mcols = {str(r[1]).lower() for r in con.execute("PRAGMA table_info(metadata)")}
        if {"key", "value"} <= mcols:
            meta = {str(k): v for k, v in con.execute("SELECT key, value FROM metadata LIMIT 1000")}
            if meta.get("fps") is not None:
                try:
                    info["fps"] = float(meta["fps"])
                except (TypeError, ValueError, OverflowError):
                    raise StvizError(f"{name}: metadata fps {show(meta['fps'])} is not a number") from None
            info["version"] = meta.get("version")
    if "geometry" in tables:
        gcols = {str(r[1]).lower() for r in con.execute("PRAGMA table_info(geometry)")}
        if "wkt" in gcols:
            row = con.execute("SELECT wkt FROM geometry LIMIT 1").fetchone()
            info["geometry_wkt"] = None if row is None else str(row[0])
    limit = -1 if max_rows is None else max_rows + 1
    cur = con.execute(f"SELECT frame, id, pos_x, pos_y FROM {JUPEDSIM_TABLE} LIMIT ?", (limit,))
    parts, n = [], 0
    while True:
        batch = cur.fetchmany(_BATCH)
        if not batch:
            break
        part = np.empty((len(batch), 4), object)
        part[:] = batch
        parts.append(part)
        n += len(batch)
        if max_rows is not None and n > max_rows:
            raise StvizError(f"{name}: table {JUPEDSIM_TABLE} has more than {max_rows} rows; the "
                             f"limit guards against runaway files: pass max_rows= to read_motion, "
                             f"or --max-rows N (0: no limit) on the command line")
        if progress is not None:
            progress(name, n, None, "rows")
    if not n:
        raise StvizError(f"{name}: table {JUPEDSIM_TABLE} has no rows (no trajectories)")
    return np.concatenate(parts), info


#: Rows fetched per batch; SQLite progress-handler period (VM steps) and the
#: steps a query may take per allowed row (plus a floor for small limits).
_BATCH = 100_000
_STEP_CALLBACK = 10_000
SQLITE_STEPS_PER_ROW = 1_000


class _StepBudget:
    """SQLite progress handler: stop a query after its budget of VM steps."""

    def __init__(self, max_rows):
        self.limit = None if max_rows is None else SQLITE_STEPS_PER_ROW * (max_rows + 1000)
        self.steps = 0
        self.spent = False

    def __call__(self):
        self.steps += _STEP_CALLBACK
        if self.limit is not None and self.steps > self.limit:
            self.spent = True
            return 1
        return 0


def _jupedsim_arrays(rows, name):
    """(M,) int frames, M int ids, (M, 2) float positions from (M, 4) query rows,
    sorted by (frame, id)."""
    try:
        data = rows.astype(np.float64)
    except (TypeError, ValueError, OverflowError):
        data = None
    if data is None or np.isnan(data[:, :2]).any():
        for r in rows:                      # name the offending row
            for col, v in zip(JUPEDSIM_COLUMNS, r):
                try:
                    ok = not math.isnan(float(v))
                except (TypeError, ValueError, OverflowError):
                    ok = False
                if not ok and (data is None or col in ("frame", "id")):
                    raise StvizError(f"{name}: {JUPEDSIM_TABLE} row (frame {show(r[0])}, id {show(r[1])}): "
                                     f"{col} {show(v)} is not a number")
        raise StvizError(f"{name}: {JUPEDSIM_TABLE} holds values that are not numbers")
    for c, col in enumerate(JUPEDSIM_COLUMNS[:2]):
        v = data[:, c]
        off = ~(np.abs(v) <= MAX_FRAME) | (v != np.round(v))
        if off.any():
            r = int(np.argmax(off))
            whole = np.isfinite(v[r]) and v[r] == np.round(v[r])
            what = f"is beyond +-{MAX_FRAME:g}" if whole else "is not an integer"
            raise StvizError(f"{name}: {JUPEDSIM_TABLE} row (frame {show(rows[r][0])}, id "
                             f"{show(rows[r][1])}): {col} {what}")
    data = data[np.lexsort((data[:, 1], data[:, 0]))]
    frames = data[:, 0].astype(np.int64)
    ids = data[:, 1].astype(np.int64).tolist()
    return frames, ids, data[:, 2:4].copy()
