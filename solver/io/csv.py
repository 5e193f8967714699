"""CSV trajectories: header naming ``frame``, ``agent``, ``x``, ``y`` (any order,
extra columns ignored, whitespace and case around the names tolerated), one
row per individual per frame; fps is given by the caller."""
from __future__ import annotations

import csv
import math
import io
import re
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..motion import Motion
from .files import atomic_write_text, check_writable, same_file
from .rows import _Rows, codes_of, fmt_num, is_number, parse_number

#: Columns a CSV header must name.
CSV_COLUMNS = ("frame", "agent", "x", "y")

_INT_RE = re.compile(r"[+-]?[0-9]+")


def is_csv_name(name) -> bool:
    suffixes = [x.lower() for x in Path(name).suffixes]
    return suffixes[-1:] == [".csv"] or suffixes[-2:] in ([".csv", ".gz"], [".csv", ".xz"])



def parse_csv(text, name) -> _Rows:
    reader = csv.reader(io.StringIO(text, newline=""), skipinitialspace=True)
    cols = None
    lines, frames, agents, xy = [], [], [], []
    try:
        for row in reader:
            line = reader.line_num
            if not any(f.strip() for f in row):
                continue
            if cols is None:
                cols = _csv_header(row, name, line)
                need = max(cols) + 1
                continue
            if len(row) < need:
                raise StvizError(f"{name}: line {line}: {len(row)} columns, the header needs {need} "
                                 f"(missing columns for {', '.join(c for c, i in zip(CSV_COLUMNS, cols) if i >= len(row))})")
            cf, ca, cx, cy = cols
            agent = row[ca].strip()
            if not agent:
                raise StvizError(f"{name}: line {line}: empty agent id")
            frame = parse_number(row[cf], "frame number", name, line, f" (agent {agent})")
            if not math.isfinite(frame):
                raise StvizError(f"{name}: line {line}: frame number {row[cf].strip()!r} is not finite (agent {agent})")
            ctx = f" (agent {agent}, frame {fmt_num(frame)})"
            x = parse_number(row[cx], "x", name, line, ctx)
            y = parse_number(row[cy], "y", name, line, ctx)
            lines.append(line); frames.append(frame); agents.append(agent); xy.append((x, y))
    except csv.Error as exc:
        raise StvizError(f"{name}: line {reader.line_num}: malformed CSV: {exc}") from exc
    if not lines:
        raise StvizError(f"{name}: no data rows (only a header)")
    return _Rows(lines, frames, agents, xy)


def _csv_header(row, name, line):
    """Column indexes of frame, agent, x, y in a header row."""
    names = [h.strip().lower() for h in row]
    if all(is_number(h) for h in names):
        raise StvizError(f"{name}: line {line}: no CSV header; the first line must name the "
                         f"columns {','.join(CSV_COLUMNS)}")
    missing = [c for c in CSV_COLUMNS if c not in names]
    if missing:
        raise StvizError(f"{name}: line {line}: CSV header lacks column(s) {', '.join(missing)} "
                         f"(need {','.join(CSV_COLUMNS)}; got {','.join(h.strip() for h in row)})")
    doubled = [c for c in CSV_COLUMNS if names.count(c) > 1]
    if doubled:
        raise StvizError(f"{name}: line {line}: CSV header names column(s) {', '.join(doubled)} twice")
    return tuple(names.index(c) for c in CSV_COLUMNS)



def csv_ids(raw):
    """CSV ids: ints if every id is written as an integer, else the strings."""
    if all(_INT_RE.fullmatch(a) for a in raw):
        return codes_of([int(a) for a in raw])
    return codes_of(raw)



def write_csv(motion: Motion, path, frame_numbers: str = "index") -> Path:
    """Write ``motion`` as CSV ``frame,agent,x,y``, atomically; return ``Path(path)``.

    One row per present (frame, agent), sorted by frame then by the N order of
    ``motion.ids``.  x and y are written with ``repr`` (shortest exact form),
    so ``read_motion(path, fps=motion.fps)`` gives back bit-equal positions,
    equal ids and equal frame0 -- as it does for anything read_motion returns.
    In general this needs: ids in order of first appearance (the reader's
    order; otherwise they come back permuted, data intact), someone present
    in the first and last rows (empty leading/trailing frames are not
    representable), ids that survive text (ints, or strings that do not all
    look like ints and have no surrounding whitespace), and mostly
    consecutive occupied frames (so the stride read back is 1).

    frame_numbers : 'index' (default) writes ``frame index + motion.frame0``;
        'source' writes the source file's frame numbers
        (``(frame0 + i) * meta['stride'] + meta['frame_offset']``, as recorded by
        :func:`read_motion`), so the file lines up with the original data.

    Refuses (StvizError) to overwrite ``motion.source``.
    """
    path = Path(path)
    if motion.source and same_file(path, motion.source):
        raise StvizError(f"{path}: refusing to overwrite the source data of this motion; "
                         f"write to another file")
    check_writable(path)
    if frame_numbers == "index":
        def frame_text(i):
            return str(int(i) + motion.frame0)
    elif frame_numbers == "source":
        stride, offset = motion.meta.get("stride"), motion.meta.get("frame_offset")
        if stride is None or offset is None:
            raise StvizError(f"{path}: frame_numbers='source' needs meta['stride'] and "
                             f"meta['frame_offset'] (motion was not read by read_motion)")

        def frame_text(i):
            return fmt_num((motion.frame0 + int(i)) * stride + offset)
    else:
        raise StvizError(f"{path}: frame_numbers must be 'index' or 'source', got {frame_numbers!r}")

    f_idx, n_idx = np.nonzero(motion.present)                 # row-major: by frame, then N order
    xs = motion.positions[f_idx, n_idx, 0].tolist()
    ys = motion.positions[f_idx, n_idx, 1].tolist()
    ids = [str(a) for a in motion.ids]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    writer.writerows((frame_text(f), ids[n], repr(x), repr(y))
                     for f, n, x, y in zip(f_idx.tolist(), n_idx.tolist(), xs, ys))
    return atomic_write_text(path, buf.getvalue())

