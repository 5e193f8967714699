"""ETH/UCY trajectories: whitespace layout ``frame person x y [more columns
ignored]``, as in the ETH and UCY pedestrian data sets (numbers may be
written as floats, e.g. ``"0.0"``)."""
from __future__ import annotations

import math

from ..errors import StvizError
from .rows import _Rows, codes_of, fmt_num, parse_number

#: Default fps of ETH/UCY files: the videos run at 25 fps and are annotated
#: every 10th frame, so consecutive annotated frames are 0.4 s apart.
ETHUCY_FPS = 2.5


def parse_ethucy(text, name) -> _Rows:
    lines, frames, agents, xy = [], [], [], []
    for line, raw in enumerate(text.splitlines(), 1):
        parts = raw.split()
        if not parts:
            continue
        if len(parts) < 4:
            raise StvizError(f"{name}: line {line}: {len(parts)} columns, need at least 4 "
                             f"(frame person x y)")
        agent = parts[1]
        frame = parse_number(parts[0], "frame number", name, line, f" (agent {agent})")
        if not math.isfinite(frame):
            raise StvizError(f"{name}: line {line}: frame number {parts[0]!r} is not finite (agent {agent})")
        ctx = f" (agent {agent}, frame {fmt_num(frame)})"
        x = parse_number(parts[2], "x", name, line, ctx)
        y = parse_number(parts[3], "y", name, line, ctx)
        lines.append(line); frames.append(frame); agents.append(agent); xy.append((x, y))
    if not lines:
        raise StvizError(f"{name}: empty file (no data rows)")
    return _Rows(lines, frames, agents, xy)



def ethucy_ids(raw):
    """ETH/UCY ids: ints if every id is an integral number ("3" or "3.0"), else the strings."""
    values = []
    for a in raw:
        try:
            v = float(a)
        except ValueError:
            return codes_of(raw)
        if not (math.isfinite(v) and v == int(v)):
            return codes_of(raw)
        values.append(int(v))
    return codes_of(values)

