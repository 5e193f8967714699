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
from .csv import CSV_COLUMNS, csv_ids, is_csv_name, parse_csv, read_csv_rows, write_csv
from .ethucy import ETHUCY_FPS, ethucy_ids, parse_ethucy, read_ethucy_rows
from .files import (MAX_BYTES, MAX_ROWS, SQLITE_MAGIC, ReadLimits, TextBlocks, atomic_write_bytes,
                    atomic_write_text, check_output_folder, check_readable, check_writable, current_limits, is_input,
                    note_input, peek, read_limits, read_text)
from .jupedsim import read_jupedsim
from .rows import SnapWarning, check_fps, motion_from_rows

__all__ = ["CSV_COLUMNS", "ETHUCY_FPS", "MAX_BYTES", "MAX_ROWS", "SnapWarning", "atomic_write_bytes",
           "atomic_write_text", "check_output_folder", "check_readable", "check_writable", "is_input", "note_input",
           "read_jupedsim", "read_limits", "read_motion", "write_csv", "write_motion"]

_DEFAULT = object()

#: Formats read_motion reads, by name.
READ_FORMATS = ("csv", "ethucy", "jupedsim")
#: Formats write_motion writes, by suffix.
WRITE_SUFFIXES = {".csv": "csv"}


def read_motion(path, fps=None, format=None, interpolate=False, *, max_rows=_DEFAULT,
                max_bytes=_DEFAULT, progress=_DEFAULT) -> Motion:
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
    max_rows : int or None
        Refuse a file with more data rows than this (default MAX_ROWS = 10
        million, or what :func:`read_limits` set; None: no limit).  The read
        stops at the limit, so a runaway file (a gzip bomb, an SQLite view that
        never ends) costs no more than the limit.
    max_bytes : int or None
        Refuse a gzip or xz file that inflates to more than this many bytes
        (default MAX_BYTES = 4 GiB; None: no limit).
    progress : callable or None
        ``progress(name, done, total, unit)`` as the file is read: ``done`` of
        ``total`` bytes of the file as stored (unit 'bytes'), or rows fetched
        (unit 'rows', total None) from an SQLite file.

    Text files are read in blocks (memory about 40 bytes per row plus the
    positions array): large blocks by pandas' C parser, the rest -- and any
    block it would read differently -- by Python's csv module, so values and
    messages are the same either way.  Frame numbers must lie within +-1e15
    and at least 1e-9 apart; coordinates within +-1e8 m (solver.validate).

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
    limits = _limits(max_rows, max_bytes, progress)
    check_readable(path, "trajectory file")
    if fps is not None:
        fps = check_fps(fps, name)
    if format not in (None, *READ_FORMATS):
        from ..validate import show
        raise StvizError(f"{name}: unknown format {show(format)} (use {', '.join(map(repr, READ_FORMATS))})")
    if format == "jupedsim" or (format is None and peek(path, name, len(SQLITE_MAGIC)) == SQLITE_MAGIC):
        return read_jupedsim(path, fps=fps, interpolate=interpolate, max_rows=limits.max_rows,
                             progress=limits.progress)

    if format is None:
        first = _first_line(TextBlocks(path, name, limits))
        if first is None:
            raise StvizError(f"{name}: empty file (no data rows)")
        format = "csv" if ("," in first or is_csv_name(name)) else "ethucy"
    if format == "csv":
        if fps is None:
            raise StvizError(f"{name}: CSV files carry no frame rate; pass fps "
                             f"(frames per second of consecutive frame indices; --fps on the "
                             f"command line)")
        rows = read_csv_rows(TextBlocks(path, name, limits, quotes=True), name, limits.max_rows)
        ids, codes = csv_ids(rows.agents, rows.codes)
    else:
        if fps is None:
            fps = ETHUCY_FPS
        rows = read_ethucy_rows(TextBlocks(path, name, limits), name, limits.max_rows)
        ids, codes = ethucy_ids(rows.agents, rows.codes)
    return motion_from_rows(rows, ids, codes, fps, name, format, interpolate)


def _limits(max_rows, max_bytes, progress) -> ReadLimits:
    """The read limits of one call: the arguments given, else those in force."""
    base = current_limits()
    given = {}
    for k, v in (("max_rows", max_rows), ("max_bytes", max_bytes)):
        if v is _DEFAULT:
            continue
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise StvizError(f"{k} must be an integer >= 1 or None (no limit), got {v!r}")
        given[k] = v
    if progress is not _DEFAULT:
        given["progress"] = progress
    return ReadLimits(**{**base.__dict__, **given})


def _first_line(blocks):
    """The first line with more than whitespace (format detection), or None."""
    for _, block in blocks:
        for ln in block.split(b"\n"):
            if ln.strip():
                return ln.decode("utf-8")
    return None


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
