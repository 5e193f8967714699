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
    P = np.asarray(positions, dtype=float)
    F, N = P.shape[:2]
    pad = np.full((1, N, 2), np.nan)
    nxt = np.concatenate([P[1:], pad])
    prv = np.concatenate([pad, P[:-1]])
    d = (nxt - prv) / 2
    d = np.where(np.isnan(d), nxt - P, d)
    d = np.where(np.isnan(d), P - prv, d)
    moving = np.hypot(d[..., 0], d[..., 1]) * fps >= min_speed      # NaN compares False
    angle = np.arctan2(d[..., 1], d[..., 0])
    rows = np.arange(F)[:, None]
    last = np.maximum.accumulate(np.where(moving, rows, -1), axis=0)         # last walking row
    first = np.where(moving.any(axis=0), np.argmax(moving, axis=0), -1)     # (N,)
    src = np.where(last >= 0, last, first[None, :])
    out = np.where(src >= 0, angle[np.maximum(src, 0), np.arange(N)[None, :]], 0.0)
    out[np.isnan(P[..., 0])] = np.nan
    return out
