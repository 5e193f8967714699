"""File handling shared by every reader and writer.

* Atomic writes: to a temporary file in the target's directory, fsynced, then
  ``os.replace``d over the target, so a reader never sees a half-written file.
* The never-over-an-input rule: every file a reader opens is remembered; no
  write of this process may replace one of them (the scene, a review, a
  source, an edits file), and no write may replace something that is not a
  regular file (a device, a FIFO, a directory).
* Reading: regular files only (a FIFO would block, a device never ends), gzip
  and xz undone by their magic bytes.
* Long writes report progress per chunk of frames (:func:`progress_chunks`).
"""
from __future__ import annotations

import gzip
import lzma
import os
import stat
import tempfile
import zlib
from contextlib import contextmanager
from pathlib import Path

from ..errors import StvizError

#: First bytes of a gzip stream, an xz stream and an SQLite 3 database file.
GZIP_MAGIC = b"\x1f\x8b"
XZ_MAGIC = b"\xfd7zXZ\x00"
SQLITE_MAGIC = b"SQLite format 3\x00"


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
    if (st.st_dev, st.st_ino) in _INPUTS and not (replacing is not None and same_file(path, replacing)):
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
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=path.suffix or ".tmp")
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



def read_text(path, name) -> str:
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


def peek(path, name, n) -> bytes:
    """The first ``n`` bytes of the file (fewer if it is shorter)."""
    try:
        with open(path, "rb") as fh:
            return fh.read(n)
    except OSError as exc:
        raise StvizError(f"{name}: cannot read: {exc.strerror or exc}") from exc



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
    """:func:`check_writable`, and refuse ``source`` (the file a motion was read
    from, possibly by another process) as the target.  Returns the path to write."""
    if source and same_file(path, source):
        raise StvizError(f"{path}: refusing to overwrite the source data of this motion; "
                         f"write to another file")
    return check_writable(path, replacing)
