"""The page's download of the edited motion: the session's result in one of
the export formats, written by the export's own writers (solver.io.write_motion
and stviz.commands.export's frame numbering) into a temporary folder of the
server and handed to the browser as bytes.  The browser names no path: it
picks a format, and the file name is the scene's."""
from __future__ import annotations

import re
import tempfile
from pathlib import Path

from solver.errors import StvizError

#: what the page offers: suffix -> (label, MIME type)
FORMATS = {
    ".csv": ("CSV (frame, agent, x, y)", "text/csv"),
    ".txt": ("PedPy text", "text/plain"),
    ".sqlite": ("JuPedSim SQLite", "application/vnd.sqlite3"),
    ".usda": ("OpenUSD (text)", "model/vnd.usda"),
}


def file_name(session, suffix: str) -> str:
    """The download's name: the scene's (or its file's) stem, '-edited', the suffix;
    only letters, digits, '.', '-' and '_' (a name, never a path)."""
    if suffix not in FORMATS:
        raise StvizError(f"download: unknown format {suffix!r} (known: {', '.join(FORMATS)})")
    p = session.save_path
    stem = Path(p).name if p is not None else str(session.scene.name or "motion")
    stem = stem.split(".")[0] or "motion"
    stem = re.sub(r"[^A-Za-z0-9_-]+", "_", stem).strip("_") or "motion"
    return f"{stem}-edited{suffix}"


def motion_bytes(session, suffix: str, colour: str = "individual") -> tuple[str, bytes, str]:
    """(file name, bytes, MIME type) of the session's motion (after the postprocess
    when it is up to date, else the constraints' solve: Session.motion) in the
    format of `suffix`, framed as `stviz export` numbers it."""
    from solver.io import write_motion
    from solver.post.postprocess import check_finite
    from stviz.commands.export import agent_attributes, renumbered, source_offset

    name = file_name(session, suffix)
    motion = check_finite(session.motion(), "the edited motion")
    offset, _ = source_offset(session.timeline_before)
    motion = renumbered(motion, motion.frame0 + offset)
    extra = {}
    if suffix == ".usda":
        extra = {"up_axis": "z", "agents": agent_attributes(session.graph, motion, colour)}
    with tempfile.TemporaryDirectory(prefix="stviz-download-") as tmp:
        out = write_motion(motion, Path(tmp) / name, obstacles=session.obstacles, **extra)
        data = Path(out).read_bytes()
    return name, data, FORMATS[suffix][1]


def download_for(view, session, suffix):
    """The page's download: the bytes of motion_bytes, the status line saying what
    was written; None (and the status line saying why) when it cannot be."""
    import time
    try:
        name, data, _ = motion_bytes(session, str(suffix), view.builder.options.colour)
    except StvizError as e:
        view.message = f"error: {e}"
        view._refresh()
        return None
    view.message = f"download: {name} ({len(data)} bytes)" + (
        "; the postprocess is stale: this is the constraints' solve" if session.stale else "")
    view._traced("download", time.perf_counter(), file=name, bytes=len(data))
    return data
