"""PTV Viswalk pedestrian records, read as PedPy reads them.

First line ``$VISION``, comment lines ``*``, a ``$PEDESTRIAN:`` header,
``;``-separated; as PedPy, stviz keeps NO, SIMSEC, COORDCENTX and COORDCENTY
and takes the frame rate from the SIMSEC steps (the rounded inverse of their
mean); read in bounded blocks by solver.io.table.
"""
from __future__ import annotations

from .table import Layout, read_timed

FORMAT = "viswalk"
LAYOUT = Layout("Viswalk", ";", ("NO", "SIMSEC", "COORDCENTX", "COORDCENTY"), comment="*",
                first="$VISION", prefix="$PEDESTRIAN:")


def looks_like(head: str, name: str) -> bool:
    return head.lstrip("\ufeff").startswith("$VISION")


def read_viswalk(path, fps=None, interpolate=False):
    """``fps`` given must agree with the rate PedPy derives from the times."""
    return read_timed(path, LAYOUT, FORMAT, fps=fps, interpolate=interpolate)
