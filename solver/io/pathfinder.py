"""Thunderhead Pathfinder occupant output, CSV or JSON, read by PedPy.

CSV: comma-separated with columns id, t, x, y (the unit line after the
header is dropped).  JSON: agent id -> time -> {"position": {"x", "y"}}.  The
frame rate comes from the time steps (the rounded inverse of their mean).
"""
from __future__ import annotations

from pathlib import Path

from .pedpy_data import load_with_pedpy, motion_from_trajectory_data

FORMAT = "pathfinder"


def looks_like(head: str, name: str) -> bool:
    """A ``.json`` file, or CSV whose header names t, id, x and y."""
    if Path(name).suffix.lower() == ".json":
        return True
    first = next((ln for ln in head.lstrip("\ufeff").splitlines() if ln.strip()), "")
    return {"t", "id", "x", "y"} <= {c.strip() for c in first.split(",")}


def read_pathfinder(path, fps=None, interpolate=False):
    """CSV or JSON, told apart by the first character ('{' is JSON)."""
    try:
        with open(path, "rb") as fh:
            is_json = fh.read(64).lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"{")
    except OSError:
        is_json = Path(path).suffix.lower() == ".json"     # load_with_pedpy names the problem

    def load():
        import pedpy
        if is_json:
            return pedpy.load_trajectory_from_pathfinder_json(trajectory_file=Path(path))
        return pedpy.load_trajectory_from_pathfinder_csv(trajectory_file=Path(path))

    traj = load_with_pedpy(path, "Pathfinder JSON" if is_json else "Pathfinder CSV", load)
    return motion_from_trajectory_data(traj, str(path), FORMAT, fps=fps, interpolate=interpolate,
                                       time_based=True, meta={"layout": "json" if is_json else "csv"})
