"""crowd:it trajectories (CSV with pedID, time, posX, posY), read by PedPy.
The frame rate comes from the time steps (the rounded inverse of their mean)."""
from __future__ import annotations

from pathlib import Path

from .pedpy_data import load_with_pedpy, motion_from_trajectory_data

FORMAT = "crowdit"


def looks_like(head: str, name: str) -> bool:
    first = next((ln for ln in head.lstrip("\ufeff").splitlines() if ln.strip()), "")
    return {"pedID", "time", "posX", "posY"} <= {c.strip() for c in first.split(",")}


def read_crowdit(path, fps=None, interpolate=False):
    def load():
        import pedpy
        return pedpy.load_trajectory_from_crowdit(trajectory_file=Path(path))

    traj = load_with_pedpy(path, "crowd:it", load)
    return motion_from_trajectory_data(traj, str(path), FORMAT, fps=fps, interpolate=interpolate,
                                       time_based=True)
