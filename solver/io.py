"""Reading and writing group motion files.

Two input layouts are understood:

* **CSV** with a header naming the columns ``frame``, ``agent``, ``x``, ``y``
  (any order, extra columns ignored, whitespace and case around the names
  tolerated), one row per individual per frame.
* **ETH/UCY** whitespace layout ``frame person x y [more columns ignored]``,
  as in the ETH and UCY pedestrian data sets (numbers may be written as
  floats, e.g. ``"0.0"``, ``"1.0"``).

Either text layout may be gzip- or xz-compressed (recognised by the magic
bytes, whatever the file name), e.g. the bundled ``scenes/motions/*.csv.gz``
and ``*.csv.xz``.
JuPedSim's own trajectory output -- the SQLite database written by
``jupedsim.SqliteTrajectoryWriter`` -- is read by :func:`read_jupedsim`, to
which :func:`read_motion` hands any SQLite file.

Frame numbers in the file are divided by their stride (the most common step
between consecutive distinct frame numbers) and snapped onto one lattice, so
that row ``i`` of ``Motion.positions`` is annotated frame ``frame0 + i`` in
stride units.  Every problem with the input raises :class:`StvizError` with a
message naming the file and, where there is one, the line, agent and frame.

The atomic write helpers (:func:`atomic_write_bytes`, :func:`atomic_write_text`)
write to a temporary file in the target's directory, fsync it and
``os.replace`` it over the target, so a reader never sees a half-written file.
"""
from __future__ import annotations

import csv
import gzip
import io
import lzma
import math
import os
import re
import sqlite3
import stat
import tempfile
import warnings
import zlib
from pathlib import Path

import numpy as np

from .errors import StvizError
from .motion import Motion

__all__ = [
    "ETHUCY_FPS",
    "SnapWarning",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_readable",
    "check_writable",
    "note_input",
    "read_jupedsim",
    "read_motion",
    "write_csv",
]

#: Default fps of ETH/UCY files: the videos run at 25 fps and are annotated
#: every 10th frame, so consecutive annotated frames are 0.4 s apart.
ETHUCY_FPS = 2.5

#: Columns a CSV header must name.
CSV_COLUMNS = ("frame", "agent", "x", "y")

#: Largest positions array read_motion will allocate (F * N cells).
_MAX_CELLS = 100_000_000

_INT_RE = re.compile(r"[+-]?[0-9]+")

#: First bytes of a gzip stream, an xz stream and an SQLite 3 database file.
GZIP_MAGIC = b"\x1f\x8b"
XZ_MAGIC = b"\xfd7zXZ\x00"
SQLITE_MAGIC = b"SQLite format 3\x00"


class SnapWarning(UserWarning):
    """Frame numbers had to be moved onto the stride lattice while reading."""


# ---------------------------------------------------------------------------
# atomic writes
# ---------------------------------------------------------------------------

# Every file a reader opens is remembered (by device and inode, and by resolved
# path); no write of this process may replace one of them.  One home for the
# never-over-an-input rule: the scene, a review, a source, an edits file.
_INPUTS: set = set()


def _file_key(path):
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino)


def note_input(path) -> None:
    """Remember that `path` was read as input: no atomic write may replace it."""
    key = _file_key(path)
    if key is not None:
        _INPUTS.add(key)


def check_readable(path, what="file") -> Path:
    """A path to read: it must exist and be a regular file (a FIFO would block
    forever, a device never ends).  Remembers it as an input (see note_input)."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise StvizError(f"{path}: no such {what}") from None
    except OSError as exc:
        raise StvizError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if stat.S_ISDIR(st.st_mode):
        raise StvizError(f"{path}: is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise StvizError(f"{path}: not a regular file (a device, FIFO or socket); "
                         f"give a {what} on disk")
    _INPUTS.add((st.st_dev, st.st_ino))
    return path


def is_input(path) -> bool:
    """True if `path` is (the same file as) a file read as input by this process."""
    key = _file_key(path)
    return key is not None and key in _INPUTS


def check_writable(path, replacing=None) -> Path:
    """Refuse (StvizError naming the path) a write target that is not a regular
    file (a directory, a device, a FIFO, a socket) or that is a file this
    process read as input, unless it is `replacing` (the one input a command
    may rewrite on purpose: the scene file a view saves into).  Returns the
    path to write: a symlink's target, so the link is kept."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise StvizError(f"{path}: refusing to write: {kind}")
    if (st.st_dev, st.st_ino) in _INPUTS and not (replacing is not None and _same_file(path, replacing)):
        raise StvizError(f"{path}: refusing to write over a file this command read "
                         f"(scene, review, source data or edits); choose another output")
    return Path(os.path.realpath(path)) if os.path.islink(path) else path


def atomic_write_bytes(path, data: bytes, replacing=None) -> Path:
    """Write ``data`` to ``path`` atomically; return ``Path(path)``.

    The bytes go to a temporary file in the same directory, which is flushed,
    fsynced and then renamed over ``path`` with ``os.replace``; on any error the
    temporary file is removed and ``path`` is left as it was.  An existing
    file's permission bits are kept; a new file gets the usual umask-based
    mode.  Refuses targets that are not regular files and files read as input
    (see :func:`check_writable`; ``replacing`` names the one input that may be
    rewritten).  OS errors are raised as :class:`StvizError` naming the path.
    """
    given = Path(path)
    path = check_writable(given, replacing)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        mode = os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    _fsync_dir(directory)
    return given


def atomic_write_text(path, text: str, encoding: str = "utf-8", replacing=None) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Newlines are written exactly as they appear in ``text`` (no platform
    translation).
    """
    return atomic_write_bytes(path, text.encode(encoding), replacing=replacing)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(directory: Path) -> None:
    """Best effort: make the rename itself durable (POSIX only)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# ---------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------

class _Rows:
    """Parsed data rows of a file, M of them, in file order.

    lines  : (M,) int, 1-based line number of each row.
    frames : (M,) float, frame number as written.
    agents : M raw id strings.
    xy     : (M, 2) float positions.
    """

    def __init__(self, lines, frames, agents, xy):
        self.lines = np.asarray(lines, dtype=np.int64)
        self.frames = np.asarray(frames, dtype=np.float64)
        self.agents = agents
        self.xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)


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
        fps = _check_fps(fps, name)
    if format not in (None, "csv", "ethucy", "jupedsim"):
        raise StvizError(f"{name}: unknown format {format!r} (use 'csv', 'ethucy' or 'jupedsim')")
    if format == "jupedsim" or (format is None and _peek(path, name, len(SQLITE_MAGIC)) == SQLITE_MAGIC):
        return read_jupedsim(path, fps=fps, interpolate=interpolate)

    text = _read_text(path, name)
    first = next((ln for ln in text.splitlines() if ln.strip()), None)
    if first is None:
        raise StvizError(f"{name}: empty file (no data rows)")
    if format is None:
        is_csv = "," in first or _is_csv_name(name)
        format = "csv" if is_csv else "ethucy"

    if format == "csv":
        if fps is None:
            raise StvizError(f"{name}: CSV files carry no frame rate; pass fps "
                             f"(frames per second of consecutive frame indices)")
        rows = _parse_csv(text, name)
        ids, codes = _csv_ids(rows.agents)
    else:
        if fps is None:
            fps = ETHUCY_FPS
        rows = _parse_ethucy(text, name)
        ids, codes = _ethucy_ids(rows.agents)

    _check_finite(rows, ids, codes, name)
    _check_increasing(rows, name)
    stride, offset, k, shift = _snap(rows.frames)

    k_min = int(k[0])                      # frames increase, so row 0 is smallest
    index = k - k_min                      # (M,) frame index of each row
    n_frames = int(index.max()) + 1
    n_agents = len(ids)
    if n_frames * n_agents > _MAX_CELLS:
        raise StvizError(
            f"{name}: frames {_fmt_num(rows.frames[0])}..{_fmt_num(rows.frames[-1])} with stride "
            f"{_fmt_num(stride)} give {n_frames} frames x {n_agents} individuals; too large")
    frame0 = int(math.floor(rows.frames[0] / stride + 0.5))
    frame_offset = _num(k_min * stride + offset - frame0 * stride)

    _check_duplicates(rows, index, codes, ids, stride, name)

    moved = shift > 1e-9 * stride
    snap = {"stride": _num(stride), "max_shift": _num(float(shift.max())),
            "rows_moved": int(moved.sum())}
    if snap["rows_moved"]:
        warnings.warn(
            f"{name}: {snap['rows_moved']} rows moved onto the stride-{snap['stride']} frame "
            f"lattice (annotation phase shift; largest move {snap['max_shift']} frames, "
            f"first at line {int(rows.lines[np.argmax(moved)])})",
            SnapWarning, stacklevel=2)

    positions = np.full((n_frames, n_agents, 2), np.nan)
    positions[index, codes] = rows.xy

    def source_frame(i):                   # frame number in the file of row index i
        return _fmt_num((frame0 + i) * stride + frame_offset)

    filled = _fill_gaps(positions, ids, interpolate, source_frame, name)
    meta = {"format": format, "stride": _num(stride), "frame_offset": frame_offset,
            "snap": snap, "interpolated": filled}
    return Motion(positions, ids, fps, frame0, name, meta)


def _check_fps(fps, name) -> float:
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise StvizError(f"{name}: fps must be a number > 0, got {fps!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise StvizError(f"{name}: fps must be > 0, got {fps!r}")
    return value


def _read_text(path, name) -> str:
    """The file's text (UTF-8, BOM dropped, newlines kept); gzip or xz is undone first."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise StvizError(f"{name}: cannot read: {exc.strerror or exc}") from exc
    packed = data.startswith(GZIP_MAGIC) or data.startswith(XZ_MAGIC)
    if data.startswith(GZIP_MAGIC):
        try:
            data = gzip.decompress(data)
        except (OSError, EOFError, ValueError, zlib.error) as exc:   # BadGzipFile is an OSError
            raise StvizError(f"{name}: corrupt gzip data: {exc}") from exc
    elif data.startswith(XZ_MAGIC):
        try:
            data = lzma.decompress(data)
        except (lzma.LZMAError, EOFError, ValueError) as exc:
            raise StvizError(f"{name}: corrupt xz data: {exc}") from exc
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        where = " of the decompressed data" if packed else ""
        raise StvizError(f"{name}: not a UTF-8 text file ({exc.reason} at byte "
                         f"{exc.start}{where})") from exc


def _peek(path, name, n) -> bytes:
    """The first ``n`` bytes of the file (fewer if it is shorter)."""
    try:
        with open(path, "rb") as fh:
            return fh.read(n)
    except OSError as exc:
        raise StvizError(f"{name}: cannot read: {exc.strerror or exc}") from exc


def _is_csv_name(name) -> bool:
    suffixes = [x.lower() for x in Path(name).suffixes]
    return suffixes[-1:] == [".csv"] or suffixes[-2:] in ([".csv", ".gz"], [".csv", ".xz"])


def _parse_number(text, what, name, line, context=""):
    try:
        return float(text)
    except ValueError:
        raise StvizError(f"{name}: line {line}: unparsable {what} {text.strip()!r}{context}") from None


def _parse_csv(text, name) -> _Rows:
    reader = csv.reader(io.StringIO(text, newline=""), skipinitialspace=True)
    cols = None
    lines, frames, agents, xy = [], [], [], []
    try:
        for row in reader:
            line = reader.line_num
            if not any(f.strip() for f in row):
                continue
            if cols is None:
                cols = _csv_header(row, name, line)
                need = max(cols) + 1
                continue
            if len(row) < need:
                raise StvizError(f"{name}: line {line}: {len(row)} columns, the header needs {need} "
                                 f"(missing columns for {', '.join(c for c, i in zip(CSV_COLUMNS, cols) if i >= len(row))})")
            cf, ca, cx, cy = cols
            agent = row[ca].strip()
            if not agent:
                raise StvizError(f"{name}: line {line}: empty agent id")
            frame = _parse_number(row[cf], "frame number", name, line, f" (agent {agent})")
            if not math.isfinite(frame):
                raise StvizError(f"{name}: line {line}: frame number {row[cf].strip()!r} is not finite (agent {agent})")
            ctx = f" (agent {agent}, frame {_fmt_num(frame)})"
            x = _parse_number(row[cx], "x", name, line, ctx)
            y = _parse_number(row[cy], "y", name, line, ctx)
            lines.append(line); frames.append(frame); agents.append(agent); xy.append((x, y))
    except csv.Error as exc:
        raise StvizError(f"{name}: line {reader.line_num}: malformed CSV: {exc}") from exc
    if not lines:
        raise StvizError(f"{name}: no data rows (only a header)")
    return _Rows(lines, frames, agents, xy)


def _csv_header(row, name, line):
    """Column indexes of frame, agent, x, y in a header row."""
    names = [h.strip().lower() for h in row]
    if all(_is_number(h) for h in names):
        raise StvizError(f"{name}: line {line}: no CSV header; the first line must name the "
                         f"columns {','.join(CSV_COLUMNS)}")
    missing = [c for c in CSV_COLUMNS if c not in names]
    if missing:
        raise StvizError(f"{name}: line {line}: CSV header lacks column(s) {', '.join(missing)} "
                         f"(need {','.join(CSV_COLUMNS)}; got {','.join(h.strip() for h in row)})")
    doubled = [c for c in CSV_COLUMNS if names.count(c) > 1]
    if doubled:
        raise StvizError(f"{name}: line {line}: CSV header names column(s) {', '.join(doubled)} twice")
    return tuple(names.index(c) for c in CSV_COLUMNS)


def _parse_ethucy(text, name) -> _Rows:
    lines, frames, agents, xy = [], [], [], []
    for line, raw in enumerate(text.splitlines(), 1):
        parts = raw.split()
        if not parts:
            continue
        if len(parts) < 4:
            raise StvizError(f"{name}: line {line}: {len(parts)} columns, need at least 4 "
                             f"(frame person x y)")
        agent = parts[1]
        frame = _parse_number(parts[0], "frame number", name, line, f" (agent {agent})")
        if not math.isfinite(frame):
            raise StvizError(f"{name}: line {line}: frame number {parts[0]!r} is not finite (agent {agent})")
        ctx = f" (agent {agent}, frame {_fmt_num(frame)})"
        x = _parse_number(parts[2], "x", name, line, ctx)
        y = _parse_number(parts[3], "y", name, line, ctx)
        lines.append(line); frames.append(frame); agents.append(agent); xy.append((x, y))
    if not lines:
        raise StvizError(f"{name}: empty file (no data rows)")
    return _Rows(lines, frames, agents, xy)


def _codes(keys):
    """Distinct keys in order of first appearance, and (M,) code of each key."""
    table = {}
    codes = np.fromiter((table.setdefault(k, len(table)) for k in keys), dtype=np.int64, count=len(keys))
    return list(table), codes


def _csv_ids(raw):
    """CSV ids: ints if every id is written as an integer, else the strings."""
    if all(_INT_RE.fullmatch(a) for a in raw):
        return _codes([int(a) for a in raw])
    return _codes(raw)


def _ethucy_ids(raw):
    """ETH/UCY ids: ints if every id is an integral number ("3" or "3.0"), else the strings."""
    values = []
    for a in raw:
        try:
            v = float(a)
        except ValueError:
            return _codes(raw)
        if not (math.isfinite(v) and v == int(v)):
            return _codes(raw)
        values.append(int(v))
    return _codes(values)


def _check_finite(rows, ids, codes, name):
    bad = ~np.isfinite(rows.xy).all(axis=1)
    if bad.any():
        r = int(np.argmax(bad))
        what = "NaN" if np.isnan(rows.xy[r]).any() else "infinite"
        raise StvizError(f"{name}: line {rows.lines[r]}: agent {ids[codes[r]]} frame "
                         f"{_fmt_num(rows.frames[r])}: {what} position ({rows.xy[r, 0]!r}, {rows.xy[r, 1]!r})")


def _check_increasing(rows, name):
    drop = np.diff(rows.frames) < 0
    if drop.any():
        r = int(np.argmax(drop)) + 1
        raise StvizError(f"{name}: frames not in increasing order at line {rows.lines[r]} "
                         f"(frame {_fmt_num(rows.frames[r])} after {_fmt_num(rows.frames[r - 1])})")


def _snap(frames):
    """Stride lattice of (M,) frame numbers sorted ascending.

    Returns (stride, offset, k, shift): the most common positive step between
    consecutive distinct frame numbers (1 if there is only one), the lattice
    offset (first frame mod stride), (M,) int lattice index k of each frame
    (nearest point k * stride + offset) and (M,) distance moved.
    """
    distinct = np.unique(frames)
    if distinct.size > 1:
        steps, counts = np.unique(np.round(np.diff(distinct), 9), return_counts=True)
        stride = float(steps[np.argmax(counts)])   # ties: the smallest step
    else:
        stride = 1.0
    offset = float(frames[0] % stride)
    k = np.floor((frames - offset) / stride + 0.5).astype(np.int64)
    shift = np.abs(frames - (k * stride + offset))
    return stride, offset, k, shift


def _check_duplicates(rows, index, codes, ids, stride, name):
    """Two rows of one agent on one frame index (as written, or after snapping)."""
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
        raise StvizError(f"{name}: duplicate rows for agent {agent} at frame {_fmt_num(fa)} "
                         f"(lines {rows.lines[a]} and {rows.lines[b]})")
    raise StvizError(f"{name}: agent {agent}: frames {_fmt_num(fa)} (line {rows.lines[a]}) and "
                     f"{_fmt_num(fb)} (line {rows.lines[b]}) snap to the same frame on the "
                     f"stride-{_fmt_num(stride)} lattice (duplicate rows)")


def _fill_gaps(positions, ids, interpolate, source_frame, name) -> int:
    """Raise on (or, with ``interpolate``, fill) gaps in each agent's presence.

    positions : (F, N, 2), modified in place.  Returns the number of filled cells.
    """
    present = ~np.isnan(positions[..., 0])                     # (F, N)
    n_frames = present.shape[0]
    first = np.argmax(present, axis=0)                         # (N,)
    last = n_frames - 1 - np.argmax(present[::-1], axis=0)     # (N,)
    gappy = np.nonzero(present.sum(axis=0) != last - first + 1)[0]
    if gappy.size == 0:
        return 0
    if not interpolate:
        n = int(gappy[0])
        lo, hi = int(first[n]), int(last[n])
        missing = np.nonzero(~present[lo:hi + 1, n])[0] + lo
        stop = missing[0]
        while stop + 1 <= hi and not present[stop + 1, n]:
            stop += 1
        start = int(missing[0])
        more = f"; {gappy.size - 1} other individual(s) have gaps too" if gappy.size > 1 else ""
        raise StvizError(
            f"{name}: agent {ids[n]} is missing at frames {source_frame(start)}..{source_frame(stop)} "
            f"(frame indices {start}..{stop}) between its frames {source_frame(lo)} and "
            f"{source_frame(hi)}{more}; pass interpolate=True to fill gaps linearly")
    filled = 0
    for n in gappy:
        rows = np.arange(first[n], last[n] + 1)
        known = present[rows, n]
        t_known, t_fill = rows[known], rows[~known]
        for c in range(2):
            positions[t_fill, n, c] = np.interp(t_fill, t_known, positions[t_known, n, c])
        filled += t_fill.size
    return filled


def _is_number(text) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _num(v):
    """A float as int when it is integral (for meta and messages)."""
    v = float(v)
    return int(v) if math.isfinite(v) and v == int(v) else v


def _fmt_num(v) -> str:
    v = _num(v)
    return str(v) if isinstance(v, int) else repr(v)


# ---------------------------------------------------------------------------
# JuPedSim trajectories (SQLite)
# ---------------------------------------------------------------------------

#: Table and columns read_jupedsim needs (JuPedSim's SqliteTrajectoryWriter
#: also writes ori_x, ori_y and the tables metadata, geometry, frame_data).
JUPEDSIM_TABLE = "trajectory_data"
JUPEDSIM_COLUMNS = ("frame", "id", "pos_x", "pos_y")


def read_jupedsim(path, fps=None, interpolate=False) -> Motion:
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
    check_readable(path, "trajectory file")
    if fps is not None:
        fps = _check_fps(fps, name)
    if _peek(path, name, len(SQLITE_MAGIC)) != SQLITE_MAGIC:
        raise StvizError(f"{name}: not a JuPedSim trajectory file (not an SQLite database; "
                         f"JuPedSim's SqliteTrajectoryWriter output starts with {SQLITE_MAGIC!r})")
    try:
        uri = Path(path).resolve().as_uri() + "?mode=ro"
        con = sqlite3.connect(uri, uri=True)
    except (sqlite3.Error, OSError, ValueError) as exc:
        raise StvizError(f"{name}: cannot open SQLite database: {exc}") from exc
    try:
        rows, info = _jupedsim_query(con, name)
    except sqlite3.Error as exc:
        raise StvizError(f"{name}: cannot read SQLite database: {exc}") from exc
    finally:
        con.close()

    if fps is None:
        if info["fps"] is None:
            raise StvizError(f"{name}: JuPedSim file has no fps in its metadata table; pass fps")
        fps = _check_fps(info["fps"], name)

    frames, ids_raw, xy = _jupedsim_arrays(rows, name)
    ids, codes = _codes(ids_raw)
    bad = ~np.isfinite(xy).all(axis=1)
    if bad.any():
        r = int(np.argmax(bad))
        what = "NaN" if np.isnan(xy[r]).any() else "infinite"
        raise StvizError(f"{name}: agent {ids_raw[r]} frame {frames[r]}: {what} position "
                         f"({xy[r, 0]!r}, {xy[r, 1]!r})")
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
    filled = _fill_gaps(positions, ids, interpolate, lambda i: str(frame0 + int(i)), name)
    meta = {"format": "jupedsim", "stride": 1, "frame_offset": 0,
            "snap": {"stride": 1, "max_shift": 0, "rows_moved": 0}, "interpolated": filled,
            "jupedsim": {"version": info["version"], "fps": info["fps"],
                         "geometry_wkt": info["geometry_wkt"]}}
    return Motion(positions, ids, fps, frame0, name, meta)


def _jupedsim_query(con, name):
    """Rows (frame, id, pos_x, pos_y) ordered by frame, id; and the metadata found."""
    tables = {str(r[0]).lower(): str(r[0]) for r in
              con.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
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
            meta = {str(k): v for k, v in con.execute("SELECT key, value FROM metadata")}
            if meta.get("fps") is not None:
                try:
                    info["fps"] = float(meta["fps"])
                except (TypeError, ValueError):
                    raise StvizError(f"{name}: metadata fps {meta['fps']!r} is not a number") from None
            info["version"] = meta.get("version")
    if "geometry" in tables:
        gcols = {str(r[1]).lower() for r in con.execute("PRAGMA table_info(geometry)")}
        if "wkt" in gcols:
            row = con.execute("SELECT wkt FROM geometry LIMIT 1").fetchone()
            info["geometry_wkt"] = None if row is None else str(row[0])
    rows = con.execute(f"SELECT frame, id, pos_x, pos_y FROM {JUPEDSIM_TABLE}").fetchall()
    if not rows:
        raise StvizError(f"{name}: table {JUPEDSIM_TABLE} has no rows (no trajectories)")
    return rows, info


def _jupedsim_arrays(rows, name):
    """(M,) int frames, M int ids, (M, 2) float positions from query rows, sorted by (frame, id)."""
    try:
        data = np.array(rows, dtype=np.float64).reshape(-1, 4)
    except (TypeError, ValueError):
        data = None
    if data is None or np.isnan(data[:, :2]).any():
        for r in rows:                      # name the offending row
            for col, v in zip(JUPEDSIM_COLUMNS, r):
                try:
                    ok = not math.isnan(float(v))
                except (TypeError, ValueError):
                    ok = False
                if not ok and (data is None or col in ("frame", "id")):
                    raise StvizError(f"{name}: {JUPEDSIM_TABLE} row (frame {r[0]!r}, id {r[1]!r}): "
                                     f"{col} {v!r} is not a number")
        raise StvizError(f"{name}: {JUPEDSIM_TABLE} holds values that are not numbers")
    for c, col in enumerate(JUPEDSIM_COLUMNS[:2]):
        v = data[:, c]
        off = ~np.isfinite(v) | (v != np.round(v))
        if off.any():
            r = int(np.argmax(off))
            raise StvizError(f"{name}: {JUPEDSIM_TABLE} row (frame {rows[r][0]!r}, id {rows[r][1]!r}): "
                             f"{col} is not an integer")
    data = data[np.lexsort((data[:, 1], data[:, 0]))]
    frames = data[:, 0].astype(np.int64)
    ids = data[:, 1].astype(np.int64).tolist()
    return frames, ids, data[:, 2:4].copy()


# ---------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------

def write_csv(motion: Motion, path, frame_numbers: str = "index") -> Path:
    """Write ``motion`` as CSV ``frame,agent,x,y``, atomically; return ``Path(path)``.

    One row per present (frame, agent), sorted by frame then by the N order of
    ``motion.ids``.  x and y are written with ``repr`` (shortest exact form),
    so ``read_motion(path, fps=motion.fps)`` gives back bit-equal positions,
    equal ids and equal frame0 -- as it does for anything read_motion returns.
    In general this needs: ids in order of first appearance (the reader's
    order; otherwise they come back permuted, data intact), someone present
    in the first and last rows (empty leading/trailing frames are not
    representable), ids that survive text (ints, or strings that do not all
    look like ints and have no surrounding whitespace), and mostly
    consecutive occupied frames (so the stride read back is 1).

    frame_numbers : 'index' (default) writes ``frame index + motion.frame0``;
        'source' writes the source file's frame numbers
        (``(frame0 + i) * meta['stride'] + meta['frame_offset']``, as recorded by
        :func:`read_motion`), so the file lines up with the original data.

    Refuses (StvizError) to overwrite ``motion.source``.
    """
    path = Path(path)
    if motion.source and _same_file(path, motion.source):
        raise StvizError(f"{path}: refusing to overwrite the source data of this motion; "
                         f"write to another file")
    check_writable(path)
    if frame_numbers == "index":
        def frame_text(i):
            return str(int(i) + motion.frame0)
    elif frame_numbers == "source":
        stride, offset = motion.meta.get("stride"), motion.meta.get("frame_offset")
        if stride is None or offset is None:
            raise StvizError(f"{path}: frame_numbers='source' needs meta['stride'] and "
                             f"meta['frame_offset'] (motion was not read by read_motion)")

        def frame_text(i):
            return _fmt_num((motion.frame0 + int(i)) * stride + offset)
    else:
        raise StvizError(f"{path}: frame_numbers must be 'index' or 'source', got {frame_numbers!r}")

    f_idx, n_idx = np.nonzero(motion.present)                 # row-major: by frame, then N order
    xs = motion.positions[f_idx, n_idx, 0].tolist()
    ys = motion.positions[f_idx, n_idx, 1].tolist()
    ids = [str(a) for a in motion.ids]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    writer.writerows((frame_text(f), ids[n], repr(x), repr(y))
                     for f, n, x, y in zip(f_idx.tolist(), n_idx.tolist(), xs, ys))
    return atomic_write_text(path, buf.getvalue())


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        pass
    try:
        return Path(a).resolve() == Path(b).resolve()
    except (OSError, RuntimeError, ValueError):
        return False
