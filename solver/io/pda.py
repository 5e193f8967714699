"""Pedestrian Dynamics Data Archive (ped.fz-juelich.de/da) HDF5, read by PedPy:
dataset ``trajectory`` (fields id, frame, x, y[, z], metres) with attribute
``fps``; the walkable area (root attribute ``wkt_geometry``, also read by
PedPy) is kept in ``meta['walkable_wkt']`` (None when absent)."""
from __future__ import annotations

from pathlib import Path

from .pedpy_data import load_with_pedpy, motion_from_trajectory_data

FORMAT = "pda"
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def looks_like(head: bytes, name: str) -> bool:
    return head.startswith(HDF5_MAGIC)


def read_pda(path, fps=None, interpolate=False):
    """``fps`` given must agree with the dataset's fps attribute."""
    def load():
        import pedpy
        return pedpy.load_trajectory_from_ped_data_archive_hdf5(trajectory_file=Path(path))

    traj = load_with_pedpy(path, "PDA HDF5", load)
    return motion_from_trajectory_data(traj, str(path), FORMAT, fps=fps, interpolate=interpolate,
                                       meta={"walkable_wkt": walkable_wkt(path)})


def walkable_wkt(path):
    """The file's walkable area as WKT (PedPy's reader), or None when it has none."""
    import pedpy
    try:
        return pedpy.load_walkable_area_from_ped_data_archive_hdf5(trajectory_file=Path(path)).polygon.wkt
    except (pedpy.PedPyError, OSError, ValueError, KeyError, TypeError):
        return None
