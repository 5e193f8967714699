"""Thunderhead Pathfinder occupant output, CSV or JSON, read as PedPy reads it.

CSV: comma-separated with columns id, t, x, y (a unit line right after the
header is dropped).  JSON: occupant id -> time -> {"position": {"x", "y"}}.  The
frame rate comes from the time steps (the rounded inverse of their mean).
Both are read by stviz within the read limits (solver.io.table; the JSON text
whole, within max_bytes and max_rows), every row read or refused by name:
PedPy drops rows it cannot parse (a time written 1e-1) without a word.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import StvizError
from .files import check_readable
from .reading import current_limits, read_bytes, too_many_rows
from .rows import INT_RE, RowCollector, _short, int_key, is_number
from .table import Layout, motion_from_rows_timed, read_timed

FORMAT = "pathfinder"
LAYOUT = Layout("Pathfinder CSV", ",", ("id", "t", "x", "y"), unit_line=True)


def looks_like(head: str, name: str) -> bool:
    """A ``.json`` file, or CSV whose header names t, id, x and y."""
    if Path(name).suffix.lower() == ".json":
        return True
    first = next((ln for ln in head.lstrip("\ufeff").splitlines() if ln.strip()), "")
    return {"t", "id", "x", "y"} <= {c.strip() for c in first.split(",")}


def read_pathfinder(path, fps=None, interpolate=False):
    """CSV or JSON, told apart by the first character ('{' or '[' is JSON)."""
    name = str(path)
    check_readable(path, "trajectory file")
    try:
        with open(path, "rb") as fh:
            is_json = fh.read(64).lstrip(b"\xef\xbb\xbf \t\r\n").startswith((b"{", b"["))
    except OSError as exc:
        raise StvizError(f"{name}: cannot read: {exc.strerror or exc}") from exc
    meta = {"layout": "json" if is_json else "csv"}
    if not is_json:
        return read_timed(path, LAYOUT, FORMAT, fps=fps, interpolate=interpolate, meta=meta)
    rows = read_pathfinder_json(path, name)
    return motion_from_rows_timed(rows, name, "Pathfinder JSON", FORMAT, fps, interpolate, meta,
                                  where="row")


#: JSON numbers as json gives them (not bool, which is an int subclass).
_NUMBER = (int, float)


def read_pathfinder_json(path, name):
    """The rows of a Pathfinder JSON file (rows._Rows; lines are the row's index)."""
    limits = current_limits()
    what = "Pathfinder JSON"
    try:
        text = read_bytes(path, name, limits).decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise StvizError(f"{name}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    n_rows = 0

    def pairs(items):                          # every object as json parses it, innermost first
        nonlocal n_rows
        obj = dict(items)
        if len(obj) != len(items):
            keys = [k for k, _ in items]
            dup = next(k for k in keys if keys.count(k) > 1)
            raise StvizError(f"{name}: cannot read {what} file: key {_short(dup)} appears twice "
                             f"in one object (one of them would be lost)")
        if "position" in obj:                  # a row: counted while parsing, within max_rows
            n_rows += 1
            if limits.max_rows is not None and n_rows > limits.max_rows:
                raise too_many_rows(name, limits.max_rows, f"row {n_rows}")
            pos = obj["position"]              # a good one kept as an (x, y) tuple: less memory
            if type(pos) is dict:
                x, y = pos.get("x"), pos.get("y")
                if type(x) in _NUMBER and type(y) in _NUMBER:
                    return (float(x), float(y))
        return obj                             # (anything else is named below)

    try:
        data = json.loads(text, object_pairs_hook=pairs)
    except RecursionError:                     # json's parser recursed ~1000 deep
        raise StvizError(f"{name}: cannot read {what} file: nested too deep (its layout is "
                         f"occupant id -> time -> position -> x, y)") from None
    except StvizError:
        raise
    except ValueError as exc:                  # JSONDecodeError; an integer of > 4300 digits
        why = ("a number of more than 4300 digits" if "integer string conversion" in str(exc)
               else " ".join(str(exc).split())[:200])
        raise StvizError(f"{name}: cannot read {what} file: {why}") from None
    del text
    if not isinstance(data, dict) or not data:
        raise StvizError(f"{name}: cannot read {what} file: the top level must be an object of "
                         f"individual ids, got {type(data).__name__ if data else 'an empty one'}")
    coll = RowCollector(name, limits.max_rows)
    n = 0
    for agent, times in data.items():
        a = agent.strip()
        if not INT_RE.fullmatch(a):
            raise StvizError(f"{name}: cannot read {what} file: individual id {_short(agent)} is not "
                             f"an integer")
        key = int_key(a, name, "individual ids")
        if not isinstance(times, dict):
            got = "a position" if type(times) is tuple else type(times).__name__
            raise StvizError(f"{name}: individual {a}: expected an object of times, got {got}")
        ts, xy = [], []
        for t_text, rec in times.items():
            if not is_number(t_text) or not math.isfinite(float(t_text)):
                raise StvizError(f"{name}: individual {a}: time {_short(t_text)} is not a finite number")
            if type(rec) is not tuple:             # pairs() made every good record a tuple
                raise StvizError(f"{name}: individual {a} time {_short(t_text)}: expected "
                                 f'{{"position": {{"x": number, "y": number}}}}')
            ts.append(float(t_text))
            xy.append(rec)
        if ts:
            order = np.argsort(ts, kind="stable")     # PedPy sorts by id, then time
            lines = n + 1 + order                     # "row": its place in the file
            coll.add(lines, np.asarray(ts)[order], np.asarray(xy, np.float64)[order],
                     [key], np.zeros(len(ts), np.int64))
            n += len(ts)
    if not coll.n:
        raise StvizError(f"{name}: cannot read {what} file: no trajectory rows")
    return coll.rows()
