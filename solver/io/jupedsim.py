"""JuPedSim trajectory files (SQLite, database version 2, as
``jupedsim.SqliteTrajectoryWriter`` writes them): read through PedPy's
``load_trajectory_from_jupedsim_sqlite``, written in the same layout.

Tables: ``trajectory_data(frame, id, pos_x, pos_y, ori_x, ori_y)`` (one row
per agent per written frame), ``metadata(key, value)`` with ``version`` = 2,
``fps`` and the bounds ``xmin..ymax``, ``geometry(hash, wkt)`` (the walkable
area) and ``frame_data(frame, geometry_hash)`` (one row per frame; JuPedSim's
own ``Recording`` counts frames from it).
"""
from __future__ import annotations

import sqlite3
import zlib
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..validate import MAX_FRAME, show
from .files import (SQLITE_MAGIC, atomic_path, check_output, check_readable, current_limits, peek,
                    progress_chunks, sqlite_unchanged)
from .heading import headings
from .pedpy_data import integer_ids, load_with_pedpy, motion_from_trajectory_data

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
    """Read a JuPedSim trajectory file into a Motion (through PedPy).

    ``fps`` given must agree with the file's metadata.  ids are JuPedSim's
    agent ids in order of first appearance (by frame, then id); row i is
    frame number (frame0 + i) * stride + frame_offset (stride 1 for JuPedSim's
    own output); ``meta['jupedsim']`` = ``{'fps', 'geometry_wkt'}`` (the
    walkable area, None when the file has none).
    """
    name = str(path)
    check_readable(path, "trajectory file")
    if peek(path, name, len(SQLITE_MAGIC)) != SQLITE_MAGIC:
        raise StvizError(f"{name}: not a JuPedSim trajectory file (not an SQLite database; "
                         f"JuPedSim's SqliteTrajectoryWriter output starts with {SQLITE_MAGIC!r})")

    with sqlite_unchanged(path, name) as db:       # reading never changes the file (its -wal)
        check_bounded(db, name)

        def load():
            import pedpy
            return pedpy.load_trajectory_from_jupedsim_sqlite(trajectory_file=Path(db))

        traj = load_with_pedpy(path, "JuPedSim", load)
        wkt = geometry_wkt(db)
    return motion_from_trajectory_data(
        traj, name, FORMAT, fps=fps, interpolate=interpolate,
        meta={"jupedsim": {"fps": traj.frame_rate, "geometry_wkt": wkt}})


#: Tables PedPy's JuPedSim loaders read whole; how many rows each may have (None:
#: files.read_limits' max_rows).
_READ_TABLES = {"trajectory_data": None, "metadata": 100_000, "geometry": 100_000,
                "frame_data": None}
#: SQLite progress-handler period (VM steps), and the steps the bounded look
#: may take per allowed row (plus a floor for small limits).
_STEP_CALLBACK = 10_000
SQLITE_STEPS_PER_ROW = 1_000


class _StepBudget:
    """SQLite progress handler: stop a query after its budget of VM steps."""

    def __init__(self, max_rows):
        self.limit = SQLITE_STEPS_PER_ROW * (max_rows + 1000)
        self.steps = 0
        self.spent = False

    def __call__(self):
        self.steps += _STEP_CALLBACK
        if self.steps > self.limit:
            self.spent = True
            return 1
        return 0


def check_bounded(path, name):
    """Before PedPy reads the tables whole (pandas, no limit): count each table's
    rows with LIMIT max_rows + 1 (files.read_limits) and check the frame numbers
    and ids, on a read-only connection whose queries stop after a budget of VM
    steps -- so a view that never ends, or never yields a row, costs no more
    than the limit.  Anything else odd is left for PedPy's own message."""
    lim = current_limits()
    if lim.max_rows is None:
        return
    try:
        con = sqlite3.connect(Path(path).resolve().as_uri() + "?mode=ro", uri=True)
    except (sqlite3.Error, OSError, ValueError):
        return
    budget = _StepBudget(lim.max_rows)
    con.set_progress_handler(budget, _STEP_CALLBACK)
    try:
        have = {str(r[0]).lower() for r in con.execute(
            "SELECT name FROM sqlite_master WHERE type IN ('table', 'view') LIMIT 10000")}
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
        if "trajectory_data" in have:
            cols = {str(r[1]).lower() for r in con.execute("PRAGMA table_info(trajectory_data)")}
            for col in ("frame", "id"):
                if col not in cols:
                    continue
                lo, hi = con.execute(f"SELECT MIN({col}), MAX({col}) FROM (SELECT {col} FROM "
                                     f"trajectory_data LIMIT ?)", (lim.max_rows,)).fetchone()
                for v in (lo, hi):
                    if isinstance(v, (int, float)) and not abs(v) <= MAX_FRAME:
                        raise StvizError(f"{name}: trajectory_data {col} {show(v)} is beyond "
                                         f"+-{MAX_FRAME:g}")
    except sqlite3.Error:
        if budget.spent:
            raise StvizError(f"{name}: an SQLite query ran {budget.limit} steps without finishing "
                             f"(a view that never ends?); the limit follows max_rows "
                             f"(--max-rows)") from None
    finally:
        con.close()


def geometry_wkt(path):
    """The file's walkable area as WKT (PedPy's reader), or None when it has none."""
    import pedpy
    try:
        return pedpy.load_walkable_area_from_jupedsim_sqlite(trajectory_file=Path(path)).polygon.wkt
    except (pedpy.PedPyError, sqlite3.Error, ValueError, TypeError, KeyError):
        return None


def write_jupedsim(motion, path, obstacles=(), walkable_wkt=None, progress=None) -> Path:
    """Write ``motion`` as a JuPedSim trajectory database, atomically; return ``Path(path)``.

    frame = row index (JuPedSim counts frames from 0; ``metadata`` keeps
    ``stviz_frame0``); ori = the unit walking direction (held while standing);
    geometry = ``walkable_wkt`` or the default walkable region
    (:func:`solver.walkable.walkable_wkt`: the positions' bounding box grown by
    1 m, minus the obstacles).  Ids that are not all integers are written as
    1..N, their names in an extra table ``stviz_agent_names(id, name)``.
    """
    from ..walkable import bounding_box, walkable_wkt as default_walkable

    path = Path(path)
    check_output(path, motion.source)
    wkt = walkable_wkt or default_walkable([motion], obstacles, name=str(path))
    ids, names = integer_ids(motion)
    ids = np.asarray(ids, dtype=np.int64)
    h = headings(motion.positions, motion.fps)
    P, present = motion.positions, motion.present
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
                f_idx, n_idx = np.nonzero(present[start:stop])
                f_idx = f_idx + start
                a = h[f_idx, n_idx]
                con.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, ?, ?)", zip(
                    f_idx.tolist(), ids[n_idx].tolist(), P[f_idx, n_idx, 0].tolist(),
                    P[f_idx, n_idx, 1].tolist(), np.cos(a).tolist(), np.sin(a).tolist()))
                con.executemany("INSERT INTO frame_data VALUES(?, ?)",
                                ((f, geo_hash) for f in range(start, stop)))
            con.execute(INDEX)
            con.commit()
        except sqlite3.Error as exc:
            raise StvizError(f"{path}: cannot write SQLite database: {exc}") from exc
        finally:
            con.close()
    return path
