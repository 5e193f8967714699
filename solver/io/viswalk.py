"""PTV Viswalk pedestrian records, read by PedPy.

First line ``$VISION``, comment lines ``*``, a ``$PEDESTRIAN:`` header,
``;``-separated; PedPy keeps NO, SIMSEC, COORDCENTX and COORDCENTY and takes
the frame rate from the SIMSEC steps (the rounded inverse of their mean).
"""
from __future__ import annotations

from pathlib import Path

from .pedpy_data import load_with_pedpy, motion_from_trajectory_data

FORMAT = "viswalk"


def looks_like(head: str, name: str) -> bool:
    return head.lstrip("\ufeff").startswith("$VISION")


def read_viswalk(path, fps=None, interpolate=False):
    """``fps`` given must agree with the rate PedPy derives from the times."""
    def load():
        import pedpy
        return pedpy.load_trajectory_from_viswalk(trajectory_file=Path(path))

    traj = load_with_pedpy(path, "Viswalk", load)
    return motion_from_trajectory_data(traj, str(path), FORMAT, fps=fps, interpolate=interpolate,
                                       time_based=True)
