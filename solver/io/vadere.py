"""Vadere trajectories (``postvis.traj``, Vadere >= 2.0), read by PedPy.

Space-separated, one row per footstep; PedPy keeps pedestrianId, simTime,
startX and startY (columns matched by substring, so Vadere's ``-PID`` suffixes
do not matter) and interpolates the event-driven steps linearly onto a
constant frame rate.  The file carries none: ``fps`` is required.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import StvizError
from .pedpy_data import load_with_pedpy, motion_from_trajectory_data
from .rows import check_fps

FORMAT = "vadere"


def looks_like(head: str, name: str) -> bool:
    """A ``.traj`` file, or a first data line naming pedestrianId and simTime."""
    if Path(name).suffix.lower() == ".traj":
        return True
    first = next((ln for ln in head.splitlines() if ln.strip() and not ln.startswith("#")), "")
    return "pedestrianId" in first and "simTime" in first


def read_vadere(path, fps=None, interpolate=False):
    name = str(path)
    if fps is None:
        raise StvizError(f"{name}: Vadere trajectories are event-driven and carry no frame rate; "
                         f"pass fps (the rate to sample them at; --fps on the command line)")
    fps = check_fps(fps, name)

    def load():
        import pedpy
        return pedpy.load_trajectory_from_vadere(trajectory_file=Path(path), frame_rate=fps)

    traj = load_with_pedpy(path, "Vadere", load)
    return motion_from_trajectory_data(traj, name, FORMAT, interpolate=interpolate)
