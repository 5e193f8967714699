"""The text tables of the simulators' formats PedPy knows (crowd:it, Pathfinder
CSV, Viswalk, PedPy's text layout), read by stviz itself in bounded blocks.

PedPy's loaders read a whole file into pandas, unbounded, and drop rows they
cannot parse without a word (a Pathfinder time written ``1e-1``, a crowd:it
row with an empty field).  Here every file goes through
:class:`reading.TextBlocks` (the row, line and byte limits; gzip and xz), every
data row is parsed or refused naming the file, line and column, with the
number grammar of the CSV reader (:data:`rows.NUMBER_RE`); a time-based file
then gets PedPy's frame rule (:func:`frames_from_times`) and the checks of
:func:`pedpy_data.motion_from_columns`.  Blocks of at least FAST_BYTES of plain
ASCII are parsed by pandas' C parser when it reads them exactly as the
line-by-line path would; any other block (or one it refuses) line by line.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from ..errors import StvizError
from ..validate import FPS_RANGE, MAX_COORD, MAX_FRAME, check_fps
from .csv import _factorize, fast_table, line_numbers
from .reading import TextBlocks
from .rows import INT_RE, RowCollector, _short, fmt_num, int_key, parse_number

#: Blocks smaller than this are parsed line by line alone (no pandas import).
FAST_BYTES = 1 << 20

# bytes on which pandas and the line-by-line path agree: printable ASCII but the
# double quote, tab, newline, CR (anything else: the block is read line by line)
_PLAIN = bytes(b for b in range(0x20, 0x7f) if b != 0x22) + b"\t\n\r"


def _plain(block) -> bool:
    return not block.translate(None, _PLAIN)


@dataclass(frozen=True)
class Layout:
    """How one format writes its table.

    what      : the format's name in messages ("crowd:it").
    sep       : field separator; None: runs of whitespace.
    names     : header names of the (id, time-or-frame, x, y) columns; None: no
                header, columns 0..3.
    second    : 'time' (seconds, a float) or 'frame' (an integer).
    comment   : a line starting with this (after whitespace) is a comment.
    first     : the file's first line must start with this (it is skipped).
    prefix    : text before the header's first name ("$PEDESTRIAN:").
    unit_line : the line after the header may be a line of units (Pathfinder).
    """
    what: str
    sep: str | None
    names: tuple | None
    second: str = "time"
    comment: str | None = None
    first: str | None = None
    prefix: str = ""
    unit_line: bool = False


class _State:
    """Where a read is: before the first line, the header, the unit line, or data."""

    def __init__(self, layout):
        self.layout = layout
        self.cols = None if layout.names is not None else (0, 1, 2, 3)
        self.first_done = layout.first is None
        self.unit_pending = False
        self.leading = []          # comment lines before any other line (PedPy txt metadata)
        self.in_lead = True


def read_table(path, name, layout: Layout, max_rows=None, limits=None):
    """(rows, leading comment lines) of a table file: rows a rows._Rows with
    ``agents`` the distinct integer ids, ``codes``, ``frames`` the time (or
    frame) column, ``xy`` and ``lines``; at most ``max_rows`` rows."""
    blocks = TextBlocks(path, name, limits, quotes=layout.sep is not None)
    coll = RowCollector(name, max_rows)
    state = _State(layout)
    for line, block in blocks:
        if state.cols is None or not state.first_done or state.unit_pending or state.in_lead:
            line, block = _preamble(block, line, name, state)
            if not block:
                continue
        if len(block) >= FAST_BYTES and _plain(block) and \
                (layout.comment is None or layout.comment.encode() not in block) and \
                _parse_fast(block, line, state, coll):
            continue
        _parse_slow(block.decode("utf-8"), name, line, state, coll)
    if state.cols is None:
        raise StvizError(f"{name}: cannot read {layout.what} file: no header line "
                         f"(it must name {', '.join(layout.names)})")
    if not coll.n:
        raise StvizError(f"{name}: cannot read {layout.what} file: no data rows")
    return coll.rows(), state.leading


def _split(text, sep):
    if sep is None:
        return text.split()
    if '"' in text:
        return next(csv.reader([text], delimiter=sep), [])
    return text.split(sep)


def _preamble(block, line, name, state):
    """Consume the lines before the data (first line, leading comments, header,
    unit line) one by one; the rest of the block and its first line number."""
    layout = state.layout
    at = 0
    while at < len(block) and (state.cols is None or not state.first_done or state.unit_pending
                               or state.in_lead):
        end = block.find(b"\n", at)
        end = len(block) if end < 0 else end + 1
        raw = block[at:end].decode("utf-8").rstrip("\n")
        odd = layout.sep is not None and raw.count('"') % 2 == 1   # a quoted line break?
        text = raw.strip()
        if not state.first_done:
            if not raw.startswith(layout.first):
                raise StvizError(f"{name}: cannot read {layout.what} file: line {line}: the first "
                                 f"line must be {layout.first}, got {_short(text)}")
            state.first_done = True
        elif not text:
            state.in_lead = False
        elif layout.comment is not None and text.startswith(layout.comment):
            if state.in_lead and raw.startswith(layout.comment):
                state.leading.append(raw)
        elif state.cols is None:
            if odd:
                raise StvizError(f"{name}: cannot read {layout.what} file: line {line}: the "
                                 f"header has an unclosed quote")
            state.in_lead = False
            state.cols = _header(_split(text, layout.sep), name, line, layout)
            state.unit_pending = layout.unit_line
        elif state.unit_pending:
            state.unit_pending = False
            fields = _split(raw, layout.sep)
            t = fields[state.cols[1]] if len(fields) > state.cols[1] else ""
            if odd or parse_ok(t):
                break                             # a data row: read it as one
        else:
            state.in_lead = False
            break
        at, line = end, line + 1
    return line, block[at:]


def parse_ok(text) -> bool:
    from .rows import NUMBER_RE
    return NUMBER_RE.fullmatch(text) is not None


def _header(fields, name, line, layout):
    got = [f.strip() for f in fields]
    if got and layout.prefix and got[0].startswith(layout.prefix):
        got[0] = got[0][len(layout.prefix):]
    missing = [c for c in layout.names if c not in got]
    if missing:
        raise StvizError(f"{name}: cannot read {layout.what} file: line {line}: Missing columns: "
                         f"{', '.join(missing)} (the header must name {', '.join(layout.names)}; "
                         f"got {_short(','.join(got), 60)})")
    doubled = [c for c in layout.names if got.count(c) > 1]
    if doubled:
        raise StvizError(f"{name}: cannot read {layout.what} file: line {line}: the header names "
                         f"column(s) {', '.join(doubled)} twice")
    return tuple(got.index(c) for c in layout.names)


def _column_names(state):
    names = state.layout.names or ("id", "frame", "x", "y")
    return names


def _parse_slow(text, name, first_line, state, coll):
    layout = state.layout
    ci, ct, cx, cy = state.cols
    need = max(state.cols) + 1
    n_id, n_t, n_x, n_y = _column_names(state)
    lines, ids, ts, xy, first_of = [], [], [], [], {}
    if layout.sep is None:
        records = ((first_line + k, raw, raw.split()) for k, raw in enumerate(text.split("\n")))
    else:
        records = _csv_records(text, first_line, layout.sep, name, layout.what)
    for line, raw, fields in records:
        if not any(f.strip() for f in fields):
            continue
        head = fields[0].lstrip()
        if layout.comment is not None and head.startswith(layout.comment):
            continue
        if len(fields) < need:
            raise StvizError(f"{name}: line {line}: {len(fields)} fields, the {layout.what} header "
                             f"needs {need} (no {', '.join(c for c, i in zip((n_id, n_t, n_x, n_y), state.cols) if i >= len(fields))})")
        a = fields[ci].strip()
        if not INT_RE.fullmatch(a):
            raise StvizError(f"{name}: line {line}: {n_id} {_short(a)} is not an integer "
                             f"(an individual's number)")
        if layout.second == "frame":
            t = fields[ct].strip()
            if not INT_RE.fullmatch(t):
                raise StvizError(f"{name}: line {line}: {n_t} {_short(t)} is not an integer "
                                 f"(individual {a})")
            if len(t.lstrip("+-").lstrip("0")) > 16 or abs(int(t)) > MAX_FRAME:
                raise StvizError(f"{name}: line {line}: {n_t} {_short(t)} beyond +-{MAX_FRAME:g} "
                                 f"(individual {a})")
            t = float(int(t))
        else:
            t = parse_number(fields[ct], n_t, name, line, f" (individual {a})")
            if not math.isfinite(t):
                raise StvizError(f"{name}: line {line}: {n_t} {_short(fields[ct].strip())} is not "
                                 f"finite (individual {a})")
        ctx = f" (individual {a}, {n_t} {fmt_num(t)})"
        x = parse_number(fields[cx], n_x, name, line, ctx)
        y = parse_number(fields[cy], n_y, name, line, ctx)
        first_of.setdefault(a, line)
        lines.append(line); ids.append(a); ts.append(t); xy.append((x, y))
        if coll.max_rows is not None and coll.n + len(lines) > coll.max_rows:
            break
    table = {}
    codes = np.fromiter((table.setdefault(a, len(table)) for a in ids), np.int64, len(ids))
    keys = [int_key(a, name, first_of[a], n_id) for a in table]
    coll.add(lines, ts, xy, keys, codes)


def _csv_records(text, first_line, sep, name, what):
    """(line, raw, fields) of each record of a block, by the csv module."""
    reader = csv.reader(io.StringIO(text, newline="\n"), delimiter=sep)
    at = 0
    try:
        for fields in reader:
            line = first_line + at
            at = reader.line_num
            yield line, None, fields
    except csv.Error as exc:
        raise StvizError(f"{name}: line {first_line + at}: malformed {what} CSV: {exc}") from exc


def _parse_fast(block, first_line, state, coll) -> bool:
    """Rows of one block by pandas' C parser, if it reads them exactly as the
    line-by-line path would; False (nothing added) otherwise."""
    layout = state.layout
    ci, ct, cx, cy = state.cols
    sep = r"\s+" if layout.sep is None else layout.sep
    timed = layout.second == "time"
    # the C parser reads the time column; ids (and integer frames) as text, checked below
    df = fast_table(block, (ct, ci, cx, cy), sep, object) if timed else \
        _fast_all_text(block, state.cols, sep)
    if df is None:
        return False
    lines = line_numbers(block, first_line, len(df))
    if lines is None:
        return False
    if timed:
        t = df[ct].to_numpy(np.float64)
    else:
        t = _int_column(df[ct])
        if t is None:
            return False
    x, y = df[cx].to_numpy(np.float64), df[cy].to_numpy(np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        if not (np.isfinite(t.sum()) and np.isfinite(x.sum()) and np.isfinite(y.sum())):
            return False                          # the line-by-line path names the row
    codes, uniq = _factorize(df[ci])
    keys = []
    for a in uniq:
        if type(a) is not str or not INT_RE.fullmatch(a.strip()) \
                or len(a.strip().lstrip("+-").lstrip("0")) > 18:
            return False
        keys.append(int(a))
    xy = np.empty((len(df), 2))
    xy[:, 0], xy[:, 1] = x, y
    coll.add(lines, t, xy, keys, codes)
    return True


def _fast_all_text(block, cols, sep):
    import pandas as pd
    ci, ct, cx, cy = cols
    try:
        return pd.read_csv(io.BytesIO(block), header=None, sep=sep, engine="c",
                           usecols=list(cols), dtype={ci: object, ct: object, cx: np.float64,
                                                      cy: np.float64},
                           na_filter=False, skip_blank_lines=True, quoting=csv.QUOTE_NONE,
                           encoding="utf-8")
    except Exception:                             # noqa: BLE001 - the slow path names the cause
        return None


def _int_column(column):
    """(M,) float frame numbers of a column of integer text, None if any is not one."""
    codes, uniq = _factorize(column)
    values = []
    for v in uniq:
        if type(v) is not str or not INT_RE.fullmatch(v.strip()) or \
                len(v.strip().lstrip("+-").lstrip("0")) > 16 or abs(int(v)) > MAX_FRAME:
            return None
        values.append(float(int(v)))
    return np.asarray(values, np.float64)[codes] if values else np.zeros(0)


def frames_from_times(rows, ids, name, what, fps=None, where="line"):
    """PedPy's frame rule for a time column: fps = round(1 / mean step), the mean
    over each individual's consecutive rows in file order; frame = round(t * fps).

    Refuses, naming the line: an individual's time repeated or going backwards
    (a mean step of 0 or less), a single time for everyone (no step), a rate
    that rounds to 0 or lies outside FPS_RANGE, times whose frames lie beyond
    MAX_FRAME.  Returns ((M,) float frames, fps)."""
    t, codes = rows.frames, np.asarray(rows.codes)
    order = np.argsort(codes, kind="stable")
    same = codes[order[1:]] == codes[order[:-1]]
    step = np.diff(t[order])
    bad = same & (step <= 0)
    if bad.any():
        k = np.flatnonzero(bad)
        j = k[np.argmin(order[k + 1])]               # the first such row in the file
        a, b = int(order[j]), int(order[j + 1])
        agent = ids[codes[b]]
        if t[b] == t[a]:
            raise StvizError(f"{name}: {where} {rows.lines[b]}: individual {agent}: time {fmt_num(t[b])} "
                             f"again (also {where} {rows.lines[a]}); two rows at one time")
        raise StvizError(f"{name}: {where} {rows.lines[b]}: individual {agent}: time {fmt_num(t[b])} "
                         f"before {fmt_num(t[a])} of {where} {rows.lines[a]}; each individual's "
                         f"times must increase")
    steps = step[same]
    if not steps.size:
        raise StvizError(f"{name}: cannot determine the frame rate of the {what} file: no "
                         f"individual has two rows (a single time step?)")
    mean = float(steps.mean())
    rate = round(1 / mean) if mean >= 1e-300 else math.inf
    if not FPS_RANGE[0] <= rate <= FPS_RANGE[1]:
        k = np.flatnonzero(same)[np.argmax(steps)] if rate < 1 else np.flatnonzero(same)[np.argmin(steps)]
        a, b = int(order[k]), int(order[k + 1])
        raise StvizError(f"{name}: a mean time step of {fmt_num(mean)} s gives a frame rate of "
                         f"{fmt_num(rate)} (the rounded inverse of the mean step, as PedPy reads "
                         f"it), outside {FPS_RANGE[0]:g}..{FPS_RANGE[1]:g}; the "
                         f"{'largest' if rate < 1 else 'smallest'} step: individual {ids[codes[b]]}, "
                         f"time {fmt_num(t[a])} ({where} {rows.lines[a]}) to {fmt_num(t[b])} "
                         f"({where} {rows.lines[b]})")
    if fps is not None and not math.isclose(check_fps(fps, f"{name}: fps"), rate, rel_tol=1e-9):
        raise StvizError(f"{name}: fps={fmt_num(fps)} given, but the file says {fmt_num(rate)} "
                         f"frames per second (the rounded inverse of its mean time step)")
    frames = t * rate
    far = ~(np.abs(frames) <= MAX_FRAME)
    if far.any():
        r = int(np.argmax(far))
        raise StvizError(f"{name}: {where} {rows.lines[r]}: individual {ids[codes[r]]}: time "
                         f"{fmt_num(t[r])} s is frame {fmt_num(frames[r])} at {fmt_num(rate)} "
                         f"fps, beyond +-{MAX_FRAME:g}")
    return np.round(frames), float(rate)


def read_timed(path, layout, fmt, fps=None, interpolate=False, meta=None):
    """A time-based table file (crowd:it, Pathfinder CSV, Viswalk) as a Motion:
    read_table, PedPy's frame rule (frames_from_times), the PedPy readers' checks."""
    from .files import check_readable
    from .reading import current_limits
    name = str(path)
    check_readable(path, "trajectory file")
    limits = current_limits()
    rows, _ = read_table(path, name, layout, limits.max_rows, limits)
    return motion_from_rows_timed(rows, name, layout.what, fmt, fps, interpolate, meta)


def check_xy(rows, xy, name, where="line"):
    """Positions finite and within +-MAX_COORD metres, else the first bad row named."""
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(xy) <= MAX_COORD).all(axis=1)
    if bad.any():
        r = int(np.argmax(bad))
        x, y = (fmt_num(v) for v in xy[r])
        what = ("NaN" if np.isnan(xy[r]).any() else "infinite" if not np.isfinite(xy[r]).all()
                else f"beyond +-{MAX_COORD:g} m (coordinates must be metres):")
        raise StvizError(f"{name}: {where} {rows.lines[r]}: individual {rows.agents[rows.codes[r]]}: "
                         f"{what} position ({x}, {y})")


def motion_from_rows_timed(rows, name, what, fmt, fps=None, interpolate=False, meta=None,
                           where="line"):
    """Rows of a time column (read_table) as a Motion (frames_from_times)."""
    from .pedpy_data import motion_from_columns
    ids = rows.agents
    check_xy(rows, rows.xy, name, where)
    frames, rate = frames_from_times(rows, ids, name, what, fps, where)
    id_values = np.asarray(ids, np.int64)[rows.codes]
    return motion_from_columns(id_values, frames, rows.xy, rate, name, fmt, interpolate=interpolate,
                               meta=meta, time_based=True)
