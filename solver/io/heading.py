"""Walking direction of every individual at every frame (orientations of the
JuPedSim and USD writers)."""
from __future__ import annotations

import numpy as np


def headings(positions: np.ndarray, fps: float, min_speed: float = 0.05) -> np.ndarray:
    """(F, N) heading angles in radians (0 = +x, counter-clockwise), NaN where absent.

    positions : (F, N, 2), NaN where absent.
    The direction of the central difference (one-sided at the ends of a
    presence); where the speed is below ``min_speed`` m/s the last heading
    while walking is held (before the first step: the first one); someone
    who never walks faces +x.

    >>> P = np.array([[[0.0, 0.0]], [[0.0, 1.0]], [[0.0, 2.0]]])
    >>> np.degrees(headings(P, fps=1.0))[:, 0].tolist()
    [90.0, 90.0, 90.0]
    """
    from ..motion import _run_index, runs_of
    P = np.asarray(positions, dtype=float)
    starts, offsets, xy = runs_of(P)
    out = np.full(P.shape[:2], np.nan)
    n, f = _run_index(starts, offsets)
    out[f, n] = run_headings(offsets, xy, fps, min_speed)
    return out


def run_headings(offsets, xy, fps: float, min_speed: float = 0.05) -> np.ndarray:
    """`headings` of runs: (S,) angles of the samples xy (S, 2), individual n's
    run being xy[offsets[n]:offsets[n + 1]] (one sample per frame, NaN in a
    gap); NaN where a sample is NaN.  The same numbers as `headings` of the
    dense array, with memory following the samples."""
    xy = np.asarray(xy, dtype=float)
    offsets = np.asarray(offsets, np.int64)
    S = len(xy)
    if S == 0:
        return np.zeros(0)
    run = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    same = run[:-1] == run[1:]                          # sample k and k + 1 in one run
    nxt = np.full((S, 2), np.nan)
    prv = np.full((S, 2), np.nan)
    nxt[:-1][same] = xy[1:][same]
    prv[1:][same] = xy[:-1][same]
    d = (nxt - prv) / 2
    d = np.where(np.isnan(d), nxt - xy, d)
    d = np.where(np.isnan(d), xy - prv, d)
    moving = np.hypot(d[:, 0], d[:, 1]) * fps >= min_speed      # NaN compares False
    angle = np.arctan2(d[:, 1], d[:, 0])
    k = np.arange(S)
    last = np.maximum.accumulate(np.where(moving, k, -1))         # last walking sample ...
    last = np.where(last >= offsets[:-1][run], last, -1)          # ... of this run
    walk = np.nonzero(moving)[0]
    at = np.searchsorted(walk, offsets[:-1])
    first = np.full(len(offsets) - 1, -1)
    ok = at < len(walk)
    ok[ok] &= walk[at[ok]] < offsets[1:][ok]
    first[ok] = walk[at[ok]]                                      # first walking sample of each run
    src = np.where(last >= 0, last, first[run])
    out = np.where(src >= 0, angle[np.maximum(src, 0)], 0.0)
    out[np.isnan(xy[:, 0])] = np.nan
    return out
