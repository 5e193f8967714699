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
from .files import SQLITE_MAGIC, atomic_path, check_output, check_readable, peek, progress_chunks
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

    def load():
        import pedpy
        return pedpy.load_trajectory_from_jupedsim_sqlite(trajectory_file=Path(path))

    traj = load_with_pedpy(path, "JuPedSim", load)
    return motion_from_trajectory_data(
        traj, name, FORMAT, fps=fps, interpolate=interpolate,
        meta={"jupedsim": {"fps": traj.frame_rate, "geometry_wkt": geometry_wkt(path)}})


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
