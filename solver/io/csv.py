"""CSV trajectories: header naming ``frame``, ``agent``, ``x``, ``y`` (any order,
extra columns ignored, whitespace and case around the names tolerated), one
row per individual per frame; fps is given by the caller."""
from __future__ import annotations

import csv
import math
import io
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..motion import Motion
from .files import atomic_path, check_output
from .reading import TextBlocks
from .rows import (INT_RE, RowCollector, _Rows, _short, codes_of, fmt_num, int_key, is_number,
                   parse_number, with_id_fallback)

#: Columns a CSV header must name.
CSV_COLUMNS = ("frame", "agent", "x", "y")

_INT_RE = INT_RE


def is_csv_name(name) -> bool:
    suffixes = [x.lower() for x in Path(name).suffixes]
    return suffixes[-1:] == [".csv"] or suffixes[-2:] in ([".csv", ".gz"], [".csv", ".xz"])



def parse_csv(text, name) -> _Rows:
    """The data rows of CSV `text` (all in memory: for small inputs); `agents`
    holds the distinct raw ids and `codes` each row's index into them."""
    coll = RowCollector(name)
    cols, _ = _parse_block_slow(text, name, 1, None, coll, "text")
    if cols is None:
        raise StvizError(f"{name}: empty file (no data rows)")
    if not coll.n:
        raise StvizError(f"{name}: no data rows (only a header)")
    return coll.rows()


def read_csv_rows(blocks: TextBlocks, name, max_rows=None) -> _Rows:
    """The data rows of a CSV file streamed as `blocks` (reading.TextBlocks).

    Blocks of at least FAST_BYTES without quotes or NUL bytes are parsed by
    pandas' C parser; a block it cannot take exactly as the csv module would
    (an unparsable or non-finite number, an empty id, blank or odd lines) is
    parsed again by the csv module, whose messages name the line, individual
    and frame.  Either way the rows are the ones the csv module reads.  Ids are
    read as integers while every one is written as one (csv_ids); a file that
    turns out to mix them with names is read again, ids as written."""
    return with_id_fallback(_read_csv_rows, blocks, name, max_rows)


def _read_csv_rows(blocks, name, max_rows, mode):
    coll = RowCollector(name, max_rows)
    cols = None
    for line, block in blocks:
        if cols is None:
            cols, line, block = _split_header(block, line, name)
            if not block:
                continue
        if coll.kind is True:                 # names met: no integer parse from now on
            mode = "text"
        if cols is not None and len(block) >= FAST_BYTES and b'"' not in block \
                and b"\x00" not in block and _parse_block_fast(block, line, cols, coll, mode):
            continue
        cols, _ = _parse_block_slow(block.decode("utf-8"), name, line, cols, coll, mode)
    if cols is None:
        raise StvizError(f"{name}: empty file (no data rows)")
    if not coll.n:
        raise StvizError(f"{name}: no data rows (only a header)")
    return coll.rows()


def _split_header(block, line, name):
    """(cols, first line after the header, the rest of the block) if the block's
    first non-blank row is a one-line header; else (None, line, block) and the
    csv module reads the header with the rows."""
    at = 0
    while at < len(block):
        end = block.find(b"\n", at)
        end = len(block) if end < 0 else end + 1
        text = block[at:end].decode("utf-8")
        if text.count('"') % 2:
            return None, line, block[at:]
        row = next(csv.reader([text.rstrip("\r\n")], skipinitialspace=True), [])
        if any(f.strip() for f in row):
            return _csv_header(row, name, line), line + 1, block[end:]
        at, line = end, line + 1
    return None, line, b""


#: Blocks smaller than this are parsed by the csv module alone (no pandas import).
FAST_BYTES = 1 << 20


class Quoted(str):
    """An id written in double quotes: kept exactly as written (spaces, line
    breaks), and a name even when it looks like an integer ("7")."""


def _id_text(field, quoted):
    """The id of a CSV field: a quoted one exactly as written, an unquoted one
    without surrounding whitespace."""
    return Quoted(field) if quoted else field.strip()


def _keys(raw, mode, name="", lines=None):
    """Id keys of the ids of a block (see _id_text): ints when reading numbers and
    every one is an unquoted integer, else the strings.  `lines` (the line of
    each raw id, or the block's first line) names an integer beyond int64."""
    if mode == "number" and all(type(a) is not Quoted and _INT_RE.fullmatch(a) for a in raw):
        out = []
        for k, a in enumerate(raw):
            line = lines if not isinstance(lines, list) else lines[k]
            out.append(int_key(a, name, line))
        return out
    return list(raw)


def _parse_block_slow(text, name, first_line, cols, coll, mode):
    """Rows of one block of whole lines by the csv module; the header first if
    `cols` is None.  Returns (cols, rows added)."""
    # lines end at \n only (TextBlocks made every line end one); a \r inside quotes is data
    reader = csv.reader(io.StringIO(text, newline="\n"), skipinitialspace=True)
    lines, frames, agents, xy, first_of = [], [], [], [], {}
    need = max(cols) + 1 if cols is not None else None
    quotes = '"' in text
    raw_lines = text.split("\n") if quotes else None
    try:
        at = 0                                  # line (0-based in text) where the next row starts
        for row in reader:
            line = first_line + at
            start, at = at, reader.line_num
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
            field = row[ca]
            quoted = quotes and (field != field.strip() or _INT_RE.fullmatch(field) is not None) \
                and _quoted_field("\n".join(raw_lines[start:at]), ca)
            agent = _id_text(field, quoted)
            if not agent:
                raise StvizError(f"{name}: line {line}: empty id in column 'agent'")
            who = _short(agent) if len(agent) > 24 else agent
            frame = parse_number(row[cf], "frame number", name, line, f" (individual {who})")
            if not math.isfinite(frame):
                raise StvizError(f"{name}: line {line}: frame number {_short(row[cf].strip())} is "
                                 f"not finite (individual {who})")
            ctx = f" (individual {who}, frame {fmt_num(frame)})"
            x = parse_number(row[cx], "x", name, line, ctx)
            y = parse_number(row[cy], "y", name, line, ctx)
            lines.append(line); frames.append(frame); agents.append(agent); xy.append((x, y))
            first_of.setdefault(agent, line)
            if coll.max_rows is not None and coll.n + len(lines) > coll.max_rows:
                break
    except csv.Error as exc:
        raise StvizError(f"{name}: line {first_line - 1 + reader.line_num}: malformed CSV: {exc}") from exc
    uniq, codes = codes_of(agents)
    coll.add(lines, frames, xy, _keys(uniq, mode, name, [first_of[a] for a in uniq]), codes)
    return cols, len(lines)


def _quoted_field(record, k) -> bool:
    """Whether field `k` of one CSV record (its raw text) is written in double
    quotes (after the spaces the reader skips).  The csv module gives a field's
    value, not how it was written; quoting decides what an id is (Quoted)."""
    at, n = 0, len(record)
    for i in range(k + 1):
        while at < n and record[at] == " ":
            at += 1
        if at < n and record[at] == '"':
            if i == k:
                return True
            at += 1
            while at < n:                      # to the closing quote ("" is a quote inside)
                if record[at] == '"':
                    if record[at + 1:at + 2] != '"':
                        break
                    at += 1
                at += 1
        elif i == k:
            return False
        comma = record.find(",", at)
        if comma < 0:
            return False
        at = comma + 1
    return False


def _parse_block_fast(block, first_line, cols, coll, mode) -> bool:
    """Rows of one block by pandas' C parser, if it reads them exactly as the csv
    module would; False (nothing added) otherwise."""
    cf, ca, cx, cy = cols
    # ids as text (pandas would read "3.0" as the integer 3, which CSV keeps as a name)
    df = fast_table(block, cols, ",", object)
    if df is None:
        return False
    frames = df[cf].to_numpy(np.float64)
    x, y = df[cx].to_numpy(np.float64), df[cy].to_numpy(np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(frames.sum()) and np.isfinite(x.sum()) and np.isfinite(y.sum())
    if not finite:
        return False                          # the csv module names the row
    lines = line_numbers(block, first_line, len(df))
    if lines is None:
        return False
    codes, uniq = _factorize(df[ca])
    if uniq.dtype == object:
        if not all(type(a) is str for a in uniq):
            return False                      # a missing field
        try:
            keys = _keys([a.strip() for a in uniq], mode)
        except StvizError:
            return False                      # an integer beyond int64: the csv module names its line
        if "" in keys:
            return False                      # an empty id: named by the csv module
    else:
        keys = uniq.tolist()
    xy = np.empty((len(df), 2))
    xy[:, 0], xy[:, 1] = x, y
    coll.add(lines, frames, xy, keys, codes)
    return True


def _factorize(column):
    import pandas as pd
    codes, uniq = pd.factorize(column.to_numpy(), use_na_sentinel=False)
    return codes, uniq


def fast_table(block, cols, sep, agent_dtype):
    """`block` parsed by pandas' C parser: columns `cols` = (frame, agent, x, y)
    indexes, numbers as float64 (exactly as float() reads them), ids as
    `agent_dtype`; None when the parser refuses the block."""
    import pandas as pd
    cf, ca, cx, cy = cols
    kw = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    try:
        return pd.read_csv(io.BytesIO(block), header=None, sep=sep, engine="c", usecols=list(cols),
                           dtype={cf: np.float64, cx: np.float64, cy: np.float64, ca: agent_dtype},
                           na_filter=False, skip_blank_lines=True, quoting=csv.QUOTE_NONE,
                           encoding="utf-8", **kw)
    except (ValueError, TypeError, OverflowError, pd.errors.ParserError, pd.errors.EmptyDataError,
            IndexError, KeyError, UnicodeDecodeError):
        return None


def line_numbers(block, first_line, n_rows):
    """The line numbers of the non-blank lines of `block` (lines holding more than
    spaces and tabs): `first_line` when all n_rows lines are, else an array; None
    when there are not n_rows of them."""
    n_lines = block.count(b"\n") + (0 if block.endswith(b"\n") else 1)
    if n_lines == n_rows:
        return first_line
    arr = np.frombuffer(block, np.uint8)
    ends = np.flatnonzero(arr == 10)
    ink = np.flatnonzero((arr != 32) & (arr != 9) & (arr != 10) & (arr != 13))
    keep = np.unique(np.searchsorted(ends, ink))
    if len(keep) != n_rows:
        return None
    return keep.astype(np.int64) + first_line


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



def csv_ids(raw, codes=None):
    """CSV ids: ints if every id is written as an integer, else the strings.
    `raw` are the per-row ids, or (with `codes`) the distinct ids and each row's
    index into them.  Returns (ids, (M,) codes)."""
    if codes is None:
        if all(_INT_RE.fullmatch(a) for a in raw):
            return codes_of([int(a) for a in raw])
        return codes_of(raw)
    if all(type(a) is int for a in raw):                  # read as integers already
        return list(raw), codes
    # names (the reader met a name, or a quoted id): every id as written
    return [str(a) for a in raw], codes



CHUNK_ROWS = 200_000


def _cell(text: str) -> str:
    """A CSV id cell: quoted (with doubled quotes) when it holds a comma, a quote
    or a line break, has whitespace around it, or looks like an integer (a name
    "7" or "007": quoted, it reads back as that name, not as the number 7)."""
    if any(c in text for c in ',"\r\n') or text != text.strip() or not text \
            or _INT_RE.fullmatch(text):
        return '"' + text.replace('"', '""') + '"'
    return text


def write_csv(motion: Motion, path, frame_numbers: str = "index", progress=None) -> Path:
    """Write ``motion`` as CSV ``frame,agent,x,y``, atomically; return ``Path(path)``.

    One row per present (frame, individual), sorted by frame then by the N order of
    ``motion.ids``.  x and y are written with ``repr`` (shortest exact form),
    so ``read_motion(path, fps=motion.fps)`` gives back bit-equal positions,
    equal ids and equal frame0 -- as it does for anything read_motion returns.
    In general this needs: ids in order of first appearance (the reader's
    order; otherwise they come back permuted, data intact), someone present
    in the first and last rows (empty leading/trailing frames are not
    representable), ids that are ints or non-empty strings (a string is
    quoted when it holds a comma, quote or line break, has whitespace around
    it or looks like an integer, and read back exactly), and mostly
    consecutive occupied frames (so the stride read back is 1).

    frame_numbers : 'index' (default) writes ``frame index + motion.frame0``;
        'source' writes the source file's frame numbers
        (``(frame0 + i) * meta['stride'] + meta['frame_offset']``, as recorded by
        :func:`read_motion`), so the file lines up with the original data.

    Written a block of frames at a time (bounded memory); ``progress(rows
    written, rows)`` after each block.  Refuses (StvizError) to overwrite
    ``motion.source``.
    """
    path = Path(path)
    check_output(path, motion.source)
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

    frames = [frame_text(i) for i in range(motion.n_frames)]
    ids = [str(a) if isinstance(a, (int, np.integer)) and not isinstance(a, bool) else _cell(str(a))
           for a in motion.ids]
    f_all, n_all, xy_all = motion.samples_by_frame()          # by frame, then N order
    total = len(f_all)
    done = 0
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        # a block of rows at a time: bounded memory, progress on large writes
        if not total and progress is not None:
            progress(0, 0)
        for r0 in range(0, total, CHUNK_ROWS):
            f_idx, n_idx = f_all[r0:r0 + CHUNK_ROWS], n_all[r0:r0 + CHUNK_ROWS]
            xs = xy_all[r0:r0 + CHUNK_ROWS, 0].tolist()
            ys = xy_all[r0:r0 + CHUNK_ROWS, 1].tolist()
            fh.write("".join(f"{frames[f]},{ids[n]},{x!r},{y!r}\n"
                             for f, n, x, y in zip(f_idx.tolist(), n_idx.tolist(), xs, ys)))
            done += len(xs)
            if progress is not None:
                progress(done, total)
    return path

