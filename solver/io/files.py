"""File handling shared by every reader and writer (reading within bounds is
solver.io.reading's).

* Atomic writes: to a temporary file in the target's directory, fsynced, then
  ``os.replace``d over the target, so a reader never sees a half-written file.
* The never-over-an-input rule: every file a reader opens is remembered; no
  write of this process may replace one of them (the scene, a review, a
  source, an older edits file), and no write may replace something that is not a
  regular file (a device, a FIFO, a directory).
* Reading: regular files only (:func:`check_readable`).
* Long writes report progress per chunk of frames (:func:`progress_chunks`).
"""
from __future__ import annotations

import contextlib
import contextvars
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..errors import StvizError
from .reading import peek

# Every file a reader opens is remembered (by device and inode, and by resolved
# path); no write of this process may replace one of them.  One home for the
# never-over-an-input rule: the scene, a review, a source, an older edits file.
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
      review, source data, an older edits file -- by device and inode, so every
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
                             f"(scene, review, source data or an older edits file); choose another {what}")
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
                             f"(scene, review, source data or an older edits file); choose another file")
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
