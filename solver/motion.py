"""Group motion data: F frames x N individuals of 2D positions (metres)."""
from __future__ import annotations

import dataclasses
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


@dataclass(frozen=True)
class Motion:
    """A group motion clip; immutable (frozen: build a new one with `with_`).

    positions : (F, N, 2) float array, metres; NaN where an individual is absent.
                Stored read-only (a view when given a float array: the caller's
                array keeps its own flags); copy it to edit, e.g.
                ``P = m.positions.copy(); P[0] += 1; m.with_(positions=P)``.
    ids       : N individual ids as read from the file (int or str), order of the N axis.
    fps       : frames per second of the F axis.
    frame0    : frame number (in units of the source's stride) of row 0.
    source    : where the data came from (for error messages), or None.
    meta      : format-specific extras (stride, geometry, ...): a copy of the dict
                given, never changed after construction.
    clip      : the clip each individual belongs to (N names, a tuple), or None;
                one name is given to all N.  (A legacy ``meta['clip']`` moves here.)

    Each individual's presence is one contiguous run of frames (readers
    enforce this, interpolating gaps only when asked).

    >>> m = Motion(np.zeros((2, 1, 2)), [7], 10, clip="walk")
    >>> m.clip, m.with_(frame0=5).clip
    (('walk',), ('walk',))
    """

    positions: np.ndarray
    ids: list
    fps: float
    frame0: int = 0
    source: str | None = None
    meta: dict = field(default_factory=dict)
    clip: tuple | None = None

    def __post_init__(self):
        p = np.asarray(self.positions, dtype=float)
        where = self.source or "motion"
        if p.ndim != 3 or p.shape[2] != 2:
            raise StvizError(f"{where}: positions must be shaped (F, N, 2), got {p.shape}")
        if len(self.ids) != p.shape[1]:
            raise StvizError(f"{where}: {len(self.ids)} ids for {p.shape[1]} individuals")
        if len(set(self.ids)) != len(self.ids):
            raise StvizError(f"{where}: duplicate individual ids")
        fps = check_fps(self.fps, f"{where}: fps")
        half = np.isnan(p[..., 0]) != np.isnan(p[..., 1])
        if half.any():
            f, n = np.argwhere(half)[0]
            raise StvizError(f"{where}: individual {self.ids[n]} frame {f + self.frame0}: x or y missing")
        inside = p.size == 0 or (np.fmax.reduce(p, axis=None) <= MAX_COORD
                                 and np.fmin.reduce(p, axis=None) >= -MAX_COORD)  # NaN ignored
        far = None if inside else np.abs(p) > MAX_COORD  # also infinite; NaN compares False
        if far is not None and far.any():
            f, n = np.argwhere(far.any(axis=2))[0]
            what = "infinite position" if np.isinf(p[f, n]).any() else \
                f"position ({show(p[f, n, 0])}, {show(p[f, n, 1])}) beyond +-{MAX_COORD:g} m"
            raise StvizError(f"{where}: individual {self.ids[n]} frame {f + self.frame0}: {what}")
        meta = dict(self.meta or {})
        clip = self.clip if self.clip is not None else meta.pop("clip", None)
        meta.pop("clip", None)
        if clip is not None:
            clip = (str(clip),) * p.shape[1] if isinstance(clip, str) else tuple(map(str, clip))
            if len(clip) != p.shape[1]:
                raise StvizError(f"{where}: {len(clip)} clip names for {p.shape[1]} individuals")
        p = p.view()                                  # read-only without touching the caller's array
        p.flags.writeable = False
        for name, value in (("positions", p), ("ids", list(self.ids)), ("fps", fps),
                            ("meta", meta), ("clip", clip)):
            object.__setattr__(self, name, value)

    def with_(self, **changes) -> "Motion":
        """A new Motion with `changes` (field=value) and the other fields as here
        (checked like any new Motion).  Changing the individuals (the N axis of
        positions, or ids) without giving `clip` drops the clip names when their
        count no longer fits."""
        if "clip" not in changes and self.clip is not None:
            n = len(changes["ids"]) if "ids" in changes else \
                np.shape(changes.get("positions", self.positions))[1]
            if n != len(self.clip):
                changes["clip"] = None
        return dataclasses.replace(self, **changes)

    # -- shape -----------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_individuals(self) -> int:
        """N, the number of individuals (`n_agents` is the older name)."""
        return self.positions.shape[1]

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
        return self.with_(positions=p[:, keep], ids=[a for a, k in zip(self.ids, keep) if k],
                          frame0=self.frame0 + start, clip=self._clip_at(keep))

    def present_throughout(self) -> "Motion":
        """Only the individuals present in every frame."""
        keep = self.present.all(axis=0)
        return self.select([a for a, k in zip(self.ids, keep) if k])

    def select(self, agents) -> "Motion":
        """The individuals `agents`, in that order."""
        idx = [self.index_of(a) for a in agents]
        return self.with_(positions=self.positions[:, idx], ids=[self.ids[i] for i in idx],
                          clip=self._clip_at(idx))

    def _clip_at(self, index):
        """Clip names of the individuals `index` (bool mask or positions), or None."""
        return None if self.clip is None else tuple(np.asarray(self.clip, dtype=object)[index])

    def copy(self) -> "Motion":
        """The same motion with its own (read-only) positions array."""
        return self.with_(positions=self.positions.copy())
