"""File handling shared by every reader and writer.

* Atomic writes: to a temporary file in the target's directory, fsynced, then
  ``os.replace``d over the target, so a reader never sees a half-written file.
* The never-over-an-input rule: every file a reader opens is remembered; no
  write of this process may replace one of them (the scene, a review, a
  source, an edits file), and no write may replace something that is not a
  regular file (a device, a FIFO, a directory).
* Reading: regular files only (a FIFO would block, a device never ends), gzip
  and xz undone by their magic bytes, streamed in blocks of whole lines
  (:class:`TextBlocks`) so a file of any size is read in bounded memory.
* Read limits (:func:`read_limits`): at most ``max_rows`` data rows
  (default :data:`MAX_ROWS`) and ``max_bytes`` decompressed bytes of a gzip or
  xz file (default :data:`MAX_BYTES`) per file, and lines of at most
  :data:`MAX_LINE` bytes, and at most ``max_rows`` + :data:`MAX_OTHER_LINES`
  lines in all (blank and comment lines count) and :data:`MAX_BLANK_BYTES` of
  blank lines; a file beyond them is refused
  naming the limit and how to raise it, after reading no more than the limit.  A ``progress``
  callback ``progress(name, done, total, unit)`` hears how far a read is.
* Long writes report progress per chunk of frames (:func:`progress_chunks`).
"""
from __future__ import annotations

import contextlib
import contextvars
import gzip
import lzma
import os
import stat
import tempfile
import zlib
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import StvizError

#: First bytes of a gzip stream, an xz stream and an SQLite 3 database file.
GZIP_MAGIC = b"\x1f\x8b"
XZ_MAGIC = b"\xfd7zXZ\x00"
SQLITE_MAGIC = b"SQLite format 3\x00"

#: Default largest number of data rows one file may have (about 300 MB of CSV;
#: the rows of one file take ~40 bytes each in memory).
MAX_ROWS = 10_000_000
#: Default largest decompressed size (bytes) of a gzip or xz file: a 145 KB
#: gzip bomb inflates to 150 MB, a 4 MB one to 4 GB.
MAX_BYTES = 4 << 30
#: Longest line (bytes) a text reader accepts.
MAX_LINE = 1 << 20
#: Lines other than data rows (blank lines, comments, headers) a file may have
#: beyond ``max_rows``: a file of nothing but blank lines stops there.
MAX_OTHER_LINES = 1_000_000
#: Bytes of blank lines (whitespace only, in blocks of their own) a file may have.
MAX_BLANK_BYTES = 64 << 20
#: Bytes of decompressed text handed to a parser at a time.
BLOCK_BYTES = 8 << 20


@dataclass(frozen=True)
class ReadLimits:
    """Bounds of one read: max_rows data rows, max_bytes decompressed bytes (None:
    no bound), and progress(name, done, total, unit) or None."""
    max_rows: int | None = MAX_ROWS
    max_bytes: int | None = MAX_BYTES
    progress: object = None


_LIMITS = contextvars.ContextVar("stviz_read_limits", default=ReadLimits())
_KEEP = object()


def current_limits() -> ReadLimits:
    """The read limits in force (see :func:`read_limits`)."""
    return _LIMITS.get()


@contextlib.contextmanager
def read_limits(max_rows=_KEEP, max_bytes=_KEEP, progress=_KEEP):
    """Within the block, every read (read_motion, scene loading) uses these bounds
    instead of the defaults: ``max_rows`` / ``max_bytes`` an int or None (no
    bound), ``progress`` a callable ``progress(name, done, total, unit)`` (unit
    'bytes' of the file as stored, or 'rows' where the size is unknown).

    >>> with read_limits(max_rows=50_000_000) as limits:   # e.g. around load_scene(...)
    ...     limits.max_rows
    50000000
    """
    changes = {k: v for k, v in (("max_rows", max_rows), ("max_bytes", max_bytes),
                                 ("progress", progress)) if v is not _KEEP}
    for k in ("max_rows", "max_bytes"):
        v = changes.get(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise StvizError(f"{k} must be an integer >= 1 or None (no limit), got {v!r}")
    token = _LIMITS.set(replace(_LIMITS.get(), **changes))
    try:
        yield _LIMITS.get()
    finally:
        _LIMITS.reset(token)


def too_many_rows(name, limit, line) -> StvizError:
    """The refusal of row limit+1 at `line` (a line number, or a str: "row 12")."""
    at = line if isinstance(line, str) else f"line {line}"
    return StvizError(f"{name}: more than {limit} data rows (at {at}); the limit guards "
                      f"against runaway files: pass max_rows= to read_motion, or --max-rows N "
                      f"(0: no limit) on the command line")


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
    path to write: a symlink's target, so the link is kept.  The whole rule is
    :func:`check_target`'s."""
    return check_target(path, replacing=replacing)


# What a write may replace: one decision, check_target, that every writer
# (atomic_write_bytes, atomic_path, open_log) and every command's early check
# makes.  writes_within() confines the writes of a block to one folder.
_WITHIN = contextvars.ContextVar("stviz_writes_within", default=None)
#: Where a write never goes, however the path is spelled (/dev/stdout, /proc/self/fd/1);
#: /dev/shm is a file system like any other.
_NOT_FILES = ("/dev/", "/proc/")
_FILES_IN_DEV = ("/dev/shm/",)


@contextlib.contextmanager
def writes_within(folder):
    """Within the block every write of this thread (check_target, hence every
    atomic write and check_output_folder) must resolve -- symbolic links
    followed -- inside `folder`; one that would not is refused before anything
    is written.  A review's output folder is such a folder: a symlink in it
    leading out (a scene folder, a picture) is refused, never followed.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with writes_within(d):
    ...     check_target(d / ".." / "elsewhere.png")
    Traceback (most recent call last):
    ...
    solver.errors.StvizError: ...: refusing to write outside the output folder ...
    """
    token = _WITHIN.set(os.path.realpath(folder))
    try:
        yield Path(folder)
    finally:
        _WITHIN.reset(token)


def _inside(real: str, root: str) -> bool:
    return real == root or real.startswith(root.rstrip(os.sep) + os.sep)


def _check_within(path, what="file") -> None:
    root = _WITHIN.get()
    if root is None:
        return
    real = os.path.realpath(path)
    if not _inside(real, root):
        via = " (through a symbolic link)" if real != os.path.abspath(path) else ""
        raise StvizError(f"{path}: refusing to write outside the output folder {root}{via}: "
                         f"the {what} would be {real}; remove the link or choose another folder")


def _the(what) -> str:
    """' the trace file' in "refusing to write the trace file: ..." ('' for an output)."""
    return "" if what in ("output", None) else f" the {what}"


def _not_a_device_path(path, what=None) -> None:
    for p in (os.path.abspath(path), os.path.realpath(path)):
        if p.startswith(_NOT_FILES) and not p.startswith(_FILES_IN_DEV):
            raise StvizError(f"{path}: refusing to write{_the(what)}: a device or process file "
                             f"({p}), not a file on disk; give a file name")


def check_target(path, suffixes=None, *, source=None, replacing=None, probe=False,
                 inputs=(), what="output") -> Path:
    """The one decision of what a write may replace; StvizError naming the path
    and the reason when it may not.  Refused:

    * a name whose suffix is not one of ``suffixes`` (when given; any case);
    * anything under /dev or /proc however spelled (/dev/stdout, /proc/self/fd/1);
    * an existing target that is not a regular file (a directory, a device, a
      FIFO, a socket), that is a file this process read as input (the scene, a
      review, source data, an edits file -- by device and inode, so every
      spelling, symbolic link and hard link is caught) or one of ``inputs``
      (files the command is about to read) unless it is ``replacing``, that
      is ``source`` (the data a motion came from, read by
      another process), that nobody may write (no write permission bit), or
      that has an SQLite ``-wal`` / ``-journal`` file beside it (replacing the
      database would pair it with another database's journal);
    * inside :func:`writes_within`, a target that resolves outside the folder;
    * with ``probe``, a target whose folder is missing or cannot be written
      (shown by creating and removing a file in it): a command checks its
      output so before its long run.

    Returns the path to write: a symlink's target, so the link is kept.
    """
    path = Path(path)
    _not_a_device_path(path, what)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise StvizError(f"{path}: cannot write{_the(what)}: {exc.strerror or exc}") from exc
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise StvizError(f"{path}: refusing to write{_the(what)}: {kind}")
        read = (st.st_dev, st.st_ino) in _INPUTS or any(i is not None and same_file(path, i)
                                                        for i in inputs)
        if read and not (replacing is not None and same_file(path, replacing)):
            raise StvizError(f"{path}: refusing to write over a file this command read "
                             f"(scene, review, source data or edits); choose another {what}")
        if source and same_file(path, source):
            raise StvizError(f"{path}: refusing to overwrite the source data of this motion; "
                             f"write to another file")
        if not st.st_mode & 0o222:
            raise StvizError(f"{path}: refusing to replace a read-only file (no write permission "
                             f"for anyone); make it writable or choose another {what}")
        for tail in ("-wal", "-journal"):
            if os.path.lexists(f"{path}{tail}"):
                raise StvizError(f"{path}: refusing to replace an SQLite database with "
                                 f"{path.name}{tail} beside it (in use, or not closed cleanly); "
                                 f"choose another {what}")
    if suffixes is not None:
        known = sorted({str(s).lower() for s in suffixes})
        suffix = path.suffix.lower()
        if suffix not in known:
            raise StvizError(f"{path}: unknown {what} format {suffix or '(no suffix)'!r} "
                             f"(known: {', '.join(known)})")
    _check_within(path, what)
    target = Path(os.path.realpath(path)) if os.path.islink(path) else path
    if probe:
        _probe_folder(target.parent if str(target.parent) else Path("."), path, what)
    return target


def _probe_folder(folder: Path, path, what=None) -> None:
    """The folder exists, takes a name that long, and a file can be created (and
    removed) in it."""
    if not folder.is_dir():
        why = "is not a folder" if folder.exists() else "does not exist"
        raise StvizError(f"{path}: cannot write{_the(what)}: the folder {folder} {why}")
    try:
        most = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        most = 255
    if len(os.fsencode(Path(path).name)) > most:
        raise StvizError(f"{path}: cannot write{_the(what)}: the name is longer than the "
                         f"{most} bytes a file name may have here")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".stviz-write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise StvizError(f"{path}: cannot write{_the(what)} into the folder {folder}: "
                         f"{exc.strerror or exc}") from None


def check_output_folder(path, what="output folder") -> Path:
    """A folder to write files into: created if missing (with its parents), and
    shown writable by creating and removing a file in it, so a command can fail
    before its long run rather than after it (a read-only filesystem, a file in
    the way, no permission).  Inside :func:`writes_within`, it must resolve
    inside that folder.  StvizError names the folder."""
    path = Path(path)
    _not_a_device_path(path)
    _check_within(path, what)
    if path.exists() and not path.is_dir():
        raise StvizError(f"{path}: the {what} must be a folder, and this is a file")
    try:
        path.mkdir(parents=True, exist_ok=True)
        _check_within(path, what)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".stviz-write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise StvizError(f"{path}: cannot write into the {what}: {exc.strerror or exc}") from None
    return path


def open_log(path, accept, what="log file", check_only=False, inputs=()):
    """A log written line by line while a session runs (a trace a driver reads as
    it grows, so not atomic), opened for appending; None with ``check_only``
    (the same checks, nothing created: a command's early check).

    The target passes :func:`check_target` (never an input, a device, a FIFO,
    a directory).  A missing file is created; an existing one is appended to
    only when it is empty or ``accept(first_bytes)`` says it is a log of ours
    (a previous trace), and when it has no other hard link (appending would
    change the other names too).  The open file is checked again (fstat), so
    nothing swapped in between the check and the open is written."""
    path = Path(path)
    target = check_target(path, what=what, inputs=inputs)

    def judge(st, head):
        if not stat.S_ISREG(st.st_mode):
            raise StvizError(f"{path}: refusing to write the {what}: not a regular file")
        if (st.st_dev, st.st_ino) in _INPUTS:
            raise StvizError(f"{path}: refusing to write the {what} into a file this command read "
                             f"(scene, review, source data or edits); choose another file")
        if st.st_nlink > 1:
            raise StvizError(f"{path}: refusing to append the {what} to a file with "
                             f"{st.st_nlink - 1} other hard link(s); choose another file")
        if st.st_size and not accept(head):
            raise StvizError(f"{path}: exists and is not a {what} of stviz; refusing to append "
                             f"to it: remove it or choose another file")

    if check_only:
        try:
            st = os.stat(target)
        except FileNotFoundError:
            _probe_folder(target.parent if str(target.parent) else Path("."), path, what)
            return None
        except OSError as exc:
            raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
        judge(st, peek(target, str(path), 4096) if st.st_size else b"")
        return None
    flags = os.O_RDWR | os.O_APPEND | os.O_CREAT | getattr(os, "O_NONBLOCK", 0) | \
        getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(target, flags, 0o666)
    except OSError as exc:
        raise StvizError(f"{path}: cannot write the {what}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        judge(st, os.pread(fd, 4096, 0) if stat.S_ISREG(st.st_mode) and st.st_size else b"")
        return os.fdopen(fd, "a", encoding="utf-8")
    except BaseException:
        os.close(fd)
        raise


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
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{_short(path.name)}.", suffix=".tmp")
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


@contextmanager
def atomic_path(path, replacing=None):
    """For writers that need a file name (a video encoder, SQLite, USD): yields a
    temporary path in the target's directory; when the block ends without an
    error it is fsynced and renamed over `path` (checked like atomic_write_bytes),
    else removed.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "out.bin") as tmp:
    ...     _ = tmp.write_bytes(b"data")
    >>> (d / "out.bin").read_bytes(), sorted(p.name for p in d.iterdir())
    (b'data', ['out.bin'])
    """
    given = Path(path)
    path = check_writable(given, replacing)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{_short(path.name)}.",
                                   suffix=_short(path.suffix) or ".tmp")
        os.close(fd)
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    tmp = Path(tmp)
    try:
        mode = os.stat(path).st_mode & 0o7777
    except OSError:
        mode = 0o666 & ~_umask()
    try:
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    finally:
        if tmp.exists():
            try:
                tmp.unlink()
            except OSError:
                pass
    _fsync_dir(directory)


def atomic_write_text(path, text: str, encoding: str = "utf-8", replacing=None) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Newlines are written exactly as they appear in ``text`` (no platform
    translation).
    """
    return atomic_write_bytes(path, text.encode(encoding), replacing=replacing)


def _short(name: str, most: int = 64) -> str:
    """`name` cut to at most `most` bytes: a temporary file's name stays within the
    file system's limit however long the target's name is."""
    while len(os.fsencode(name)) > most:
        name = name[:-1]
    return name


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



def read_text(path, name, limits: ReadLimits | None = None) -> str:
    """The file's text (UTF-8, BOM dropped, newlines kept); gzip or xz is undone
    first, within the read limits (whole text in memory: for small files)."""
    return "".join(text for _, text in TextBlocks(path, name, limits).texts())


def read_bytes(path, name, limits: ReadLimits | None = None) -> bytes:
    """The whole file (gzip or xz undone; for formats parsed whole, such as JSON):
    at most ``limits.max_bytes`` bytes whether compressed or not, no line limit."""
    blocks = TextBlocks(path, name, limits)
    limit = blocks.limits.max_bytes
    parts, size = [], 0
    for piece in blocks._chunks():
        size += len(piece)
        if limit is not None and size > limit:
            raise StvizError(f"{name}: more than {limit} bytes; the limit guards against runaway "
                             f"files: pass max_bytes= to read_motion, or --max-bytes N (0: no "
                             f"limit) on the command line")
        parts.append(piece)
    return b"".join(parts)


class TextBlocks:
    """The text of a file as blocks of whole lines, read in bounded memory.

    Iterating gives ``(line, data)``: ``data`` is bytes of one or more whole
    lines (UTF-8 checked, BOM dropped; the last line may lack its newline) and
    ``line`` the 1-based number of its first line.  gzip and xz are undone by
    their magic bytes, at most ``limits.max_bytes`` of decompressed data; a
    line longer than MAX_LINE bytes is refused; ``limits.progress`` hears the
    bytes of the stored file read so far.  With ``quotes``, a block never ends
    inside a double-quoted field (CSV).  Line ends \\n, \\r\\n and a bare \\r
    are all one newline (b"\\n" in the blocks).
    """

    def __init__(self, path, name, limits: ReadLimits | None = None, quotes=False,
                 block_bytes=BLOCK_BYTES):
        self.path, self.name = path, name
        self.limits = limits or current_limits()
        self.quotes = quotes
        self.block_bytes = block_bytes
        self.total = None
        self.packed = None
        self.blank = 0

    def _open(self):
        try:
            raw = open(self.path, "rb")
        except OSError as exc:
            raise StvizError(f"{self.name}: cannot read: {exc.strerror or exc}") from exc
        try:
            self.total = os.fstat(raw.fileno()).st_size
            head = raw.read(len(XZ_MAGIC))
            raw.seek(0)
        except OSError as exc:
            raw.close()
            raise StvizError(f"{self.name}: cannot read: {exc.strerror or exc}") from exc
        if head.startswith(GZIP_MAGIC):
            self.packed = "gzip"
            return raw, gzip.GzipFile(fileobj=raw, mode="rb")
        if head.startswith(XZ_MAGIC):
            self.packed = "xz"
            return raw, lzma.LZMAFile(raw, mode="rb")
        return raw, raw

    def _chunks(self):
        """Decompressed bytes in pieces, within max_bytes."""
        raw, stream = self._open()
        limit = self.limits.max_bytes if self.packed else None
        progress = self.limits.progress
        done = 0
        try:
            while True:
                try:
                    piece = stream.read(self.block_bytes)
                except (OSError, EOFError, ValueError, zlib.error, lzma.LZMAError) as exc:
                    if self.packed:
                        raise StvizError(f"{self.name}: corrupt {self.packed} data: {exc}") from exc
                    raise StvizError(f"{self.name}: cannot read: {getattr(exc, 'strerror', None) or exc}") from exc
                if not piece:
                    break
                done += len(piece)
                if limit is not None and done > limit:
                    raise StvizError(
                        f"{self.name}: more than {limit} bytes of decompressed {self.packed} data "
                        f"(the file has {self.total}); the limit guards against decompression "
                        f"bombs: pass max_bytes= to read_motion, or --max-bytes N (0: no limit) "
                        f"on the command line")
                if progress is not None:
                    try:
                        at = raw.tell()
                    except (OSError, ValueError):
                        at = self.total
                    progress(self.name, min(at, self.total), self.total, "bytes")
                yield piece
        finally:
            stream.close()
            raw.close()

    def __iter__(self):
        line = 1
        carry = b""
        first = True
        held = b""                               # a trailing CR: maybe half a CRLF
        inside = False                           # (quotes) the piece starts inside a quoted field
        max_lines = self.max_lines()
        for piece in self._chunks():
            if first:
                if piece.startswith(b"\xef\xbb\xbf"):
                    piece = piece[3:]
                first = False
            if held:
                piece, held = held + piece, b""
            if b"\r" in piece and piece.endswith(b"\r"):
                piece, held = piece[:-1], b"\r"
            if self.quotes and (inside or b'"' in piece):
                piece, inside = _newlines_outside_quotes(piece, inside)
            elif b"\r" in piece:
                piece = piece.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
            buf = carry + piece if carry else piece
            cut = self._cut(buf)
            if cut < 0:
                if len(buf) > MAX_LINE:
                    raise StvizError(f"{self.name}: line {line} is longer than {MAX_LINE} bytes"
                                     + (" (an unclosed quote?)" if self.quotes and b'"' in buf else "")
                                     + "; not a trajectory file")
                carry = buf
                continue
            block, carry = buf[:cut + 1], buf[cut + 1:]
            if len(carry) > MAX_LINE:
                at = line + block.count(b"\n")
                raise StvizError(f"{self.name}: line {at} is longer than {MAX_LINE} bytes; "
                                 f"not a trajectory file")
            self._check_utf8(block, line)
            yield from self._within(line, block, max_lines)
            line += block.count(b"\n")
        carry += b"\n" if held else b""
        if carry:
            self._check_utf8(carry, line)
            yield from self._within(line, carry, max_lines)

    def _within(self, line, block, max_lines):
        """The block, or the part of it within max_lines and then the refusal (so a
        reader meets its row limit first when the rows are dense)."""
        if max_lines is None or line - 1 + block.count(b"\n") <= max_lines:
            if block.isspace():                       # blank lines: not handed on, but bounded
                self.blank += len(block)
                if self.blank > MAX_BLANK_BYTES:
                    raise StvizError(f"{self.name}: more than {MAX_BLANK_BYTES} bytes of blank "
                                     f"lines (by line {line}); not a trajectory file")
                return
            yield line, block
            return
        keep = max_lines - line + 1                   # lines of this block still allowed
        if keep > 0:
            ends = np.flatnonzero(np.frombuffer(block, np.uint8) == 10)
            yield line, block[:int(ends[keep - 1]) + 1]
        raise self.too_many_lines(max_lines)

    def max_lines(self):
        """Most lines a file may have (blank and comment lines count): max_rows data
        rows plus MAX_OTHER_LINES others; None without a row limit."""
        rows = self.limits.max_rows
        return None if rows is None else rows + MAX_OTHER_LINES

    def too_many_lines(self, max_lines) -> StvizError:
        return StvizError(
            f"{self.name}: more than {max_lines} lines (max_rows = {self.limits.max_rows} data "
            f"rows plus {MAX_OTHER_LINES} blank, comment or header lines); the limit guards "
            f"against runaway files: pass max_rows= to read_motion, or --max-rows N (0: no "
            f"limit) on the command line")

    def _cut(self, buf) -> int:
        """Index of the newline that ends the last whole line to hand on (-1: none)."""
        cut = buf.rfind(b"\n")
        if not self.quotes or cut < 0 or b'"' not in buf:
            return cut
        # a block must hold an even number of quotes: end it at a newline outside a field
        while cut >= 0 and buf.count(b'"', 0, cut) % 2:
            cut = buf.rfind(b"\n", 0, cut)
        return cut

    def _check_utf8(self, block, line):
        try:
            block.decode("utf-8")
        except UnicodeDecodeError as exc:
            where = " of the decompressed data" if self.packed else ""
            at = line + block.count(b"\n", 0, exc.start)
            raise StvizError(f"{self.name}: not a UTF-8 text file ({exc.reason} on line "
                             f"{at}{where})") from None

    def texts(self):
        """(line, str) blocks."""
        for line, block in self:
            yield line, block.decode("utf-8")


def _newlines_outside_quotes(piece, inside):
    """`piece` with \r\n and \r made \n outside double-quoted fields (inside one a
    \r is part of the value: an id "cr\rx"), and whether it ends inside one."""
    parts = piece.split(b'"')
    for i in range(1 if inside else 0, len(parts), 2):
        if b"\r" in parts[i]:
            parts[i] = parts[i].replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return b'"'.join(parts), inside ^ bool((len(parts) - 1) % 2)


def peek(path, name, n) -> bytes:
    """The first ``n`` bytes of the file (fewer if it is shorter)."""
    try:
        with open(path, "rb") as fh:
            return fh.read(n)
    except OSError as exc:
        raise StvizError(f"{name}: cannot read: {exc.strerror or exc}") from exc



#: Files SQLite keeps beside a database: a WAL, its shared-memory index, a rollback journal.
SQLITE_COMPANIONS = ("-wal", "-shm", "-journal")


@contextmanager
def sqlite_unchanged(path, name=None):
    """A path from which the SQLite database `path` can be read, by any reader
    (PedPy's included), without changing it or the files beside it.

    SQLite changes what it opens: a WAL-mode database's last connection
    checkpoints the ``-wal`` file into it and deletes the ``-wal`` and
    ``-shm``; a hot ``-journal`` is rolled back into it; even a read-only
    connection writes the ``-shm`` index.  So a WAL-mode database (header
    bytes 18-19), or one with any of those files beside it, is copied with
    its ``-wal`` and ``-journal`` into a private temporary folder and the copy
    is read (what it holds is what a reader of the original sees, rows only
    in the WAL included); a rollback-mode database with nothing beside it is
    read in place (reading it writes nothing)."""
    import shutil
    name = name or str(path)
    path = Path(path)
    head = peek(path, name, 100)
    wal = len(head) >= 20 and 2 in (head[18], head[19])
    beside = [t for t in SQLITE_COMPANIONS if os.path.lexists(f"{path}{t}")]
    if not wal and not beside:
        yield path
        return
    with tempfile.TemporaryDirectory(prefix="stviz-sqlite-") as tmp:
        copy = Path(tmp) / (path.name or "database")
        try:
            shutil.copyfile(path, copy)
            for t in ("-wal", "-journal"):
                if t in beside and os.path.isfile(f"{path}{t}"):
                    shutil.copyfile(f"{path}{t}", f"{copy}{t}")
        except OSError as exc:
            raise StvizError(f"{name}: cannot read this SQLite database without changing it: "
                             f"copying it to {tmp} failed ({exc.strerror or exc})") from None
        yield copy


def same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        pass
    try:
        return Path(a).resolve() == Path(b).resolve()
    except (OSError, RuntimeError, ValueError):
        return False



def progress_chunks(total: int, progress=None, size: int = 256):
    """(start, stop) ranges over ``total`` frames for a writer's loop, calling
    ``progress(done, total)`` before the first and after each range."""
    if progress is not None:
        progress(0, total)
    for start in range(0, total, size):
        stop = min(total, start + size)
        yield start, stop
        if progress is not None:
            progress(stop, total)


def check_output(path, source=None, replacing=None) -> Path:
    """:func:`check_target` refusing ``source`` (the file a motion was read
    from, possibly by another process) too.  Returns the path to write."""
    return check_target(path, source=source, replacing=replacing)
