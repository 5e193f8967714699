"""crowd:it trajectories (CSV with pedID, time, posX, posY), read as PedPy reads them.
The frame rate comes from the time steps (the rounded inverse of their mean)."""
from __future__ import annotations

from .table import Layout, read_timed

FORMAT = "crowdit"
#: A CSV with a header naming pedID, time, posX, posY (other columns ignored).
LAYOUT = Layout("crowd:it", ",", ("pedID", "time", "posX", "posY"))


def looks_like(head: str, name: str) -> bool:
    first = next((ln for ln in head.lstrip("\ufeff").splitlines() if ln.strip()), "")
    return {"pedID", "time", "posX", "posY"} <= {c.strip() for c in first.split(",")}


def read_crowdit(path, fps=None, interpolate=False):
    """Read by stviz in bounded blocks (solver.io.table) with PedPy's frame rule;
    a given ``fps`` must agree with the file's."""
    return read_timed(path, LAYOUT, FORMAT, fps=fps, interpolate=interpolate)
