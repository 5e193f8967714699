"""ETH/UCY trajectories: whitespace layout ``frame person x y [more columns
ignored]``, as in the ETH and UCY pedestrian data sets (numbers may be
written as floats, e.g. ``"0.0"``)."""
from __future__ import annotations

import math
import re

import numpy as np

from ..errors import StvizError
from .csv import FAST_BYTES, _factorize, fast_table, line_numbers
from .rows import (INT_RE, MAX_INT_ID, int_key, RowCollector, _Rows, _short, codes_of, fmt_num, is_number,
                   parse_number, with_id_fallback)

#: Default fps of ETH/UCY files: the videos run at 25 fps and are annotated
#: every 10th frame, so consecutive annotated frames are 0.4 s apart.
ETHUCY_FPS = 2.5


def parse_ethucy(text, name) -> _Rows:
    """The data rows of ETH/UCY `text` (all in memory: for small inputs)."""
    coll = RowCollector(name)
    _parse_block_slow(text, name, 1, coll, "text")
    if not coll.n:
        raise StvizError(f"{name}: empty file (no data rows)")
    return coll.rows()


def read_ethucy_rows(blocks, name, max_rows=None) -> _Rows:
    """The data rows of an ETH/UCY file streamed as `blocks` (reading.TextBlocks):
    plain-ASCII blocks of at least FAST_BYTES by pandas' C parser, when it reads
    them exactly as str.split would; any other block (or one it refuses) line
    by line, with messages naming the line, individual and frame.  Ids are read as
    numbers while every one is integral (ethucy_ids); a file that turns out to
    mix them with names is read again, ids as written."""
    return with_id_fallback(_read_ethucy_rows, blocks, name, max_rows)


def _read_ethucy_rows(blocks, name, max_rows, mode):
    coll = RowCollector(name, max_rows)
    for line, block in blocks:
        if coll.kind is True:
            mode = "text"
        if len(block) >= FAST_BYTES and not _ODD.search(block) and \
                _parse_block_fast(block, line, coll, mode):
            continue
        _parse_block_slow(block.decode("utf-8"), name, line, coll, mode)
    if not coll.n:
        raise StvizError(f"{name}: empty file (no data rows)")
    return coll.rows()


# bytes on which pandas and str.split could disagree: non-ASCII (Unicode
# whitespace), control characters other than tab/newline, quotes
_ODD = re.compile(rb'[^\t\n\r\x20-\x7e]|"')


def _integral(a):
    """The int an ETH/UCY id stands for ("3", "3.0"), or None: not a number of the
    readers' grammar (rows.NUMBER_RE), not integral, or beyond +-MAX_INT_ID (a
    name then, kept as written)."""
    if not is_number(a):
        return None
    v = float(a)
    if not (math.isfinite(v) and v == int(v) and abs(v) <= MAX_INT_ID):     # float: < 2**63
        return None
    return int(v)


def _keys(raw, mode):
    """Id keys: ints when reading numbers and every id is an integral number
    ("3", "3.0"), else the strings as written."""
    if mode == "number":
        values = [_integral(a) for a in raw]
        return list(raw) if None in values else values
    return list(raw)


def _parse_block_slow(text, name, first_line, coll, mode):
    lines, frames, agents, xy = [], [], [], []
    for line, raw in enumerate(_lines(text), first_line):
        parts = raw.split()
        if not parts:
            continue
        if len(parts) < 4:
            raise StvizError(f"{name}: line {line}: {len(parts)} columns, need at least 4 "
                             f"(frame person x y)")
        agent = parts[1]
        if len(agent) > 18 and INT_RE.fullmatch(agent):
            int_key(agent, name, line, "person id")        # beyond int64: named here
        frame = parse_number(parts[0], "frame number", name, line, f" (individual {agent})")
        if not math.isfinite(frame):
            raise StvizError(f"{name}: line {line}: frame number {_short(parts[0])} is not finite "
                             f"(individual {_short(agent)})")
        ctx = f" (individual {agent}, frame {fmt_num(frame)})"
        x = parse_number(parts[2], "x", name, line, ctx)
        y = parse_number(parts[3], "y", name, line, ctx)
        lines.append(line); frames.append(frame); agents.append(agent); xy.append((x, y))
        if coll.max_rows is not None and coll.n + len(lines) > coll.max_rows:
            break
    uniq, codes = codes_of(agents)
    coll.add(lines, frames, xy, _keys(uniq, mode), codes)


def _lines(text):
    """Lines split at \\n (TextBlocks has made every line end one)."""
    return text.split("\n") if text else []


def _parse_block_fast(block, first_line, coll, mode) -> bool:
    df = fast_table(block, (0, 1, 2, 3), r"\s+", np.float64) if mode == "number" else None
    if df is not None:
        uniq = np.unique(df[1].to_numpy(np.float64))
        if not (np.isfinite(uniq).all() and (uniq == np.round(uniq)).all()
                and (np.abs(uniq) < 2.0 ** 63).all()):
            df = None                         # not all integral: the ids as written
    if df is None:
        df = fast_table(block, (0, 1, 2, 3), r"\s+", object)
        if df is None:
            return False
    frames = df[0].to_numpy(np.float64)
    x, y = df[2].to_numpy(np.float64), df[3].to_numpy(np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(frames.sum()) and np.isfinite(x.sum()) and np.isfinite(y.sum())
    if not finite:
        return False
    lines = line_numbers(block, first_line, len(df))
    if lines is None:
        return False
    codes, uniq = _factorize(df[1])
    if uniq.dtype == object:
        if not all(type(a) is str and a for a in uniq) or \
                any(len(a) > 18 and INT_RE.fullmatch(a) for a in uniq):
            return False
        keys = _keys(list(uniq), mode)
    else:
        keys = [int(v) for v in uniq.tolist()]
    xy = np.empty((len(df), 2))
    xy[:, 0], xy[:, 1] = x, y
    coll.add(lines, frames, xy, keys, codes)
    return True


def ethucy_ids(raw, codes=None):
    """ETH/UCY ids: ints if every id is an integral number ("3" or "3.0"), else the
    strings.  `raw` are the per-row ids, or (with `codes`) the distinct ids and
    each row's index into them.  Returns (ids, (M,) codes)."""
    if codes is not None and all(type(a) is int for a in raw):   # read as integers already
        return list(raw), codes
    values = [_integral(a) for a in raw]
    if None in values:
        return codes_of(raw) if codes is None else (list(raw), codes)
    ids, merge = codes_of(values)
    return (ids, merge) if codes is None else (ids, merge[codes])

