"""Reading and writing group motion files: one module per format.

* ``csv``        CSV ``frame,agent,x,y`` (read and written)
* ``ethucy``     ETH/UCY whitespace text ``frame person x y ...`` (read)
* ``jupedsim``   JuPedSim's SQLite trajectory file (read through PedPy; written)
* ``vadere``, ``viswalk``, ``pathfinder`` (CSV and JSON), ``crowdit``,
  ``pda`` (Pedestrian Dynamics Data Archive HDF5), ``pedpy_txt`` (PedPy's /
  PeTrack's text layout; also written): read through PedPy's loaders
* ``usd``        OpenUSD stage (written)
* ``pedpy_data`` PedPy's TrajectoryData -> Motion, and PedPy's errors as ours
* ``heading``    walking directions (the writers' orientations)
* ``files``      atomic writes, the never-over-an-input rule, regular-file checks,
                 transparent gzip / xz
* ``rows``       parsed rows -> Motion: checks, the frame-stride lattice, gaps

:func:`read_motion` detects the format; :func:`write_motion` chooses it by
the output's suffix.  Every problem raises StvizError naming the file and,
where there is one, the line, agent and frame.  The formats read through
PedPy and the USD writer need the ``interop`` extra (pedpy, h5py, usd-core).
"""
from __future__ import annotations

from pathlib import Path

from ..errors import StvizError
from ..motion import Motion
from . import crowdit, jupedsim, pathfinder, pda, pedpy_txt, vadere, viswalk
from .csv import CSV_COLUMNS, csv_ids, is_csv_name, parse_csv, write_csv
from .ethucy import ETHUCY_FPS, ethucy_ids, parse_ethucy
from .files import (GZIP_MAGIC, XZ_MAGIC, atomic_path, atomic_write_bytes, atomic_write_text,
                    check_readable,
                    check_writable, is_input, note_input, peek, read_text)
from .jupedsim import read_jupedsim, write_jupedsim
from .pedpy_data import PedPyWarning
from .pedpy_txt import write_pedpy_txt
from .rows import SnapWarning, check_fps, motion_from_rows

__all__ = ["CSV_COLUMNS", "ETHUCY_FPS", "PedPyWarning", "SnapWarning", "atomic_path",
           "atomic_write_bytes", "atomic_write_text", "check_readable", "check_writable",
           "detect_format", "is_input", "note_input", "read_jupedsim", "read_motion", "write_csv",
           "write_jupedsim", "write_motion", "write_pedpy_txt", "write_usd"]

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
        text = read_text(path, name)
    first = next((ln for ln in text.splitlines() if ln.strip()), "")
    return "csv" if ("," in first or is_csv_name(name)) else "ethucy"


def read_motion(path, fps=None, format=None, interpolate=False) -> Motion:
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
        (frame, agent) cells); formats read through PedPy add ``file_fps``.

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
        (unless ``interpolate``), missing or non-positive fps, an fps that
        disagrees with the file's, PedPy not installed for a format that needs it.
    """
    name = str(path)
    check_readable(path, "trajectory file")
    if fps is not None:
        fps = check_fps(fps, name)
    if format not in (None, *READ_FORMATS):
        raise StvizError(f"{name}: unknown format {format!r} (use {', '.join(map(repr, READ_FORMATS))})")
    if format in PEDPY_READERS:
        return PEDPY_READERS[format](path, fps=fps, interpolate=interpolate)
    text = None
    if format is None:
        compressed = peek(path, name, 6)
        if compressed.startswith(GZIP_MAGIC) or compressed.startswith(XZ_MAGIC):
            text = read_text(path, name)
        format = detect_format(path, text)
        if format in PEDPY_READERS:
            return PEDPY_READERS[format](path, fps=fps, interpolate=interpolate)
    if text is None:
        text = read_text(path, name)
    if not any(ln.strip() for ln in text.splitlines()):
        raise StvizError(f"{name}: empty file (no data rows)")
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


def write_motion(motion: Motion, path, obstacles=(), progress=None, **options) -> Path:
    """Write `motion` to `path` in the format its suffix names, atomically, never
    over a file read as input (nor over ``motion.source``).

    ``.csv`` (:func:`write_csv`; ``options``: frame_numbers), ``.txt`` PedPy's
    text layout (:func:`write_pedpy_txt`), ``.sqlite`` JuPedSim's trajectory
    database (:func:`write_jupedsim`; ``options``: walkable_wkt), ``.usd`` /
    ``.usda`` / ``.usdc`` an OpenUSD stage (:func:`write_usd`; ``options``:
    agent_radius, obstacle_height).  ``obstacles`` go into the JuPedSim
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
        if progress is not None:
            progress(0, motion.n_frames)
        out = write_csv(motion, p, **options)
        if progress is not None:
            progress(motion.n_frames, motion.n_frames)
        return out
    if kind == "pedpy":
        return write_pedpy_txt(motion, p, progress=progress, **options)
    if kind == "jupedsim":
        return write_jupedsim(motion, p, obstacles=obstacles, progress=progress, **options)
    return write_usd(motion, p, obstacles=obstacles, progress=progress, **options)
