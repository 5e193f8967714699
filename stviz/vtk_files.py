"""Replace-safe VTK files: an index (``.vtm``, ``.pvd``) and the blocks it names.

An index ``NAME.vtm`` and its blocks are replaced as one step:

1. the blocks are written into a NEW folder ``NAME.vtm.d/v-<token>/`` (made
   with mkdtemp, so unique; ``NAME.vtm.d/`` is created by us with a marker
   file :data:`CONTAINER_MARK`, each version folder holds :data:`VERSION_MARK`),
   every block serialized by VTK in memory (its return value and error events
   checked) and written, size-checked and synced (one syncfs) by Python, so a
   full disk is an ordinary error, never a crash inside VTK's file code;
2. the index naming ``NAME.vtm.d/v-<token>/...`` is written to a temporary
   file in that version folder and renamed over ``NAME.vtm`` (the only step a
   reader can observe);
3. then version folders of ``NAME.vtm.d/`` that carry our marker, are not
   named by the index and are not being written (each writer holds an flock
   on its version's marker) are removed: their .vtp files and marker, then
   the folder if that emptied it.

So a reader, a kill or a full disk sees the old export or the new one, never
a mix.  A folder we did not make is never touched: if ``NAME.vtm.d`` exists
without our marker the write is refused, and a folder ``NAME/`` (the layout
of older stviz versions and of VTK's own writer) is left alone.  A killed
export leaves its unfinished version folder, which the next export of the
same name removes.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import stat
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from solver.errors import StvizError
from solver.io.files import _fsync_dir, atomic_write_bytes, check_output, is_input

try:
    import fcntl
except ImportError:                         # not POSIX: no cross-process locks
    fcntl = None

#: file in NAME.vtm.d/ that says stviz made the folder
CONTAINER_MARK = ".stviz-vtk-blocks"
#: file in each version folder NAME.vtm.d/v-*/ that says stviz made it
VERSION_MARK = ".stviz-vtk-version"
VERSION_PREFIX = "v-"
#: the index as it is written, in the version folder, before its rename
INDEX_TMP = ".index.tmp"
#: test hook: the environment variable naming a step (see checkpoint) at which
#: the process kills itself with SIGKILL, to show an interrupted export is safe
KILL_HOOK = "STVIZ_TEST_KILL_AT"


def checkpoint(step: str) -> None:
    """SIGKILL this process when $STVIZ_TEST_KILL_AT names ``step`` (tests only)."""
    if os.environ.get(KILL_HOOK) == step:
        os.kill(os.getpid(), signal.SIGKILL)


def vtk_bytes(data, name) -> bytes:
    """The XML VTK file of ``data`` (a vtkPolyData), serialized by VTK in memory.

    Binary (base64, zlib-compressed) inline data, so the text is ASCII.  The
    writer's return value and its error events are checked: StvizError
    naming ``name`` if either says it failed.
    """
    from vtkmodules.vtkCommonCore import vtkCommand
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    w = vtkXMLPolyDataWriter()
    errors = []
    w.AddObserver(vtkCommand.ErrorEvent, lambda obj, ev: errors.append(ev))
    w.SetInputData(data)
    w.SetWriteToOutputString(1)
    w.SetDataModeToBinary()
    ok = w.Write()
    text = w.GetOutputString()
    if ok != 1 or errors or not text:
        raise StvizError(f"{name}: VTK could not write this mesh")
    out = text.encode("ascii") if isinstance(text, str) else bytes(text)
    if not out.startswith(b"<?xml") or b"</VTKFile>" not in out[-64:]:
        raise StvizError(f"{name}: VTK wrote an incomplete file")
    return out


def write_file(path: Path, data: bytes, sync=True) -> None:
    """A new file (never an existing one) holding ``data``, size-checked, and
    fsynced unless ``sync`` is False (then :func:`sync_files` must follow)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if sync:
                os.fsync(fh.fileno())
        size = os.stat(path).st_size
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    if size != len(data):
        raise StvizError(f"{path}: cannot write: {size} of {len(data)} bytes written")


def _target(path: Path) -> Path:
    """The file to write for ``path``: a symlink's target (also a dangling one: the
    link is kept), checked by files.check_output."""
    if os.path.islink(path):
        path = Path(os.path.realpath(path))
    return check_output(path)


def sync_files(folder: Path, files) -> None:
    """Make ``files`` (in ``folder``) durable: one syncfs(2) of the folder's
    filesystem where there is one (a per-file fsync costs ~5 ms each: 20 s for
    a 4000-frame .pvd), else an fsync per file."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        fd = os.open(folder, os.O_RDONLY)
        try:
            if libc.syncfs(fd) == 0:
                return
        finally:
            os.close(fd)
    except (OSError, AttributeError):
        pass
    for f in files:
        try:
            fd = os.open(f, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            raise StvizError(f"{f}: cannot write: {exc.strerror or exc}") from exc


def write_single(path, data) -> Path:
    """One .vtp file of ``data`` (vtkPolyData), atomically (files.atomic_write_bytes)."""
    path = Path(path)
    target = _target(path)
    atomic_write_bytes(target, vtk_bytes(data, str(path)))
    return path


def container_of(target: Path) -> Path:
    """NAME.vtm -> NAME.vtm.d, beside it."""
    return target.with_name(target.name + ".d")


def _refuse_container(folder: Path, why: str):
    raise StvizError(f"{folder}: {why}; stviz keeps the blocks of {folder.name[:-2]} there and "
                     f"touches only a folder it made itself: move it away or choose another "
                     f"output name")


def check_block_folder(path) -> None:
    """Refuse (StvizError) an index ``path`` whose block folder NAME.d is taken by
    something stviz did not make, before any work is done."""
    path = Path(path)
    folder = container_of(Path(os.path.realpath(path)) if os.path.islink(path) else path)
    if os.path.lexists(folder):
        _check_container(folder)


def _check_container(folder: Path) -> None:
    try:
        st = os.lstat(folder)
    except OSError as exc:
        raise StvizError(f"{folder}: cannot write: {exc.strerror or exc}") from exc
    if stat.S_ISLNK(st.st_mode):
        _refuse_container(folder, "is a symbolic link")
    if not stat.S_ISDIR(st.st_mode):
        _refuse_container(folder, "exists and is not a folder")
    if not (folder / CONTAINER_MARK).is_file():
        _refuse_container(folder, "exists and was not made by stviz")


def _own_container(folder: Path) -> None:
    """Check ``folder`` is ours, or make it (marker inside, then renamed into place)."""
    for _ in range(2):
        if os.path.lexists(folder):
            _check_container(folder)
            return
        try:
            tmp = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}."))
        except OSError as exc:
            raise StvizError(f"{folder.parent}: cannot write: {exc.strerror or exc}") from exc
        try:
            write_file(tmp / CONTAINER_MARK, _mark(folder.name[:-2]))
            os.chmod(tmp, 0o777 & ~_umask())
            os.rename(tmp, folder)
            return
        except OSError:                          # another export made it first: check it
            shutil.rmtree(tmp, ignore_errors=True)
        except StvizError:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    _refuse_container(folder, "could not be made")


def _mark(index_name: str) -> bytes:
    return json.dumps({"made_by": "stviz", "blocks_of": index_name}).encode() + b"\n"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _locked(path: Path, blocking=True):
    """An exclusive flock on ``path`` (yields False when not blocking and taken)."""
    if fcntl is None:
        yield True
        return
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        yield False
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        yield True
    finally:
        os.close(fd)                              # releases the lock


def referenced_versions(index: Path, folder: Path) -> set | None:
    """Names of the version folders of ``folder`` that the index file names (None:
    the index is unreadable, so nothing may be removed)."""
    try:
        root = ET.parse(index).getroot()
    except FileNotFoundError:
        return set()
    except (OSError, ET.ParseError):
        return None
    out = set()
    for el in root.iter():
        f = el.get("file")
        if f:
            parts = Path(f).parts
            if len(parts) >= 2 and parts[0] == folder.name:
                out.add(parts[1])
    return out


def write_indexed(path, blocks, index_xml) -> Path:
    """Write an index file and its blocks, replace-safe (see the module docstring).

    path      : the index (NAME.vtm or NAME.pvd); a symlink is followed.
    blocks    : iterable of (file name, vtkPolyData) for the version folder.
    index_xml : function(list of the blocks' paths relative to the index's
                folder) -> the index file's bytes.
    Returns Path(path).
    """
    path = Path(path)
    target = _target(path)
    folder = container_of(target)
    _own_container(folder)
    committed = False
    version = None
    with contextlib.ExitStack() as held:
        try:
            # made, marked and locked under the folder's lock, so no cleanup
            # sees it between its mkdir and its marker
            with _locked(folder / CONTAINER_MARK):
                try:
                    version = Path(tempfile.mkdtemp(dir=folder, prefix=VERSION_PREFIX))
                except OSError as exc:
                    raise StvizError(f"{folder}: cannot write: {exc.strerror or exc}") from exc
                write_file(version / VERSION_MARK, _mark(target.name))
                os.chmod(version, 0o777 & ~_umask())
                held.enter_context(_locked(version / VERSION_MARK))   # in progress
            rel, written = [], []
            for name, data in blocks:
                write_file(version / name, vtk_bytes(data, f"{path} ({name})"), sync=False)
                written.append(version / name)
                rel.append(f"{folder.name}/{version.name}/{name}")
                checkpoint("block")
            sync_files(version, written)
            _fsync_dir(version)
            checkpoint("before-index")
            text = index_xml(rel)
            # the index's temporary file lives in our version folder, so a kill
            # leaves nothing beside the user's files (the next export clears it)
            tmp = version / INDEX_TMP
            write_file(tmp, text)
            try:
                os.chmod(tmp, os.stat(target).st_mode & 0o7777)     # keep the old index's mode
            except FileNotFoundError:
                os.chmod(tmp, 0o666 & ~_umask())
            checkpoint("index-written")
            with _locked(folder / CONTAINER_MARK):     # commit and cleanup, one at a time
                try:
                    os.replace(tmp, target)
                except OSError as exc:
                    raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
                committed = True
                _fsync_dir(target.parent)
                checkpoint("after-index")
                _remove_old(target, folder, keep=version.name)
        except BaseException:
            if version is not None and not committed:
                shutil.rmtree(version, ignore_errors=True)
            raise
    return path


def _remove_old(index: Path, folder: Path, keep: str) -> None:
    """Remove our unreferenced, finished version folders in ``folder``."""
    used = referenced_versions(index, folder)
    if used is None:
        return
    for entry in sorted(os.listdir(folder)):
        if entry in used or entry == keep or not entry.startswith(VERSION_PREFIX):
            continue
        old = folder / entry
        if not old.is_dir() or old.is_symlink():
            continue
        mark = old / VERSION_MARK
        if not mark.is_file():
            with contextlib.suppress(OSError):
                old.rmdir()                          # killed before its marker: empty
            continue
        with _locked(mark, blocking=False) as free:
            if not free:
                continue                             # another export is writing it
            _remove_version(old)
            checkpoint("cleanup")


def _remove_version(old: Path) -> None:
    """Remove the files an export writes into a version folder (its .vtp blocks and
    marker), then the folder if that emptied it: anything else put there stays."""
    for p in old.iterdir():
        ours = p.name in (VERSION_MARK, INDEX_TMP) or p.suffix == ".vtp"
        if ours and p.is_file() and not p.is_symlink() and not is_input(p):
            with contextlib.suppress(OSError):
                p.unlink()
    with contextlib.suppress(OSError):
        old.rmdir()


def multiblock_xml(names, files) -> bytes:
    """A .vtm index: one DataSet per (block name, file)."""
    root = ET.Element("VTKFile", type="vtkMultiBlockDataSet", version="1.0",
                      byte_order="LittleEndian", header_type="UInt64")
    mb = ET.SubElement(root, "vtkMultiBlockDataSet")
    for k, (name, f) in enumerate(zip(names, files)):
        ET.SubElement(mb, "DataSet", index=str(k), name=name, file=f)
    return _xml(root)


def collection_xml(times, files) -> bytes:
    """A .pvd index: one DataSet per (time step, file)."""
    root = ET.Element("VTKFile", type="Collection", version="1.0",
                      byte_order="LittleEndian", header_type="UInt64")
    col = ET.SubElement(root, "Collection")
    for t, f in zip(times, files):
        ET.SubElement(col, "DataSet", timestep=repr(float(t)), group="", part="0", file=f)
    return _xml(root)


def _xml(root) -> bytes:
    ET.indent(root)
    return b'<?xml version="1.0"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
