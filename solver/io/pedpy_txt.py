"""PedPy's text trajectory layout (PeTrack's): read through PedPy's
``load_trajectory_from_txt``, and written.

Comment lines start with '#'; PedPy takes the frame rate from the first
number on a comment line containing "framerate" and the unit from "x/m" or
"x/cm" (the last such line wins); data rows are whitespace-separated
``id frame x y [z ...]`` with integer id and frame.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .files import atomic_write_text, check_output, progress_chunks
from .pedpy_data import integer_ids, load_with_pedpy, motion_from_trajectory_data

FORMAT = "pedpy"


def looks_like(head: str, name: str) -> bool:
    """A leading '#' comment block that states the frame rate."""
    for ln in head.lstrip("\ufeff").splitlines():
        if not ln.startswith("#"):
            return False
        if "framerate" in ln:
            return True
    return False


def read_pedpy_txt(path, fps=None, interpolate=False):
    """``fps`` is used when the file states no frame rate; if it states one, they must agree."""
    def load():
        import pedpy
        return pedpy.load_trajectory_from_txt(trajectory_file=Path(path), default_frame_rate=fps)

    traj = load_with_pedpy(path, "PedPy text", load)
    return motion_from_trajectory_data(traj, str(path), FORMAT, interpolate=interpolate)


def write_pedpy_txt(motion, path, progress=None) -> Path:
    """Write ``motion`` in PedPy's text layout, atomically; return ``Path(path)``.

    Rows ``id frame x y z`` in metres (z = 0), by frame then N order; frame =
    frame0 + row index; x and y exact (repr), so PedPy and :func:`read_motion`
    read back bit-equal positions.  Ids that are not all integers are written
    as 1..N and listed with their names in the header.
    """
    path = Path(path)
    check_output(path, motion.source)
    ids, names = integer_ids(motion)
    lines = ["# trajectories: PedPy text layout (id frame x y z), written by stviz",
             f"# framerate: {float(motion.fps)!r} fps"]       # PedPy reads the first number here
    if names:
        lines.append("# agent names (id name):")
        lines += [f"#   {i} {' '.join(n.split())}" for i, n in zip(ids, names)]
    lines.append("# id frame x/m y/m z/m")                      # last: the unit line PedPy reads
    P, present = motion.positions, motion.present
    for start, stop in progress_chunks(motion.n_frames, progress):
        f_idx, n_idx = np.nonzero(present[start:stop])
        f_idx = f_idx + start
        xs, ys = P[f_idx, n_idx, 0].tolist(), P[f_idx, n_idx, 1].tolist()
        lines += [f"{ids[n]} {f + motion.frame0} {x!r} {y!r} 0.0"
                  for f, n, x, y in zip(f_idx.tolist(), n_idx.tolist(), xs, ys)]
    return atomic_write_text(path, "\n".join(lines) + "\n")
