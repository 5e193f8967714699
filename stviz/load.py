"""A trajectory-file SCENE -> (motion, obstacles, edits).

A trajectory file is CSV ``frame,agent,x,y`` (needs fps) or the ETH/UCY
whitespace layout (2.5 fps unless told).  TOML scene files (clips, obstacles,
options and the edit list) are read by solver.scene.load_scene; stviz opens
them through stviz.session.open_session (stviz.scene_session).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

from solver.errors import StvizError
from solver.io import read_motion
from solver.motion import Motion


class SceneData(NamedTuple):
    motion: Motion
    obstacles: list      # solver.obstacles Obstacle objects (none for a trajectory file)
    edits: dict | None   # an edits document (see stviz.edits), or None


def load_scene(path, fps=None) -> SceneData:
    """Read SCENE.  Raises StvizError naming the path when it is missing or unreadable."""
    p = Path(path)
    if not p.exists():
        raise StvizError(f"{p}: no such scene file")
    if p.is_dir():
        raise StvizError(f"{p}: is a directory, not a scene file")
    if p.suffix.lower() == ".toml":
        raise StvizError(f"{p}: a TOML scene file, not a trajectory file; open it with "
                         f"stviz.session.open_session (or solver.scene.load_scene)")
    return SceneData(read_motion(p, fps=fps), [], None)


_BOUND = re.compile(r"\s*(?:(\d+(?:\.\d*)?)\s*(s?))?\s*")


def parse_window(text: str, motion: Motion) -> tuple[int, int]:
    """'START:STOP' -> row indices [start, stop) of `motion`.

    Bounds are frame indices (rows of the motion, after the reader divided
    frame numbers by their stride) or seconds with an 's' suffix ('12.5s');
    either may be left out ('100:', ':40s').
    """
    where = motion.source or "motion"
    parts = str(text).split(":")
    if len(parts) != 2:
        raise StvizError(f"--window must be START:STOP, got {text!r}")
    bounds = []
    for part, default in zip(parts, (0, motion.n_frames)):
        m = _BOUND.fullmatch(part)
        if not m:
            raise StvizError(f"--window {text!r}: {part.strip()!r} is neither a frame index "
                             f"nor seconds like '12.5s'")
        num, unit = m.groups()
        if num is None:
            bounds.append(default)
        elif unit == "s":
            bounds.append(int(round(float(num) * motion.fps)))
        elif "." in num:
            raise StvizError(f"--window {text!r}: frame index {num!r} must be an integer "
                             f"(write seconds as '{num}s')")
        else:
            bounds.append(int(num))
    start, stop = bounds
    if not 0 <= start < stop <= motion.n_frames:
        raise StvizError(f"{where}: --window {text!r} gives frames [{start}, {stop}), outside "
                         f"0..{motion.n_frames} ({motion.n_frames / motion.fps:.1f} s at "
                         f"{motion.fps:g} fps)")
    return start, stop
