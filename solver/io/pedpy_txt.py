"""PedPy's text trajectory layout (PeTrack's): read as PedPy's
``load_trajectory_from_txt`` reads it (by stviz, within the read limits), and written.

Comment lines start with '#'; PedPy takes the frame rate from the first
number on a comment line containing "framerate" and the unit from "x/m" or
"x/cm" (the last such line wins); data rows are whitespace-separated
``id frame x y [z ...]`` with integer id and frame.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

import json
import math
import re

from ..errors import StvizError
from .files import atomic_write_text, check_output, check_readable, progress_chunks
from .reading import current_limits
from .pedpy_data import integer_ids, motion_from_columns
from ..validate import check_fps
from .rows import fmt_num, is_number
from .table import Layout, check_xy, read_table

FORMAT = "pedpy"
#: Whitespace-separated id frame x y [z ...], integer id and frame, '#' comments.
LAYOUT = Layout("PedPy text", None, None, second="frame", comment="#")
#: The header line before the names of individuals whose ids are not integers.
NAMES_LINE = "# agent names (id name):"
_NAME_RE = re.compile(r"#   ([0-9]{1,18}) (\".*\")")


def looks_like(head: str, name: str) -> bool:
    """A leading '#' comment block that states the frame rate."""
    for ln in head.lstrip("\ufeff").splitlines():
        if not ln.startswith("#"):
            return False
        if "framerate" in ln:
            return True
    return False


def read_pedpy_txt(path, fps=None, interpolate=False):
    """``fps`` is used when the file states no frame rate; if it states one, they must agree.

    Read by stviz in bounded blocks (solver.io.table), with PedPy's rules for
    the leading comment block: the frame rate is the first number on the
    first line naming "framerate", the unit "x/cm" / "in cm" or "x/m" / "in m"
    (the last such line wins; centimetres are divided by 100)."""
    name = str(path)
    check_readable(path, "trajectory file")
    limits = current_limits()
    rows, leading = read_table(path, name, LAYOUT, limits.max_rows, limits)
    rate, unit = _meta(leading, name, fps)
    xy = rows.xy / 100 if unit == "cm" else rows.xy
    check_xy(rows, xy, name)
    ids = np.asarray(rows.agents, np.int64)[rows.codes]
    motion = motion_from_columns(ids, rows.frames, xy, rate, name, FORMAT, interpolate=interpolate)
    names = _names(leading)
    if names and all(i in names for i in motion.ids) and len(set(names.values())) == len(names):
        motion = motion.with_(ids=[names[i] for i in motion.ids])
    return motion


def _names(leading) -> dict:
    """{id: name} of the ``# agent names`` block stviz writes (each name a JSON string)."""
    out, on = {}, False
    for ln in leading:
        if ln.rstrip() == NAMES_LINE:
            on = True
            continue
        m = _NAME_RE.fullmatch(ln) if on else None
        if m is None:
            on = False
            continue
        try:
            out[int(m[1])] = json.loads(m[2])
        except ValueError:
            return {}
    return {k: v for k, v in out.items() if isinstance(v, str)}


def _meta(leading, name, fps):
    """(frame rate, unit) from the leading '#' lines, as PedPy reads them."""
    rate = unit = None
    for ln in leading:
        if "framerate" in ln and rate is None:
            rate = next((float(w) for w in ln.split() if is_number(w)), None)
        low = ln.lower()
        if "x/cm" in low or "in cm" in low:
            unit = "cm"
        if "x/m" in low or "in m" in low:
            unit = "m"
    if rate is None and fps is None:
        raise StvizError(f"{name}: cannot read PedPy text file: Frame rate is needed, but none "
                         f"could be found in the file (a leading '# framerate: 25 fps' line) "
                         f"and none was given (--fps)")
    if rate is not None:
        rate = check_fps(rate, f"{name}: the framerate line: fps")
        if fps is not None and not math.isclose(check_fps(fps, f"{name}: fps"), rate, rel_tol=1e-9):
            raise StvizError(f"{name}: fps={fmt_num(fps)} given, but the file says "
                             f"{fmt_num(rate)} frames per second (they differ)")
    if unit is None:
        raise StvizError(f"{name}: cannot read PedPy text file: Unit is needed, but none could "
                         f"be found in the file (a leading comment line with x/m or x/cm)")
    return (rate if rate is not None else check_fps(fps, f"{name}: fps")), unit


def write_pedpy_txt(motion, path, progress=None) -> Path:
    """Write ``motion`` in PedPy's text layout, atomically; return ``Path(path)``.

    Rows ``id frame x y z`` in metres (z = 0), by frame then N order; frame =
    frame0 + row index; x and y exact (repr), so PedPy and :func:`read_motion`
    read back bit-equal positions.  Ids that are not all integers are written
    as 1..N and listed with their names (JSON strings) in the header, which
    :func:`read_pedpy_txt` reads back as the ids.
    """
    path = Path(path)
    check_output(path, motion.source)
    ids, names = integer_ids(motion)
    lines = ["# trajectories: PedPy text layout (id frame x y z), written by stviz",
             f"# framerate: {float(motion.fps)!r} fps"]       # PedPy reads the first number here
    if names:
        lines.append(NAMES_LINE)
        # each name as a JSON string: one line whatever it holds, read back exactly
        lines += [f"#   {i} {json.dumps(n, ensure_ascii=False)}" for i, n in zip(ids, names)]
    lines.append("# id frame x/m y/m z/m")                      # last: the unit line PedPy reads
    f_all, n_all, xy_all = motion.samples_by_frame()          # by frame, then N order
    for start, stop in progress_chunks(motion.n_frames, progress):
        a, b = np.searchsorted(f_all, [start, stop])
        f_idx, n_idx = f_all[a:b], n_all[a:b]
        xs, ys = xy_all[a:b, 0].tolist(), xy_all[a:b, 1].tolist()
        lines += [f"{ids[n]} {f + motion.frame0} {x!r} {y!r} 0.0"
                  for f, n, x, y in zip(f_idx.tolist(), n_idx.tolist(), xs, ys)]
    return atomic_write_text(path, "\n".join(lines) + "\n")
