"""JuPedSim trajectory files (SQLite, database version 2, as
``jupedsim.SqliteTrajectoryWriter`` writes them): read in the layout PedPy's
``load_trajectory_from_jupedsim_sqlite`` reads, bounded (:func:`read_jupedsim`),
and written in the same layout.

Tables: ``trajectory_data(frame, id, pos_x, pos_y, ori_x, ori_y)`` (one row
per individual per written frame), ``metadata(key, value)`` with ``version`` = 2,
``fps`` and the bounds ``xmin..ymax``, ``geometry(hash, wkt)`` (the walkable
area) and ``frame_data(frame, geometry_hash)`` (one row per frame; JuPedSim's
own ``Recording`` counts frames from it).
"""
from __future__ import annotations

import re
import sqlite3
import types
import zlib
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..validate import MAX_FRAME, show
from .files import atomic_path, check_output, check_readable, progress_chunks, sqlite_unchanged
from .reading import SQLITE_MAGIC, current_limits, peek
from .heading import run_headings
from .pedpy_data import check_columns, import_pedpy, integer_ids, motion_from_trajectory_data
from .walkable import bounding_box, walkable_wkt as default_walkable

FORMAT = "jupedsim"
DATABASE_VERSION = 2

#: JuPedSim 1.x's tables (SqliteTrajectoryWriter.begin_writing)
SCHEMA = (
    "CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL, "
    "pos_x REAL NOT NULL, pos_y REAL NOT NULL, ori_x REAL NOT NULL, ori_y REAL NOT NULL)",
    "CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE geometry(hash INTEGER NOT NULL, wkt TEXT NOT NULL)",
    "CREATE UNIQUE INDEX geometry_hash on geometry(hash)",
    "CREATE TABLE frame_data(frame INTEGER NOT NULL, geometry_hash INTEGER NOT NULL)",
)
#: built after the rows are in (faster than keeping it up row by row)
INDEX = "CREATE INDEX frame_id_idx ON trajectory_data(frame, id)"


def looks_like(head: bytes, name: str) -> bool:
    return head.startswith(SQLITE_MAGIC)


def read_jupedsim(path, fps=None, interpolate=False):
    """Read a JuPedSim trajectory file into a Motion.

    ``fps`` given must agree with the file's metadata.  ids are JuPedSim's
    own ids in order of first appearance (by frame, then id); row i is
    frame number (frame0 + i) * stride + frame_offset (stride 1 for JuPedSim's
    own output); ``meta['jupedsim']`` = ``{'fps', 'geometry_wkt'}`` (the
    walkable area, None when the file has none).  A ``stviz_frame0`` in the
    metadata (our own export, :func:`write_jupedsim`) is added to the frame
    column, so frame numbers survive a round trip.

    The layout is PedPy's (``load_trajectory_from_jupedsim_sqlite``: the
    columns frame, id, pos_x, pos_y and metadata fps), read here on one
    read-only connection within bounds (:func:`check_bounded`): the tables
    must be tables (not views: a view's columns can be any query), the
    metadata ``version`` one of :data:`SUPPORTED_VERSIONS`, at most max_rows
    rows (reading.read_limits), every query within a budget of SQLite VM steps
    and every value within :data:`MAX_VALUE_BYTES`.
    """
    name = str(path)
    check_readable(path, "trajectory file")
    if peek(path, name, len(SQLITE_MAGIC)) != SQLITE_MAGIC:
        raise StvizError(f"{name}: not a JuPedSim trajectory file (not an SQLite database; "
                         f"JuPedSim's SqliteTrajectoryWriter output starts with {SQLITE_MAGIC!r})")
    import_pedpy(name, "reading a JuPedSim file")
    with sqlite_unchanged(path, name) as db:       # reading never changes the file (its -wal)
        # a private copy (WAL mode, a hot journal) may need SQLite's recovery,
        # which writes; the original is opened read-only
        data, meta, wkt = _read_database(db, name, private=Path(db) != Path(path))
    traj = types.SimpleNamespace(data=data, frame_rate=meta["fps"])
    return motion_from_trajectory_data(
        traj, name, FORMAT, fps=fps, interpolate=interpolate,
        meta={"jupedsim": {"fps": meta["fps"], "geometry_wkt": wkt}})


def _read_database(path, name, private=False):
    """(DataFrame frame, id, x, y; metadata; walkable WKT or None) of the database at
    ``path`` (``name`` in messages), on one read-only connection within the bounds."""
    con = _connect(path, name, private)
    lim = current_limits()
    budget = _StepBudget(lim.max_rows)
    try:
        if lim.max_rows is not None:
            con.set_progress_handler(budget, _STEP_CALLBACK)
        con.setlimit(sqlite3.SQLITE_LIMIT_LENGTH, MAX_VALUE_BYTES)
        con.setlimit(sqlite3.SQLITE_LIMIT_ATTACHED, 0)
        have = _check_tables(con, name)
        meta = _metadata(con, name)
        if lim.max_rows is not None:
            check_bounded(con, name)
        data = _trajectory_rows(con, name, meta["stviz_frame0"])
        wkt = _geometry(con, budget) if "geometry" in have else None
    except sqlite3.Error as exc:
        if budget.spent:
            raise StvizError(f"{name}: an SQLite query ran {budget.limit} steps without finishing; "
                             f"the limit follows max_rows (--max-rows)") from None
        if isinstance(exc, sqlite3.DataError) or "too big" in str(exc):
            raise _bad(name, f"a value is larger than {MAX_VALUE_BYTES} bytes (SQLite: "
                             f"{exc})") from None
        raise StvizError(f"{name}: cannot read JuPedSim file: {' '.join(str(exc).split())}") from None
    finally:
        con.close()
    return data, meta, wkt


#: metadata versions read (JuPedSim 1.x writes 2; PedPy reads 1 and 2).
SUPPORTED_VERSIONS = (1, 2)
#: Largest value (bytes of a text or blob) the reader accepts in any cell.
MAX_VALUE_BYTES = 16 << 20
#: Tables read; each must be a table (sqlite_master type 'table'), not a view.
_TABLES = ("trajectory_data", "metadata", "geometry")


def _connect(path, name, private=False):
    """A read-only connection to the database file (read-write to a private copy)."""
    try:
        return sqlite3.connect(Path(path).resolve().as_uri() + ("" if private else "?mode=ro"),
                               uri=True)
    except (sqlite3.Error, OSError, ValueError) as exc:
        raise StvizError(f"{name}: cannot read JuPedSim file: {exc}") from None


def _bad(name, what):
    return StvizError(f"{name}: cannot read JuPedSim file: {what}")


def _check_tables(con, name):
    """The names of the tables read that the file has; refuses views, virtual
    tables and computed (generated) columns, whose reading can cost anything."""
    kinds = {}
    for kind, tname, sql in con.execute(
            "SELECT type, name, sql FROM sqlite_master WHERE type IN ('table', 'view') "
            "AND lower(name) IN (?, ?, ?)", _TABLES):
        tname = str(tname).lower()
        if kind == "view":
            raise _bad(name, f"{tname!r} is a view, not a table (JuPedSim writes tables; a "
                             f"view's columns can be any query)")
        if isinstance(sql, str) and re.match(r"\s*create\s+virtual\b", sql, re.IGNORECASE):
            raise _bad(name, f"{tname!r} is a virtual table, not a table")
        kinds[tname] = kind
    if "trajectory_data" not in kinds:
        raise _bad(name, "it does not contain a 'trajectory_data' table")
    if "metadata" not in kinds:
        raise _bad(name, "it does not contain a 'metadata' table")
    cols = {}
    for row in con.execute("PRAGMA table_xinfo(trajectory_data)"):
        cols[str(row[1]).lower()] = row[6]
    missing = [c for c in ("frame", "id", "pos_x", "pos_y") if c not in cols]
    if missing:
        raise _bad(name, f"the 'trajectory_data' table lacks the column(s) {', '.join(missing)}")
    computed = [c for c in ("frame", "id", "pos_x", "pos_y") if cols[c] not in (0, 1)]
    if computed:
        raise _bad(name, f"the 'trajectory_data' column(s) {', '.join(computed)} are computed "
                         f"(generated columns), not stored")
    return set(kinds)


def _metadata(con, name):
    """{'fps', 'version', 'stviz_frame0'} from the metadata table, checked."""
    rows = con.execute("SELECT key, value FROM metadata WHERE key IN "
                       "('fps', 'version', 'stviz_frame0') LIMIT 100").fetchall()
    values = {}
    for key, value in rows:
        if key in values:
            raise _bad(name, f"metadata has more than one {key!r}")
        values[key] = value
    if "version" in values:
        v = _integer(values["version"])
        if v not in SUPPORTED_VERSIONS:
            raise _bad(name, f"unsupported JuPedSim database version {show(values['version'])} "
                             f"(metadata 'version'; supported: "
                             f"{', '.join(map(str, SUPPORTED_VERSIONS))})")
    if values.get("fps") is None:
        raise _bad(name, "the metadata does not include a frame rate ('fps')")
    fps = values["fps"]
    if isinstance(fps, bytes) or isinstance(fps, str) and len(fps) > 100:
        raise _bad(name, f"metadata fps {show(fps)} is not a number")
    try:
        fps = float(fps)
    except (TypeError, ValueError) as exc:
        raise _bad(name, f"metadata fps: {exc}") from None
    frame0 = 0
    if "stviz_frame0" in values:
        frame0 = _integer(values["stviz_frame0"])
        if frame0 is None or abs(frame0) > MAX_FRAME:
            raise _bad(name, f"metadata stviz_frame0 {show(values['stviz_frame0'])} is not an "
                             f"integer within +-{MAX_FRAME:g}")
    return {"fps": fps, "stviz_frame0": frame0}


def _integer(value):
    """An int from an SQLite value (an integer, or text of one of at most 20 digits), else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return int(value) if value.is_integer() else None
    if isinstance(value, str) and len(value.strip()) <= 20:
        try:
            return int(value.strip())
        except ValueError:
            return None
    return None


def _trajectory_rows(con, name, frame0):
    """DataFrame frame, id, x, y (float64) of trajectory_data (within max_rows: check_bounded),
    frame shifted by the metadata's stviz_frame0."""
    import pandas as pd
    cur = con.execute("SELECT frame, id, pos_x, pos_y FROM trajectory_data")
    cols = ([], [], [], [])
    progress = current_limits().progress
    n = 0
    while True:
        block = cur.fetchmany(_FETCH_ROWS)
        if not block:
            break
        try:
            arr = np.array(block, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            arr = None
        if arr is None or arr.shape != (len(block), 4) or np.isnan(arr).any():   # NULL: NaN
            for r, row in enumerate(block):
                for col, v in zip(("frame", "id", "pos_x", "pos_y"), row):
                    if not (isinstance(v, (int, float)) and not isinstance(v, bool)):
                        if v is None:
                            what = "is missing (NULL)"
                        else:
                            what = f"is {show(v)}, not a number"
                        raise _bad(name, f"trajectory_data row {n + r + 1}: {col} {what}")
        for c in range(4):
            cols[c].append(arr[:, c])
        n += len(block)
        if progress is not None:
            progress(name, n, None, "rows")
    if not n:
        raise _bad(name, "the file seems to be empty (no rows in 'trajectory_data')")
    frame, ids, x, y = (np.concatenate(c) for c in cols)
    if frame0:
        frame += frame0
    check_columns(name, frame, ids, np.column_stack([x, y]))
    return pd.DataFrame({"frame": frame, "id": ids, "x": x, "y": y})


#: Rows fetched from SQLite at a time.
_FETCH_ROWS = 65536
#: Most geometry rows read (their union is the walkable area).
MAX_GEOMETRIES = 1000


def _geometry(con, budget):
    """The union of the geometry table's WKT polygons (PedPy's version-2 rule), or
    None when it has none or they are not polygons."""
    import shapely
    try:
        texts = [r[0] for r in con.execute("SELECT wkt FROM geometry LIMIT ?", (MAX_GEOMETRIES,))]
    except sqlite3.OperationalError:
        if budget.spent:
            raise
        return None                                        # e.g. no wkt column
    try:
        geoms = [shapely.from_wkt(t) for t in texts if isinstance(t, str)]
        if not geoms:
            return None
        area = shapely.union_all(geoms)
    except (shapely.errors.GEOSException, ValueError, TypeError):
        return None
    if area.is_empty or area.geom_type not in ("Polygon", "MultiPolygon"):
        return None
    return area.wkt


#: Tables the reader reads, and how many rows each may have (None:
#: reading.read_limits' max_rows).
_READ_TABLES = {"trajectory_data": None, "metadata": 100_000, "geometry": 100_000}
#: SQLite progress-handler period (VM steps), and the steps the reader's
#: queries may take per allowed row (plus a floor for small limits).
_STEP_CALLBACK = 10_000
SQLITE_STEPS_PER_ROW = 1_000


class _StepBudget:
    """SQLite progress handler: stop a query after its budget of VM steps."""

    def __init__(self, max_rows):
        self.limit = SQLITE_STEPS_PER_ROW * ((max_rows or 0) + 1000)
        self.steps = 0
        self.spent = False

    def __call__(self):
        self.steps += _STEP_CALLBACK
        if self.steps > self.limit:
            self.spent = True
            return 1
        return 0


def check_bounded(con, name):
    """Before the tables are read: count each table's rows with LIMIT max_rows + 1
    (reading.read_limits) and check the frame numbers and ids, on the reader's
    connection (read-only, its queries within a budget of VM steps)."""
    lim = current_limits()
    have = {str(r[0]).lower() for r in con.execute(
        "SELECT name FROM sqlite_master WHERE type = 'table' LIMIT 10000")}
    for table, cap in _READ_TABLES.items():
        if table not in have:
            continue
        cap = lim.max_rows if cap is None else cap
        n = con.execute(f"SELECT COUNT(*) FROM (SELECT 1 FROM {table} LIMIT ?)", (cap + 1,)).fetchone()[0]
        if n > cap:
            raise StvizError(f"{name}: table {table} has more than {cap} rows; the limit guards "
                             f"against runaway files: pass max_rows= to read_motion, or "
                             f"--max-rows N (0: no limit) on the command line")
        if table == "trajectory_data" and lim.progress is not None:
            lim.progress(name, n, None, "rows")
    for col in ("frame", "id"):
        lo, hi = con.execute(f"SELECT MIN({col}), MAX({col}) FROM trajectory_data").fetchone()
        for v in (lo, hi):
            if isinstance(v, (int, float)) and not abs(v) <= MAX_FRAME:
                raise StvizError(f"{name}: trajectory_data {col} {show(v)} is beyond "
                                 f"+-{MAX_FRAME:g}")


def write_jupedsim(motion, path, obstacles=(), walkable_wkt=None, progress=None) -> Path:
    """Write ``motion`` as a JuPedSim trajectory database, atomically; return ``Path(path)``.

    frame = row index (JuPedSim counts frames from 0; ``metadata`` keeps
    ``stviz_frame0``); ori = the unit walking direction (held while standing);
    geometry = ``walkable_wkt`` or the default walkable region
    (:func:`solver.io.walkable.walkable_wkt`: the positions' bounding box grown by
    1 m, minus the obstacles).  Ids that are not all integers are written as
    1..N, their names in an extra table ``stviz_agent_names(id, name)``.
    """
    path = Path(path)
    check_output(path, motion.source)
    wkt = walkable_wkt or default_walkable([motion], obstacles, name=str(path))
    ids, names = integer_ids(motion)
    ids = np.asarray(ids, dtype=np.int64)
    h = run_headings(motion.offsets, motion.xy, motion.fps)     # run by run: memory follows the samples
    n_all, f_all = motion.run_index()
    order = motion.sample_order(n_all, f_all)                     # by frame, then N order
    f_all, n_all = f_all[order], n_all[order]
    geo_hash = zlib.crc32(wkt.encode())
    x0, y0, x1, y1 = bounding_box([motion], obstacles)
    meta = [("version", str(DATABASE_VERSION)), ("fps", repr(float(motion.fps))),
            ("xmin", repr(x0)), ("xmax", repr(x1)), ("ymin", repr(y0)), ("ymax", repr(y1)),
            ("stviz_frame0", str(motion.frame0))]
    with atomic_path(path) as tmp:
        con = sqlite3.connect(tmp)
        try:
            con.execute("PRAGMA journal_mode=OFF")          # a fresh temporary file: no rollback
            con.execute("PRAGMA synchronous=OFF")           # atomic_path fsyncs it at the end
            for stmt in SCHEMA:
                con.execute(stmt)
            con.executemany("INSERT INTO metadata VALUES(?, ?)", meta)
            con.execute("INSERT INTO geometry VALUES(?, ?)", (geo_hash, wkt))
            if names:
                con.execute("CREATE TABLE stviz_agent_names(id INTEGER NOT NULL, name TEXT NOT NULL)")
                con.executemany("INSERT INTO stviz_agent_names VALUES(?, ?)", zip(ids.tolist(), names))
            for start, stop in progress_chunks(motion.n_frames, progress):
                lo, hi = np.searchsorted(f_all, [start, stop])
                k = order[lo:hi]
                a = h[k]
                con.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, ?, ?)", zip(
                    f_all[lo:hi].tolist(), ids[n_all[lo:hi]].tolist(), motion.xy[k, 0].tolist(),
                    motion.xy[k, 1].tolist(), np.cos(a).tolist(), np.sin(a).tolist()))
                con.executemany("INSERT INTO frame_data VALUES(?, ?)",
                                ((f, geo_hash) for f in range(start, stop)))
            con.execute(INDEX)
            con.commit()
        except sqlite3.Error as exc:
            raise StvizError(f"{path}: cannot write SQLite database: {exc}") from exc
        finally:
            con.close()
    return path
