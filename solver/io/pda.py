"""Pedestrian Dynamics Data Archive (ped.fz-juelich.de/da) HDF5: dataset
``trajectory`` (fields id, frame, x, y[, z], metres) with attribute ``fps``;
the walkable area (root attribute ``wkt_geometry``) is kept in
``meta['walkable_wkt']`` (None when absent).  The layout is PedPy's
(``load_trajectory_from_ped_data_archive_hdf5``); the file is read here with
h5py, bounded, because an HDF5 file can point anywhere:

* the file never makes the reader open another file: external links, soft
  links, virtual datasets and external storage are refused (a link to
  ``/dev/zero``, storage in ``/etc/passwd``);
* before reading, rows (``shape``) are checked against ``max_rows`` and
  rows x row size against ``max_bytes`` (reading.read_limits), one chunk's size
  against :data:`MAX_CHUNK_BYTES` and the filters against the built-in ones,
  so a gzip-compressed dataset of 1.5e8 rows or a huge declared shape costs
  nothing; then the four fields are read in blocks of :data:`BLOCK_ROWS`.
"""
from __future__ import annotations

import types

import numpy as np

from ..errors import StvizError
from ..validate import show
from .files import check_readable
from .reading import current_limits
from .pedpy_data import INTEROP_HINT, check_columns, motion_from_trajectory_data

FORMAT = "pda"
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
#: The fields read (PedPy's ID_COL, FRAME_COL, X_COL, Y_COL).
FIELDS = ("id", "frame", "x", "y")
#: Rows read from the dataset at a time.
BLOCK_ROWS = 1 << 20
#: Largest chunk (bytes, decompressed) of a chunked dataset: HDF5 inflates a
#: chunk whole to read any row of it.
MAX_CHUNK_BYTES = 256 << 20
#: Longest walkable-area WKT read (characters).
MAX_WKT = 16 << 20


def looks_like(head: bytes, name: str) -> bool:
    return head.startswith(HDF5_MAGIC)


def _h5py(name):
    try:
        import h5py
    except ImportError:
        raise StvizError(f"{name}: reading a PDA HDF5 file needs h5py, which is not installed "
                         f"({INTEROP_HINT})") from None
    return h5py


def read_pda(path, fps=None, interpolate=False):
    """``fps`` given must agree with the dataset's fps attribute."""
    name = str(path)
    check_readable(path, "trajectory file")
    h5py = _h5py(name)
    try:
        fh = h5py.File(path, "r")
    except (OSError, ValueError) as exc:
        raise StvizError(f"{name}: cannot read PDA HDF5 file: not an HDF5 file "
                         f"({_h5_reason(exc)})") from None
    try:
        with fh:
            data, file_fps = _read_trajectory(fh, name, h5py)
            wkt = _walkable_wkt(fh, name, h5py)
    except StvizError:
        raise
    except (OSError, ValueError, TypeError, KeyError, RuntimeError) as exc:
        raise StvizError(f"{name}: cannot read PDA HDF5 file: {_h5_reason(exc)}") from None
    traj = types.SimpleNamespace(data=data, frame_rate=file_fps)
    return motion_from_trajectory_data(traj, name, FORMAT, fps=fps, interpolate=interpolate,
                                       meta={"walkable_wkt": wkt})


def _h5_reason(exc) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text[:300]


def _bad(name, what) -> StvizError:
    return StvizError(f"{name}: cannot read PDA HDF5 file: {what}")


def _hard_link(fh, key, name, h5py, what):
    """The object at root ``key`` if it is a hard link in this file, else None (absent);
    refuses links that lead elsewhere."""
    link = fh.get(key, getlink=True)
    if link is None:
        return None
    if isinstance(link, h5py.ExternalLink):
        raise _bad(name, f"{what} is an external link to {show(link.filename)}; a PDA file "
                         f"must not make the reader open other files")
    if isinstance(link, h5py.SoftLink):
        raise _bad(name, f"{what} is a soft link to {show(link.path)}; PDA files keep it as "
                         f"a dataset at the root")
    if not isinstance(link, h5py.HardLink):
        raise _bad(name, f"{what} is a link of an unknown kind")
    return fh[key]


def _read_trajectory(fh, name, h5py):
    """(DataFrame id, frame, x, y as float64, fps) of the ``trajectory`` dataset, bounded."""
    import pandas as pd
    ds = _hard_link(fh, "trajectory", name, h5py, "'trajectory'")
    if ds is None:
        raise _bad(name, "it does not contain a 'trajectory' dataset (a PDA file's data)")
    if not isinstance(ds, h5py.Dataset):
        raise _bad(name, "'trajectory' is a group, not a dataset")
    if ds.is_virtual:
        raise _bad(name, "'trajectory' is a virtual dataset (its data lives in other files); "
                         "a PDA file must not make the reader open other files")
    if ds.external:
        raise _bad(name, f"'trajectory' keeps its data in external file(s) "
                         f"{show(ds.external[0][0])}; a PDA file must not make the reader "
                         f"open other files")
    try:
        dtype = ds.dtype
    except (TypeError, ValueError) as exc:
        raise _bad(name, f"the 'trajectory' dataset's type is not one of plain numbers "
                         f"({_h5_reason(exc)})") from None
    names = dtype.names or ()
    missing = [f for f in FIELDS if f not in names]
    if missing:
        raise _bad(name, f"the 'trajectory' dataset does not contain the fields "
                         f"{', '.join(map(repr, missing))} (it needs id, frame, x, y; "
                         f"its type is {show(str(dtype))})")
    for f in FIELDS:
        ft = dtype.fields[f][0]
        if ft.shape or ft.kind not in "iuf":
            raise _bad(name, f"the 'trajectory' field {f!r} is of type {show(str(ft))}, "
                             f"not a plain number")
    shape = ds.shape
    if shape is None:
        raise _bad(name, "the 'trajectory' dataset has no data space (an empty dataset)")
    if len(shape) != 1:
        raise _bad(name, f"the 'trajectory' dataset has shape {show(shape)}; it must be a "
                         f"list of rows (one dimension)")
    rows = int(shape[0])
    lim = current_limits()
    if lim.max_rows is not None and rows > lim.max_rows:
        raise StvizError(f"{name}: more than {lim.max_rows} data rows (the 'trajectory' dataset "
                         f"has {rows}); the limit guards against runaway files: pass max_rows= "
                         f"to read_motion, or --max-rows N (0: no limit) on the command line")
    size = rows * dtype.itemsize
    if lim.max_bytes is not None and size > lim.max_bytes:
        raise StvizError(f"{name}: the 'trajectory' dataset holds {rows} rows of {dtype.itemsize} "
                         f"bytes, more than {lim.max_bytes} bytes; the limit guards against "
                         f"runaway files: pass max_bytes= to read_motion, or --max-bytes N "
                         f"(0: no limit) on the command line")
    if ds.chunks is not None:
        chunk = int(np.prod(ds.chunks, dtype=np.float64)) * dtype.itemsize
        if chunk > MAX_CHUNK_BYTES:
            raise _bad(name, f"the 'trajectory' dataset's chunks are {chunk} bytes, more than "
                             f"{MAX_CHUNK_BYTES} (each is inflated whole to read a row)")
    _check_filters(ds, name, h5py)
    file_fps = _fps(ds, name)
    out = {f: np.empty(rows, np.float64) for f in FIELDS}
    view = ds.fields(list(FIELDS))
    progress = lim.progress
    for start in range(0, rows, BLOCK_ROWS):
        stop = min(rows, start + BLOCK_ROWS)
        block = view[start:stop]
        for f in FIELDS:
            out[f][start:stop] = block[f]
        if progress is not None:
            progress(name, stop, None, "rows")
    check_columns(name, out["frame"], out["id"], np.column_stack([out["x"], out["y"]]))
    return pd.DataFrame(out), file_fps


#: HDF5's built-in filters (H5Z_FILTER_*): deflate, shuffle, fletcher32, szip,
#: nbit, scaleoffset, and h5py's lzf.  Any other would be loaded as a plugin.
_FILTERS = {1: "gzip", 2: "shuffle", 3: "fletcher32", 4: "szip", 5: "nbit", 6: "scaleoffset",
            32000: "lzf"}


def _check_filters(ds, name, h5py):
    plist = ds.id.get_create_plist()
    for i in range(plist.get_nfilters()):
        code = plist.get_filter(i)[0]
        if code not in _FILTERS:
            raise _bad(name, f"the 'trajectory' dataset uses compression filter {code}, not one "
                             f"of HDF5's built-in filters ({', '.join(sorted(_FILTERS.values()))})")


def _small_attr(attrs, key, name, what):
    """attrs[key] if it is one value (scalar or one element), else a StvizError."""
    aid = attrs.get_id(key)
    shape = aid.shape
    if shape is None or int(np.prod(shape, dtype=np.float64)) != 1:
        raise _bad(name, f"{what} attribute has shape {show(shape)}; it must be one value")
    value = attrs[key]
    if isinstance(value, np.ndarray):
        value = value.reshape(-1)[0]
    return value, aid.dtype


def _fps(ds, name):
    if "fps" not in ds.attrs:
        raise _bad(name, "the 'trajectory' dataset does not contain a 'fps' attribute")
    value, dtype = _small_attr(ds.attrs, "fps", name, "the 'fps'")
    if dtype.kind not in "iuf":
        raise _bad(name, f"the 'fps' attribute is {show(value)}, not a number")
    return float(value)


def _walkable_wkt(fh, name, h5py):
    """The root attribute wkt_geometry (a string), or None when absent or not text."""
    if "wkt_geometry" not in fh.attrs:
        return None
    value, dtype = _small_attr(fh.attrs, "wkt_geometry", name, "the 'wkt_geometry'")
    if isinstance(value, bytes):
        try:
            value = value.decode("utf-8")
        except UnicodeDecodeError:
            return None
    if not isinstance(value, str):
        return None
    if len(value) > MAX_WKT:
        raise _bad(name, f"the walkable area 'wkt_geometry' is {len(value)} characters, more "
                         f"than {MAX_WKT}")
    return _valid_wkt(value)


def _valid_wkt(text):
    """``text`` if shapely reads it as a polygon (PedPy's WalkableArea would), else None."""
    import shapely
    try:
        geom = shapely.from_wkt(text)
    except (shapely.errors.GEOSException, ValueError, TypeError):
        return None
    if geom is None or geom.geom_type != "Polygon" or geom.is_empty:
        return None
    return geom.wkt


def walkable_wkt(path):
    """The file's walkable area as WKT, or None when it has none (or it is not a polygon)."""
    h5py = _h5py(str(path))
    try:
        with h5py.File(path, "r") as fh:
            return _walkable_wkt(fh, str(path), h5py)
    except (OSError, ValueError, TypeError, KeyError, StvizError):
        return None
