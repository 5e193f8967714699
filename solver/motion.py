"""Group motion data: F frames x N individuals of 2D positions (metres)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import StvizError
from .validate import MAX_COORD, check_fps, show


def as_complex(P: np.ndarray) -> np.ndarray:
    """(..., 2) float positions -> (...) complex x + iy (NaN stays NaN)."""
    P = np.asarray(P, float)
    return P[..., 0] + 1j * P[..., 1]


def as_xy(z: np.ndarray) -> np.ndarray:
    """(...) complex -> (..., 2) float positions."""
    z = np.asarray(z)
    return np.stack([z.real, z.imag], axis=-1)


@dataclass
class Motion:
    """A group motion clip.

    positions : (F, N, 2) float array, metres; NaN where an individual is absent.
    ids       : N individual ids as read from the file (int or str), order of the N axis.
    fps       : frames per second of the F axis.
    frame0    : frame number (in units of the source's stride) of row 0.
    source    : where the data came from (for error messages), or None.

    Each individual's presence is one contiguous run of frames (readers
    enforce this, interpolating gaps only when asked).
    """

    positions: np.ndarray
    ids: list
    fps: float
    frame0: int = 0
    source: str | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        p = np.asarray(self.positions, dtype=float)
        where = self.source or "motion"
        if p.ndim != 3 or p.shape[2] != 2:
            raise StvizError(f"{where}: positions must be shaped (F, N, 2), got {p.shape}")
        if len(self.ids) != p.shape[1]:
            raise StvizError(f"{where}: {len(self.ids)} ids for {p.shape[1]} individuals")
        if len(set(self.ids)) != len(self.ids):
            raise StvizError(f"{where}: duplicate individual ids")
        check_fps(self.fps, f"{where}: fps")
        half = np.isnan(p[..., 0]) != np.isnan(p[..., 1])
        if half.any():
            f, n = np.argwhere(half)[0]
            raise StvizError(f"{where}: agent {self.ids[n]} frame {f + self.frame0}: x or y missing")
        inside = p.size == 0 or (np.fmax.reduce(p, axis=None) <= MAX_COORD
                                 and np.fmin.reduce(p, axis=None) >= -MAX_COORD)  # NaN ignored
        far = None if inside else np.abs(p) > MAX_COORD  # also infinite; NaN compares False
        if far is not None and far.any():
            f, n = np.argwhere(far.any(axis=2))[0]
            what = "infinite position" if np.isinf(p[f, n]).any() else \
                f"position ({show(p[f, n, 0])}, {show(p[f, n, 1])}) beyond +-{MAX_COORD:g} m"
            raise StvizError(f"{where}: agent {self.ids[n]} frame {f + self.frame0}: {what}")
        self.positions = p
        self.ids = list(self.ids)
        self.fps = float(self.fps)

    # -- shape -----------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_agents(self) -> int:
        return self.positions.shape[1]

    @property
    def present(self) -> np.ndarray:
        """(F, N) bool: individual n has a position at frame f."""
        return ~np.isnan(self.positions[..., 0])

    @property
    def times(self) -> np.ndarray:
        """(F,) seconds from the clip's first frame."""
        return np.arange(self.n_frames) / self.fps

    def index_of(self, agent) -> int:
        """Position of individual `agent` on the N axis (ids compare as read, or as str)."""
        try:
            return self.ids.index(agent)
        except ValueError:
            pass
        s = str(agent)
        for i, a in enumerate(self.ids):
            if str(a) == s:
                return i
        raise StvizError(f"{self.source or 'motion'}: no individual with id {agent!r}")

    # -- helpers a user needs on real data --------------------------------
    def window(self, start: int, stop: int) -> "Motion":
        """Frames [start, stop) (row indices); individuals absent throughout are dropped."""
        if not (0 <= start < stop <= self.n_frames):
            raise StvizError(
                f"{self.source or 'motion'}: frame window [{start}, {stop}) outside 0..{self.n_frames}")
        p = self.positions[start:stop]
        keep = ~np.isnan(p[..., 0]).all(axis=0)
        return Motion(p[:, keep], [a for a, k in zip(self.ids, keep) if k], self.fps,
                      self.frame0 + start, self.source, dict(self.meta))

    def present_throughout(self) -> "Motion":
        """Only the individuals present in every frame."""
        keep = self.present.all(axis=0)
        return self.select([a for a, k in zip(self.ids, keep) if k])

    def select(self, agents) -> "Motion":
        """The individuals `agents`, in that order."""
        idx = [self.index_of(a) for a in agents]
        return Motion(self.positions[:, idx], [self.ids[i] for i in idx], self.fps,
                      self.frame0, self.source, dict(self.meta))

    def copy(self) -> "Motion":
        return Motion(self.positions.copy(), list(self.ids), self.fps, self.frame0,
                      self.source, dict(self.meta))


# -- runs: each individual's presence as one stretch of samples -----------------
def runs_of(P: np.ndarray):
    """(F, N, 2) positions (NaN where absent) -> (starts (N,), offsets (N+1,), xy (S, 2)):
    individual n's run covers frames starts[n] .. starts[n] + len - 1 (from its
    first to its last present frame; NaN inside stays NaN) and its samples are
    xy[offsets[n]:offsets[n + 1]].  Absent throughout: start 0, length 0."""
    P = np.asarray(P, float)
    F, N = P.shape[:2]
    present = ~np.isnan(P[..., 0])
    anyp = present.any(axis=0)
    first = np.where(anyp, present.argmax(axis=0), 0)
    last = np.where(anyp, F - 1 - present[::-1].argmax(axis=0), -1)
    lengths = np.maximum(last - first + 1, 0)
    offsets = np.zeros(N + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    n = np.repeat(np.arange(N), lengths)
    f = np.arange(offsets[-1]) - np.repeat(offsets[:-1] - first, lengths)
    return first.astype(np.int64), offsets, P[f, n]


def dense_of(n_frames: int, starts, offsets, xy) -> np.ndarray:
    """Runs -> (F, N, 2) positions, NaN where absent (the inverse of `runs_of`)."""
    starts, offsets = np.asarray(starts, np.int64), np.asarray(offsets, np.int64)
    N = len(starts)
    lengths = np.diff(offsets)
    P = np.full((n_frames, N, 2), np.nan)
    n = np.repeat(np.arange(N), lengths)
    f = np.arange(offsets[-1]) - np.repeat(offsets[:-1] - starts, lengths)
    P[f, n] = xy
    return P


def _from_runs(cls, ids, starts, samples, fps, frame0=0, source=None, meta=None, *,
               offsets=None, n_frames=None):
    """A Motion from each individual's run: `starts` (N,) first frame (row index),
    and either `samples` a list of N (L_n, 2) arrays, or (with `offsets` (N+1,))
    one (S, 2) array of the runs concatenated.  n_frames defaults to the end of
    the last run."""
    starts = np.asarray(starts, np.int64).ravel()
    if offsets is None:
        parts = [np.asarray(p, float).reshape(-1, 2) for p in samples]
        offsets = np.zeros(len(parts) + 1, np.int64)
        np.cumsum([len(p) for p in parts], out=offsets[1:])
        xy = np.concatenate(parts) if parts else np.zeros((0, 2))
    else:
        offsets = np.asarray(offsets, np.int64).ravel()
        xy = np.asarray(samples, float).reshape(-1, 2)
    if n_frames is None:
        n_frames = int((starts + np.diff(offsets)).max(initial=0))
    return cls(dense_of(n_frames, starts, offsets, xy), ids, fps, frame0, source, meta or {})


Motion.from_runs = classmethod(_from_runs)


def _runs(self):
    r = self.__dict__.get("_runs_cache")
    if r is None or r[0] is not self.positions:
        r = (self.positions, *runs_of(self.positions))
        self.__dict__["_runs_cache"] = r
    return r[1:]


Motion.starts = property(lambda self: _runs(self)[0], doc="(N,) first frame (row) of each run")
Motion.offsets = property(lambda self: _runs(self)[1], doc="(N+1,) run n is xy[offsets[n]:offsets[n+1]]")
Motion.xy = property(lambda self: _runs(self)[2], doc="(S, 2) the runs' samples, concatenated")
