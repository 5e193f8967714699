"""Group motion data: N individuals over F frames of 2D positions (metres),
stored as each individual's run of samples."""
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


# -- runs: each individual's presence as one stretch of samples -----------------
def _run_index(starts, offsets):
    """(S,) individual and (S,) frame of every sample of the runs."""
    lengths = np.diff(offsets)
    n = np.repeat(np.arange(len(starts), dtype=np.int64), lengths)
    f = np.arange(offsets[-1], dtype=np.int64) - np.repeat(offsets[:-1] - starts, lengths)
    return n, f


def runs_of(P: np.ndarray):
    """(F, N, 2) positions (NaN where absent) -> (starts (N,), offsets (N+1,), xy (S, 2)):
    individual n's run covers frames starts[n] .. starts[n] + len - 1 (from its
    first to its last frame with a coordinate; NaN inside stays NaN) and its
    samples are xy[offsets[n]:offsets[n + 1]].  Absent throughout: start 0, length 0."""
    P = np.asarray(P, float)
    F, N = P.shape[:2]
    if F == 0:                                   # no frames: every run is empty
        return np.zeros(N, np.int64), np.zeros(N + 1, np.int64), np.zeros((0, 2))
    present = ~(np.isnan(P[..., 0]) & np.isnan(P[..., 1]))
    anyp = present.any(axis=0)
    first = np.where(anyp, present.argmax(axis=0), 0).astype(np.int64)
    last = np.where(anyp, F - 1 - present[::-1].argmax(axis=0), -1)
    lengths = np.maximum(last - first + 1, 0)
    offsets = np.zeros(N + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    n, f = _run_index(first, offsets)
    return first, offsets, P[f, n]


def dense_of(n_frames: int, starts, offsets, xy) -> np.ndarray:
    """Runs -> (F, N, 2) positions, NaN where absent (the inverse of `runs_of`)."""
    starts, offsets = np.asarray(starts, np.int64), np.asarray(offsets, np.int64)
    P = np.full((n_frames, len(starts), 2), np.nan)
    n, f = _run_index(starts, offsets)
    P[f, n] = xy
    return P


def _trimmed(starts, offsets, xy):
    """The runs with leading and trailing NaN samples cut off (an empty run starts
    at 0): the one form a Motion stores."""
    lengths = np.diff(offsets)
    starts = np.where(lengths > 0, starts, 0)
    here = ~(np.isnan(xy[:, 0]) & np.isnan(xy[:, 1]))
    if here.all():
        return starts, offsets, xy
    n, _ = _run_index(starts, offsets)
    k = np.nonzero(here)[0]
    N = len(starts)
    lo = np.full(N, np.iinfo(np.int64).max, np.int64)
    hi = np.full(N, -1, np.int64)
    np.minimum.at(lo, n[k], k)
    np.maximum.at(hi, n[k], k)
    keep = hi >= 0
    new_len = np.where(keep, hi - lo + 1, 0)
    new_starts = np.where(keep, starts + lo - offsets[:-1], 0)
    new_off = np.zeros(N + 1, np.int64)
    np.cumsum(new_len, out=new_off[1:])
    src = np.arange(new_off[-1], dtype=np.int64) + np.repeat(np.where(keep, lo, 0) - new_off[:-1], new_len)
    return new_starts, new_off, xy[src]


def _frozen(a):
    a = a.view()
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False, init=False, repr=False)
class Motion:
    """A group motion clip; immutable (frozen: build a new one with `with_`).

    Stored as each individual's run (memory follows the samples present, not
    frames x individuals):

    starts    : (N,) int, first frame (row index) of each individual's run.
    offsets   : (N+1,) int; individual n's samples are xy[offsets[n]:offsets[n + 1]],
                one per frame from starts[n] on (its length; 0: absent throughout).
    xy        : (S, 2) float, metres, the runs concatenated.  A run starts and
                ends on a sample; NaN inside is a gap (readers refuse or fill
                gaps, interpolating only when asked).  All three are read-only.
    n_frames  : F, the frames of the clip.
    ids       : N individual ids as read from the file (int or str), order of the N axis.
    fps       : frames per second of the frame axis.
    frame0    : frame number (in units of the source's stride) of row 0.
    source    : where the data came from (for error messages), or None.
    meta      : format-specific extras (stride, geometry, ...): a copy of the dict
                given, never changed after construction.
    clip      : the clip each individual belongs to (N names, a tuple), or None;
                one name is given to all N.  (A legacy ``meta['clip']`` moves here.)

    ``Motion(positions, ids, fps, ...)`` takes a dense (F, N, 2) array (NaN where
    absent) and stores its runs; ``Motion.from_runs`` takes the runs.
    ``positions`` gives the dense (F, N, 2) array back, built on demand (read-only,
    F x N memory: for small scenes; the open/solve/export path does not use it).

    >>> m = Motion(np.zeros((2, 1, 2)), [7], 10, clip="walk")
    >>> m.clip, m.with_(frame0=5).clip
    (('walk',), ('walk',))
    >>> r = Motion.from_runs(["a", "b"], [3, 0], [np.ones((2, 2)), np.zeros((1, 2))], 10)
    >>> r.n_frames, r.starts.tolist(), r.offsets.tolist(), r.positions.shape
    (5, [3, 0], [0, 2, 3], (5, 2, 2))
    """

    ids: list
    fps: float
    frame0: int = 0
    source: str | None = None
    meta: dict = field(default_factory=dict)
    clip: tuple | None = None
    starts: np.ndarray = None
    offsets: np.ndarray = None
    xy: np.ndarray = None
    n_frames: int = 0

    def __init__(self, positions=None, ids=None, fps=None, frame0=0, source=None, meta=None,
                 clip=None, *, starts=None, offsets=None, xy=None, n_frames=None):
        if positions is None and xy is not None:     # the runs (dataclasses.replace comes here)
            m = Motion.from_runs(ids, starts, xy, fps, frame0, source, meta, clip, offsets=offsets,
                                 n_frames=n_frames)
            object.__setattr__(self, "_cache", {})
            for f in ("ids", "fps", "frame0", "source", "meta", "clip", "starts", "offsets", "xy",
                      "n_frames"):
                object.__setattr__(self, f, getattr(m, f))
            return
        if positions is None or ids is None:
            raise TypeError("Motion needs positions (or runs) and ids")
        p = np.asarray(positions, dtype=float)
        where = source or "motion"
        if p.ndim != 3 or p.shape[2] != 2:
            raise StvizError(f"{where}: positions must be shaped (F, N, 2), got {p.shape}")
        if len(ids) != p.shape[1]:
            raise StvizError(f"{where}: {len(ids)} ids for {p.shape[1]} individuals")
        starts, offsets, xy = runs_of(p)
        self._set(ids, fps, frame0, source, meta, clip, starts, offsets, xy, p.shape[0], check=True)

    @classmethod
    def from_runs(cls, ids, starts, samples, fps, frame0=0, source=None, meta=None, clip=None, *,
                  offsets=None, n_frames=None) -> "Motion":
        """A Motion from each individual's run: `starts` (N,) first frame (row
        index) and either `samples` a list of N (L_n, 2) arrays, or (with
        `offsets` (N+1,)) one (S, 2) array of the runs concatenated.  n_frames
        defaults to the end of the last run.  Leading and trailing NaN samples
        are cut off; positions are checked as by the dense constructor."""
        where = source or "motion"
        starts = np.asarray(starts)
        if starts.ndim != 1 or (starts.size and not np.issubdtype(starts.dtype, np.integer)):
            raise StvizError(f"{where}: starts must be N integer frames, got {show(starts)}")
        starts = starts.astype(np.int64)
        if offsets is None:
            parts = [np.asarray(s, float) for s in samples]
            for n, s in enumerate(parts):
                if s.ndim != 2 or s.shape[1] != 2:
                    raise StvizError(f"{where}: samples of individual {n} must be shaped (L, 2), "
                                     f"got {s.shape}")
            offsets = np.zeros(len(parts) + 1, np.int64)
            np.cumsum([len(s) for s in parts], out=offsets[1:])
            xy = np.concatenate(parts) if parts else np.zeros((0, 2))
        else:
            offsets = np.asarray(offsets, np.int64).ravel()
            xy = np.asarray(samples, float)
            if xy.ndim != 2 or xy.shape[1] != 2:
                raise StvizError(f"{where}: samples must be shaped (S, 2), got {xy.shape}")
            if len(offsets) != len(starts) + 1 or offsets[0] != 0 or offsets[-1] != len(xy) or \
                    (np.diff(offsets) < 0).any():
                raise StvizError(f"{where}: offsets must rise from 0 to {len(xy)} in N + 1 = "
                                 f"{len(starts) + 1} steps")
        if len(offsets) != len(starts) + 1:
            raise StvizError(f"{where}: {len(starts)} starts for {len(offsets) - 1} runs")
        if len(ids) != len(starts):
            raise StvizError(f"{where}: {len(ids)} ids for {len(starts)} individuals")
        ends = starts + np.diff(offsets)
        if n_frames is None:
            n_frames = int(ends.max(initial=0))
        if (starts < 0).any() or (ends > n_frames).any():
            n = int(np.argmax((starts < 0) | (ends > n_frames)))
            raise StvizError(f"{where}: individual {ids[n]}'s run (frames {starts[n]}.."
                             f"{ends[n] - 1}) outside 0..{n_frames - 1}")
        self = object.__new__(cls)
        self._set(ids, fps, frame0, source, meta, clip, *_trimmed(starts, offsets, xy), int(n_frames),
                  check=True)
        return self

    def _set(self, ids, fps, frame0, source, meta, clip, starts, offsets, xy, n_frames, check):
        where = source or "motion"
        ids = list(ids)
        N = len(starts)
        if len(ids) != N:
            raise StvizError(f"{where}: {len(ids)} ids for {N} individuals")
        if check and len(set(ids)) != len(ids):
            raise StvizError(f"{where}: duplicate individual ids")
        fps = check_fps(fps, f"{where}: fps")
        if check:
            self._check_samples(ids, frame0, where, starts, offsets, xy)
        meta = dict(meta or {})
        clip = clip if clip is not None else meta.pop("clip", None)
        meta.pop("clip", None)
        if clip is not None:
            clip = (str(clip),) * N if isinstance(clip, str) else tuple(map(str, clip))
            if len(clip) != N:
                raise StvizError(f"{where}: {len(clip)} clip names for {N} individuals")
        for name, value in (("ids", ids), ("fps", fps), ("frame0", frame0), ("source", source),
                            ("meta", meta), ("clip", clip), ("starts", _frozen(starts)),
                            ("offsets", _frozen(offsets)), ("xy", _frozen(xy)),
                            ("n_frames", int(n_frames)), ("_cache", {})):
            object.__setattr__(self, name, value)

    @staticmethod
    def _check_samples(ids, frame0, where, starts, offsets, xy):
        """Both coordinates or neither, finite, within +-MAX_COORD; the first bad
        sample (by frame, then N order) is named."""
        def first_bad(bad):
            k = np.nonzero(bad)[0]
            n = np.searchsorted(offsets, k, side="right") - 1
            f = starts[n] + k - offsets[n]
            j = np.lexsort((n, f))[0]
            return int(k[j]), int(n[j]), int(f[j])

        half = np.isnan(xy[:, 0]) != np.isnan(xy[:, 1])
        if half.any():
            _, n, f = first_bad(half)
            raise StvizError(f"{where}: individual {ids[n]} frame {f + frame0}: x or y missing")
        inside = xy.size == 0 or (np.fmax.reduce(xy, axis=None) <= MAX_COORD
                                  and np.fmin.reduce(xy, axis=None) >= -MAX_COORD)  # NaN ignored
        if not inside:
            far = (np.abs(xy) > MAX_COORD).any(axis=1)        # also infinite; NaN compares False
            k, n, f = first_bad(far)
            p = xy[k]
            what = "infinite position" if np.isinf(p).any() else \
                f"position ({show(p[0])}, {show(p[1])}) beyond +-{MAX_COORD:g} m"
            raise StvizError(f"{where}: individual {ids[n]} frame {f + frame0}: {what}")

    def with_(self, **changes) -> "Motion":
        """A new Motion with `changes` (field=value) and the other fields as here
        (checked like any new Motion).  `positions` (dense) replaces the runs;
        `xy` alone new samples in the same runs; `starts`, `offsets`, `xy`,
        `n_frames` new runs.  Changing the individuals without giving `clip`
        drops the clip names when their count no longer fits."""
        known = {"positions", "ids", "fps", "frame0", "source", "meta", "clip", "starts",
                 "offsets", "xy", "n_frames"}
        bad = sorted(set(changes) - known)
        if bad:
            raise TypeError(f"with_: unknown field(s) {', '.join(bad)}")
        if "positions" in changes and {"starts", "offsets", "xy", "n_frames"} & set(changes):
            raise TypeError("with_: positions or runs, not both")
        ids = changes.get("ids", self.ids)
        where = changes.get("source", self.source) or "motion"
        check = "ids" in changes
        if "positions" in changes:
            p = np.asarray(changes["positions"], float)
            if p.ndim != 3 or p.shape[2] != 2:
                raise StvizError(f"{where}: positions must be shaped (F, N, 2), got {p.shape}")
            if len(ids) != p.shape[1]:
                raise StvizError(f"{where}: {len(ids)} ids for {p.shape[1]} individuals")
            starts, offsets, xy = runs_of(p)
            F, check = p.shape[0], True
        elif {"starts", "offsets", "xy", "n_frames"} & set(changes):
            starts = np.asarray(changes.get("starts", self.starts), np.int64)
            offsets = np.asarray(changes.get("offsets", self.offsets), np.int64)
            xy = np.asarray(changes.get("xy", self.xy), float)
            F = int(changes.get("n_frames", self.n_frames))
            if xy.shape != (offsets[-1], 2) or len(offsets) != len(starts) + 1:
                raise StvizError(f"{where}: samples shaped {xy.shape} for runs of "
                                 f"{int(offsets[-1])} samples")
            ends = starts + np.diff(offsets)
            if (starts < 0).any() or (ends > F).any():
                raise StvizError(f"{where}: runs outside the {F} frames")
            starts, offsets, xy = _trimmed(starts, offsets, xy)
            check = True
        else:
            starts, offsets, xy, F = self.starts, self.offsets, self.xy, self.n_frames
        clip = changes.get("clip", self.clip)
        if "clip" not in changes and clip is not None and len(starts) != len(clip):
            clip = None
        meta = changes.get("meta", self.meta)
        out = object.__new__(type(self))
        out._set(ids, changes.get("fps", self.fps), changes.get("frame0", self.frame0),
                 changes.get("source", self.source), meta, clip, starts, offsets, xy, F, check)
        return out

    # -- shape -----------------------------------------------------------
    @property
    def n_individuals(self) -> int:
        """N, the number of individuals (`n_agents` is the older name)."""
        return len(self.starts)

    @property
    def n_agents(self) -> int:
        return len(self.starts)

    @property
    def lengths(self) -> np.ndarray:
        """(N,) frames in each individual's run (0: absent throughout)."""
        return np.diff(self.offsets)

    @property
    def n_samples(self) -> int:
        return int(self.offsets[-1])

    @property
    def nbytes(self) -> int:
        """Bytes of the stored runs (starts, offsets, samples)."""
        return self.starts.nbytes + self.offsets.nbytes + self.xy.nbytes

    def run(self, n: int):
        """(first frame, (L, 2) read-only samples) of individual n (position on the N axis)."""
        return int(self.starts[n]), self.xy[self.offsets[n]:self.offsets[n + 1]]

    def run_index(self):
        """(S,) individual and (S,) frame of every sample in xy."""
        return _run_index(self.starts, self.offsets)

    def samples_by_frame(self):
        """Every position present, by frame then N order: (frame (K,), individual
        (K,), (K, 2) xy) -- what a writer of rows needs, without a dense table."""
        n, f = self.run_index()
        order = self.sample_order(n, f)
        return f[order], n[order], self.xy[order]

    def sample_order(self, n=None, f=None) -> np.ndarray:
        """(K,) indices into xy of every position present, by frame then N order
        (`samples_by_frame`'s order; n, f: `run_index()` if already at hand)."""
        if n is None:
            n, f = self.run_index()
        here = np.nonzero(~np.isnan(self.xy[:, 0]))[0]
        return here[np.lexsort((n[here], f[here]))]

    def at(self, frames, individuals) -> np.ndarray:
        """(..., 2) positions of `individuals` (N-axis positions) at `frames` (row
        indices), broadcast; NaN where absent or outside the motion."""
        f, n = np.broadcast_arrays(np.asarray(frames, np.int64), np.asarray(individuals, np.int64))
        ok = (n >= 0) & (n < self.n_agents)
        nn = np.where(ok, n, 0)
        s = self.starts[nn] if self.n_agents else np.zeros_like(nn)
        ok &= (f >= s) & (f < s + (self.lengths[nn] if self.n_agents else 0))
        out = np.full(f.shape + (2,), np.nan)
        if ok.any():
            out[ok] = self.xy[self.offsets[nn[ok]] + f[ok] - s[ok]]
        return out

    @property
    def positions(self) -> np.ndarray:
        """(F, N, 2) float, NaN where absent, built from the runs on demand
        (read-only; memory F x N: for small scenes)."""
        P = self._cache.get("positions")
        if P is None:
            P = self._cache["positions"] = _frozen(dense_of(self.n_frames, self.starts,
                                                            self.offsets, self.xy))
        return P

    @property
    def present(self) -> np.ndarray:
        """(F, N) bool: individual n has a position at frame f (dense; small scenes)."""
        out = np.zeros((self.n_frames, self.n_agents), bool)
        n, f = self.run_index()
        out[f, n] = ~np.isnan(self.xy[:, 0])
        return out

    @property
    def times(self) -> np.ndarray:
        """(F,) seconds from the clip's first frame."""
        return np.arange(self.n_frames) / self.fps

    def index_of(self, agent) -> int:
        """Position of individual `agent` on the N axis (ids compare as read, or as str)."""
        exact = self._cache.get("index")
        if exact is None:
            exact, text = {}, {}
            for i, a in enumerate(self.ids):
                exact.setdefault(a, i)
                text.setdefault(str(a), i)
            self._cache["index"], self._cache["text"] = exact, text
        try:
            i = exact.get(agent)
        except TypeError:                     # unhashable: compare as text
            i = None
        if i is not None:
            return i
        i = self._cache["text"].get(str(agent))
        if i is not None:
            return i
        raise StvizError(f"{self.source or 'motion'}: no individual with id {agent!r}")

    # -- helpers a user needs on real data --------------------------------
    def _runs_of(self, idx, lo=0, hi=None):
        """Runs of the individuals `idx` (positions on the N axis) within frames
        [lo, hi), frames counted from lo: (starts, offsets, xy)."""
        idx = np.asarray(idx, np.int64).reshape(-1)
        hi = self.n_frames if hi is None else hi
        s, L = self.starts[idx], self.lengths[idx]
        a = np.clip(s, lo, hi)
        b = np.clip(s + L, lo, hi)
        new_len = np.maximum(b - a, 0)
        off = np.zeros(len(idx) + 1, np.int64)
        np.cumsum(new_len, out=off[1:])
        src = np.arange(off[-1], dtype=np.int64) + np.repeat(self.offsets[idx] + (a - s) - off[:-1], new_len)
        return _trimmed(a - lo, off, self.xy[src])

    def window(self, start: int, stop: int, drop_absent: bool = True) -> "Motion":
        """Frames [start, stop) (row indices); individuals absent throughout are
        dropped (drop_absent=False keeps every individual, as the N axis was)."""
        if not (0 <= start < stop <= self.n_frames):
            raise StvizError(
                f"{self.source or 'motion'}: frame window [{start}, {stop}) outside 0..{self.n_frames}")
        starts, offsets, xy = self._runs_of(np.arange(self.n_agents), start, stop)
        keep = np.diff(offsets) > 0 if drop_absent else np.ones(self.n_agents, bool)
        k = np.nonzero(keep)[0]
        o = np.zeros(len(k) + 1, np.int64)
        np.cumsum(np.diff(offsets)[k], out=o[1:])
        return self.with_(starts=starts[k], offsets=o, xy=xy, n_frames=stop - start,
                          ids=[a for a, kk in zip(self.ids, keep) if kk],
                          frame0=self.frame0 + start, clip=self._clip_at(keep))

    def present_throughout(self) -> "Motion":
        """Only the individuals present in every frame."""
        n, _ = self.run_index()
        gaps = np.bincount(n, weights=np.isnan(self.xy[:, 0]), minlength=self.n_agents)
        keep = (self.lengths == self.n_frames) & (gaps == 0)
        return self.select([a for a, k in zip(self.ids, keep) if k])

    def select(self, agents) -> "Motion":
        """The individuals `agents`, in that order."""
        idx = [self.index_of(a) for a in agents]
        starts, offsets, xy = self._runs_of(idx)
        return self.with_(starts=starts, offsets=offsets, xy=xy, ids=[self.ids[i] for i in idx],
                          clip=self._clip_at(idx))

    def _clip_at(self, index):
        """Clip names of the individuals `index` (bool mask or positions), or None."""
        return None if self.clip is None else tuple(np.asarray(self.clip, dtype=object)[index])

    def copy(self) -> "Motion":
        """The same motion with its own (read-only) sample arrays."""
        return self.with_(starts=self.starts.copy(), offsets=self.offsets.copy(), xy=self.xy.copy())

    def __repr__(self):
        return (f"Motion(N={self.n_agents}, frames={self.n_frames}, samples={self.n_samples}, "
                f"fps={self.fps:g}, frame0={self.frame0}, source={self.source!r})")
