"""Reading and writing group motion files: one module per format.

* ``csv``      CSV ``frame,agent,x,y`` (read and written)
* ``ethucy``   ETH/UCY whitespace text ``frame person x y ...`` (read)
* ``jupedsim`` JuPedSim's SQLite trajectory file (read)
* ``files``    atomic writes, the never-over-an-input rule, regular-file checks,
               transparent gzip / xz
* ``rows``     parsed rows -> Motion: checks, the frame-stride lattice, gaps

:func:`read_motion` detects the format; :func:`write_motion` chooses it by
the output's suffix.  Every problem raises StvizError naming the file and,
where there is one, the line, agent and frame.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import StvizError
from ..motion import Motion
from .csv import CSV_COLUMNS, csv_ids, is_csv_name, parse_csv, write_csv
from .ethucy import ETHUCY_FPS, ethucy_ids, parse_ethucy
from .files import (SQLITE_MAGIC, atomic_path, atomic_write_bytes, atomic_write_text, check_readable,
                    check_writable, is_input, note_input, peek, read_text)
from .jupedsim import read_jupedsim
from .rows import SnapWarning, check_fps, motion_from_rows

__all__ = ["CSV_COLUMNS", "ETHUCY_FPS", "SnapWarning", "atomic_path", "atomic_write_bytes", "atomic_write_text",
           "check_readable", "check_writable", "is_input", "note_input", "read_jupedsim",
           "read_motion", "write_csv", "write_motion"]

#: Formats read_motion reads, by name.
READ_FORMATS = ("csv", "ethucy", "jupedsim")
#: Formats write_motion writes, by suffix.
WRITE_SUFFIXES = {".csv": "csv"}


def read_motion(path, fps=None, format=None, interpolate=False) -> Motion:
    """Read a group motion file into a :class:`Motion`.

    Parameters
    ----------
    path : str or path-like
    fps : float, optional
        Frames per second of the *annotated* frames, i.e. of consecutive frame
        indices after dividing frame numbers by their stride.  Required for
        CSV.  For ETH/UCY it defaults to ``ETHUCY_FPS`` = 2.5 (25 fps video
        annotated every 10th frame).
    format : {None, 'csv', 'ethucy', 'jupedsim'}
        ``None`` detects the layout: an SQLite file is JuPedSim output (read by
        :func:`read_jupedsim`, fps from its metadata unless given); otherwise,
        after decompression if the file is gzip- or xz-compressed, a first
        non-empty line containing a comma (or a ``.csv``, ``.csv.gz`` or
        ``.csv.xz`` file name) means CSV, with header ``frame,agent,x,y``;
        anything else is read as the ETH/UCY whitespace layout.
    interpolate : bool
        Fill gaps inside an individual's presence linearly between the known
        neighbouring frames instead of raising.

    Returns
    -------
    Motion
        ``positions`` (F, N, 2) float64, NaN where absent, F = last frame index
        + 1; ``ids`` in order of first appearance in the file (ints when every
        id is an integer, else the strings as read); ``frame0`` =
        round(smallest frame number / stride); ``source`` = ``str(path)``.
        ``meta`` holds ``format``, ``stride``, ``frame_offset`` (source frame
        number of row i is ``(frame0 + i) * stride + frame_offset``),
        ``snap`` = ``{'stride', 'max_shift', 'rows_moved'}`` and
        ``interpolated`` (number of filled (frame, agent) cells).

    Frame numbers are snapped to the lattice ``k * stride + offset`` with
    offset = first frame number mod stride.  Files whose annotation phase
    shifts part-way through (frames 780, 786, ... then 4163, 4169, ...) are
    moved onto the lattice and a :class:`SnapWarning` names the file; missing
    frame numbers are gaps, not a new stride.

    Raises
    ------
    StvizError
        Unreadable or empty file, missing columns, unparsable numbers, NaN or
        infinite positions, duplicate (frame, agent) rows (also after
        snapping), decreasing frame numbers, gaps in an individual's presence
        (unless ``interpolate``), missing or non-positive fps.
    """
    name = str(path)
    check_readable(path, "trajectory file")
    if fps is not None:
        fps = check_fps(fps, name)
    if format not in (None, *READ_FORMATS):
        raise StvizError(f"{name}: unknown format {format!r} (use {', '.join(map(repr, READ_FORMATS))})")
    if format == "jupedsim" or (format is None and peek(path, name, len(SQLITE_MAGIC)) == SQLITE_MAGIC):
        return read_jupedsim(path, fps=fps, interpolate=interpolate)

    text = read_text(path, name)
    first = next((ln for ln in text.splitlines() if ln.strip()), None)
    if first is None:
        raise StvizError(f"{name}: empty file (no data rows)")
    if format is None:
        format = "csv" if ("," in first or is_csv_name(name)) else "ethucy"
    if format == "csv":
        if fps is None:
            raise StvizError(f"{name}: CSV files carry no frame rate; pass fps "
                             f"(frames per second of consecutive frame indices; --fps on the "
                             f"command line)")
        rows = parse_csv(text, name)
        ids, codes = csv_ids(rows.agents)
    else:
        if fps is None:
            fps = ETHUCY_FPS
        rows = parse_ethucy(text, name)
        ids, codes = ethucy_ids(rows.agents)
    return motion_from_rows(rows, ids, codes, fps, name, format, interpolate)


def write_motion(motion: Motion, path, **options) -> Path:
    """Write `motion` to `path` in the format its suffix names (see WRITE_SUFFIXES),
    atomically, never over a file read as input."""
    p = Path(path)
    suffix = p.suffix.lower()
    kind = WRITE_SUFFIXES.get(suffix)
    if kind is None:
        raise StvizError(f"{p}: unknown output format {suffix or '(no suffix)'!r} "
                         f"(known: {', '.join(sorted(WRITE_SUFFIXES))})")
    return write_csv(motion, p, **options)
