"""Reading and writing group motion files: one module per format.

* ``csv``        CSV ``frame,agent,x,y`` (read and written)
* ``ethucy``     ETH/UCY whitespace text ``frame person x y ...`` (read)
* ``jupedsim``   JuPedSim's SQLite trajectory file (read through PedPy; written)
* ``vadere``, ``pda`` (Pedestrian Dynamics Data Archive HDF5): read through
  PedPy's loaders
* ``viswalk``, ``pathfinder`` (CSV and JSON), ``crowdit``, ``pedpy_txt``
  (PedPy's / PeTrack's text layout; also written): read as PedPy reads them,
  by ``table`` (bounded blocks, every row read or refused by line)
* ``usd``        OpenUSD stage (written)
* ``pedpy_data`` PedPy's TrajectoryData -> Motion, and PedPy's errors as ours
* ``heading``    walking directions (the writers' orientations)
* ``files``      atomic writes, the never-over-an-input rule, regular-file checks,
                 transparent gzip / xz
* ``rows``       parsed rows -> Motion: checks, the frame-stride lattice, gaps

:func:`read_motion` detects the format; :func:`write_motion` chooses it by
the output's suffix.  Every problem raises StvizError naming the file and,
where there is one, the line, individual and frame.  The formats read through
PedPy and the USD writer need the ``interop`` extra (pedpy, h5py, usd-core).
"""
from __future__ import annotations

from pathlib import Path

from ..errors import StvizError
from ..motion import Motion
from . import crowdit, jupedsim, pathfinder, pda, pedpy_txt, vadere, viswalk
from .csv import CSV_COLUMNS, csv_ids, is_csv_name, read_csv_rows, write_csv
from .ethucy import ETHUCY_FPS, ethucy_ids, read_ethucy_rows
from .files import (atomic_path, atomic_write_bytes, atomic_write_text, check_output_folder,
                    check_readable, check_writable, is_input, note_input)
from .reading import (GZIP_MAGIC, MAX_BYTES, MAX_ROWS, XZ_MAGIC, ReadLimits, TextBlocks,
                      current_limits, peek, read_limits)
from .jupedsim import read_jupedsim, write_jupedsim
from .pedpy_data import PedPyWarning
from .pedpy_txt import write_pedpy_txt
from ..validate import check_fps
from .rows import SnapWarning, motion_from_rows

__all__ = ["CSV_COLUMNS", "ETHUCY_FPS", "MAX_BYTES", "MAX_ROWS", "PedPyWarning", "SnapWarning",
           "atomic_path", "atomic_write_bytes", "atomic_write_text", "check_output_folder",
           "check_readable", "check_writable", "detect_format", "is_input", "note_input",
           "read_jupedsim", "read_limits", "read_motion", "write_csv", "write_jupedsim",
           "write_motion", "write_pedpy_txt", "write_usd"]

_DEFAULT = object()

#: Readers of the formats PedPy loads, by format name.
PEDPY_READERS = {
    "jupedsim": jupedsim.read_jupedsim,
    "vadere": vadere.read_vadere,
    "viswalk": viswalk.read_viswalk,
    "pathfinder": pathfinder.read_pathfinder,
    "crowdit": crowdit.read_crowdit,
    "pda": pda.read_pda,
    "pedpy": pedpy_txt.read_pedpy_txt,
}
#: Formats read_motion reads, by name.
READ_FORMATS = ("csv", "ethucy", *PEDPY_READERS)
#: Formats write_motion writes, by suffix.
WRITE_SUFFIXES = {".csv": "csv", ".txt": "pedpy", ".sqlite": "jupedsim",
                  ".usd": "usd", ".usda": "usd", ".usdc": "usd"}
#: How many bytes of a file the detection looks at.
HEAD_BYTES = 4096


def write_usd(motion, path, obstacles=(), progress=None, **options) -> Path:
    """See :func:`solver.io.usd.write_usd` (imported on use: it needs pxr)."""
    from .usd import write_usd as write
    return write(motion, path, obstacles=obstacles, progress=progress, **options)


def detect_format(path, text=None) -> str:
    """The format name (one of READ_FORMATS) of ``path``, from its first bytes and name.

    SQLite -> jupedsim, HDF5 -> pda.  Uncompressed text: ``$VISION`` ->
    viswalk; a header naming pedID, time, posX, posY -> crowdit; naming t, id,
    x, y (or a ``.json`` name) -> pathfinder; a ``.traj`` name or a
    pedestrianId / simTime header -> vadere; a leading ``#`` block stating the
    framerate -> pedpy.  Anything else (and gzip / xz data) by the older rule:
    a first non-empty line with a comma, or a .csv / .csv.gz / .csv.xz name,
    is csv; the rest ethucy.  (An ETH/UCY file and PedPy's text layout differ
    only in that header: without it a whitespace file is ETH/UCY.)
    """
    name = str(path)
    head = peek(path, name, HEAD_BYTES)
    if jupedsim.looks_like(head, name):
        return "jupedsim"
    if pda.looks_like(head, name):
        return "pda"
    if not (head.startswith(GZIP_MAGIC) or head.startswith(XZ_MAGIC)):
        start = head.decode("utf-8", errors="replace")
        for fmt, mod in (("viswalk", viswalk), ("crowdit", crowdit), ("pathfinder", pathfinder),
                         ("vadere", vadere), ("pedpy", pedpy_txt)):
            if mod.looks_like(start, name):
                return fmt
    if text is None:
        first = _first_line(TextBlocks(path, name)) or ""
    else:
        first = next((ln for ln in text.splitlines() if ln.strip()), "")
    if head.startswith(GZIP_MAGIC) or head.startswith(XZ_MAGIC):   # read by stviz: gzip / xz too
        for fmt, mod in (("viswalk", viswalk), ("crowdit", crowdit), ("pathfinder", pathfinder)):
            if mod.looks_like(first, name):
                return fmt
    return "csv" if ("," in first or is_csv_name(name)) else "ethucy"


def _first_line(blocks):
    """The first line with more than whitespace (format detection), or None."""
    it = iter(blocks)
    try:
        for _, block in it:
            for ln in block.split(b"\n"):
                if ln.strip():
                    return ln.decode("utf-8")
    finally:
        it.close()
    return None


def read_motion(path, fps=None, format=None, interpolate=False, *, max_rows=_DEFAULT,
                max_bytes=_DEFAULT, progress=_DEFAULT) -> Motion:
    """Read a group motion file into a :class:`Motion`.

    Parameters
    ----------
    path : str or path-like
    fps : float, optional
        Frames per second of the *annotated* frames, i.e. of consecutive frame
        indices after dividing frame numbers by their stride.  Required for
        CSV and for Vadere (the rate its event-driven steps are sampled at).
        For ETH/UCY it defaults to ``ETHUCY_FPS`` = 2.5 (25 fps video
        annotated every 10th frame).  For the other formats the file states
        its frame rate and a given fps must agree with it (PedPy's text
        layout: used when the file states none).
    format : None or one of READ_FORMATS
        'csv', 'ethucy', 'jupedsim', 'vadere', 'viswalk', 'pathfinder',
        'crowdit', 'pda', 'pedpy'; ``None`` detects it (:func:`detect_format`).
    interpolate : bool
        Fill gaps inside an individual's presence linearly between the known
        neighbouring frames instead of raising.
    max_rows : int or None
        Refuse a file with more data rows than this (default MAX_ROWS = 10
        million, or what :func:`read_limits` set; None: no limit).  The read
        stops at the limit, so a runaway file (a gzip bomb, an SQLite view that
        never ends) costs no more than the limit.  Every text format counts
        (CSV, ETH/UCY, crowd:it, Pathfinder, Viswalk, PedPy text), and so do
        its other lines: at most max_rows + reading.MAX_OTHER_LINES lines; PDA
        HDF5, JuPedSim and Vadere are checked against it before they are read
        or sampled.
    max_bytes : int or None
        Refuse a gzip or xz file that inflates to more than this many bytes,
        or a PDA HDF5 dataset of more (rows x row size; default MAX_BYTES =
        4 GiB; None: no limit).
    progress : callable or None
        ``progress(name, done, total, unit)`` as the file is read: ``done`` of
        ``total`` bytes of the file as stored (unit 'bytes'), or rows checked
        (unit 'rows', total None) in an SQLite file.

    CSV and ETH/UCY text is read in blocks (memory about 40 bytes per row
    plus the positions array): large blocks by pandas' C parser, the rest --
    and any block it would read differently -- by Python's csv module or
    str.split, so values and messages are the same either way.  Frame numbers
    must lie within +-1e15 and at least 1e-9 apart; coordinates within
    +-1e8 m (solver.validate.MAX_COORD).

    Returns
    -------
    Motion
        ``positions`` (F, N, 2) float64, NaN where absent, F = last frame index
        + 1; ``ids`` in order of first appearance in the file (ints when every
        id is an integer, else the strings as read; formats read through
        PedPy: integer ids in order of first appearance by frame, then id);
        ``frame0`` = round(smallest frame number / stride); ``source`` =
        ``str(path)``.  ``meta`` holds ``format``, ``stride``,
        ``frame_offset`` (source frame number of row i is
        ``(frame0 + i) * stride + frame_offset``), ``snap`` = ``{'stride',
        'max_shift', 'rows_moved'}`` and ``interpolated`` (number of filled
        (frame, individual) cells); formats read through PedPy add ``file_fps``.

    Frame numbers are snapped to the lattice ``k * stride + offset`` with
    offset = first frame number mod stride.  Files whose annotation phase
    shifts part-way through (frames 780, 786, ... then 4163, 4169, ...) are
    moved onto the lattice and a :class:`SnapWarning` names the file; missing
    frame numbers are gaps, not a new stride.

    Raises
    ------
    StvizError
        Unreadable or empty file, missing columns, unparsable numbers, NaN or
        infinite positions, duplicate (frame, individual) rows (also after
        snapping), decreasing frame numbers, gaps in an individual's presence
        (unless ``interpolate``), missing or non-positive fps, an fps that
        disagrees with the file's, PedPy not installed for a format that needs it.
    """
    name = str(path)
    limits = _limits(max_rows, max_bytes, progress)
    check_readable(path, "trajectory file")
    if fps is not None:
        fps = check_fps(fps, f"{name}: fps")
    if format not in (None, *READ_FORMATS):
        from ..validate import show
        raise StvizError(f"{name}: unknown format {show(format)} (use {', '.join(map(repr, READ_FORMATS))})")
    with read_limits(max_rows=limits.max_rows, max_bytes=limits.max_bytes, progress=limits.progress):
        if format is None:
            format = detect_format(path)
        if format in PEDPY_READERS:
            return PEDPY_READERS[format](path, fps=fps, interpolate=interpolate)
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


def write_motion(motion: Motion, path, obstacles=(), progress=None, **options) -> Path:
    """Write `motion` to `path` in the format its suffix names, atomically, never
    over a file read as input (nor over ``motion.source``).

    ``.csv`` (:func:`write_csv`; ``options``: frame_numbers), ``.txt`` PedPy's
    text layout (:func:`write_pedpy_txt`), ``.sqlite`` JuPedSim's trajectory
    database (:func:`write_jupedsim`; ``options``: walkable_wkt), ``.usd`` /
    ``.usda`` / ``.usdc`` an OpenUSD stage (:func:`write_usd`; ``options``:
    agent_radius, obstacle_height, up_axis 'z' or 'y', ``agents``: per-individual
    primvars).  Frames are numbered from ``motion.frame0`` (SQLite: from 0,
    with ``stviz_frame0`` in its metadata).  ``obstacles`` go into the JuPedSim
    geometry and the USD stage; ``progress(done, total)`` is called per chunk
    of frames.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    kind = WRITE_SUFFIXES.get(suffix)
    if kind is None:
        raise StvizError(f"{p}: unknown output format {suffix or '(no suffix)'!r} "
                         f"(known: {', '.join(sorted(WRITE_SUFFIXES))})")
    if kind == "csv":
        out = write_csv(motion, p, progress=progress, **options)
        return out
    if kind == "pedpy":
        return write_pedpy_txt(motion, p, progress=progress, **options)
    if kind == "jupedsim":
        return write_jupedsim(motion, p, obstacles=obstacles, progress=progress, **options)
    return write_usd(motion, p, obstacles=obstacles, progress=progress, **options)
