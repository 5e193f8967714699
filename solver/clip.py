"""Paper §3: a clip, a group motion placed on the shared timeline.

A clip is a Motion in its own local coordinates plus where it plays: a start
frame on the shared timeline and a rigid 2D transform
x -> e^{i angle} x + translation  (points are complex numbers, as in
features.py).  Clips are immutable; solver.compose places several on a
Timeline and operates on them.

>>> from solver.dev.synth import two_rows
>>> c = Clip(two_rows(), "walk", start=10)
>>> (c.start, c.stop - c.start == c.motion.n_frames)
(10, True)
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .errors import StvizError
from .motion import Motion, as_complex, as_xy
from .validate import check_int, check_number, check_point


def check_angle(value, what) -> float:
    """An angle in radians."""
    return check_number(value, f"{what} (radians)")


# -- clips -----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Clip:
    """A group motion placed on the shared timeline (§3).

    motion      : Motion in the clip's local coordinates (metres).
    name        : unique within a Timeline; operations refer to clips by name.
    start       : timeline frame of the motion's row 0.
    translation : complex (or pair) and angle (radians, counter-clockwise): the
                  rigid transform local -> world,  x -> e^{i angle} x + translation.
    """
    motion: Motion
    name: str
    start: int = 0
    translation: complex = 0j
    angle: float = 0.0

    def __post_init__(self):
        if not isinstance(self.motion, Motion):
            raise StvizError(f"clip {self.name!r}: needs a Motion, got {type(self.motion).__name__}")
        if not isinstance(self.name, str) or not self.name:
            raise StvizError(f"a clip name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "start", check_int(self.start, f"clip {self.name!r}: start"))
        object.__setattr__(self, "translation", check_point(self.translation, f"clip {self.name!r}: translation"))
        object.__setattr__(self, "angle", check_angle(self.angle, f"clip {self.name!r}: angle"))

    # -- where it plays ------------------------------------------------------
    @property
    def stop(self) -> int:
        """One past the last timeline frame."""
        return self.start + self.motion.n_frames

    @property
    def rotation(self) -> complex:
        return complex(np.exp(1j * self.angle))

    def to_world(self, z: np.ndarray) -> np.ndarray:
        """Local complex positions -> world (exact when the transform is the identity)."""
        if self.angle == 0.0 and self.translation == 0:
            return np.array(z, dtype=complex)
        return self.rotation * z + self.translation

    def to_local(self, z: np.ndarray) -> np.ndarray:
        if self.angle == 0.0 and self.translation == 0:
            return np.array(z, dtype=complex)
        return (z - self.translation) * np.conj(self.rotation)

    def placed(self) -> Motion:
        """The motion in world coordinates (same ids, frames and fps)."""
        m = self.motion
        return m.with_(xy=as_xy(self.to_world(as_complex(m.xy))))

    # -- new clips ---------------------------------------------------------------
    def replace(self, **changes) -> "Clip":
        return dataclasses.replace(self, **changes)

    def duplicate(self, name: str | None = None) -> "Clip":
        """A copy (own positions array) with the same placement; name default '<name>.copy'."""
        return self.replace(motion=self.motion.copy(), name=name or f"{self.name}.copy")

    def moved(self, by=(0.0, 0.0), rotate: float = 0.0, about=None, shift: int = 0) -> "Clip":
        """Rotate the placed clip by `rotate` radians about the world point `about`
        (default: the centroid of all its placed positions), then translate it by
        `by` and move it `shift` frames later on the timeline."""
        d = check_point(by, f"clip {self.name!r}: move")
        th = check_angle(rotate, f"clip {self.name!r}: rotate")
        if about is None:
            c = complex(np.nanmean(self.to_world(as_complex(self.motion.xy))))   # the samples
        else:
            c = check_point(about, f"clip {self.name!r}: rotation centre")
        r = np.exp(1j * th)
        # e^{i th}(R x + t - c) + c + d
        t = r * (self.translation - c) + c + d
        return self.replace(angle=self.angle + th, translation=complex(t),
                            start=self.start + check_int(shift, f"clip {self.name!r}: shift"))

    def with_placed_runs(self, starts, offsets, xy) -> "Clip":
        """The same placement with new world positions given as runs (on this
        clip's frames: `Motion.from_runs`'s starts, offsets and (S, 2) samples)."""
        m = self.motion
        return self.replace(motion=m.with_(starts=starts, offsets=offsets,
                                           xy=as_xy(self.to_local(as_complex(xy)))))

    def with_placed(self, positions: np.ndarray) -> "Clip":
        """The same placement with new world positions (F, N, 2), e.g. an edit's result."""
        P = np.asarray(positions, float)
        shape = (self.motion.n_frames, self.motion.n_agents, 2)      # without building it
        if P.shape != shape:
            raise StvizError(f"clip {self.name!r}: positions must be shaped {shape}, got {P.shape}")
        m = self.motion
        return self.replace(motion=m.with_(positions=as_xy(self.to_local(as_complex(P)))))

    def __repr__(self):
        return (f"Clip({self.name!r}, frames {self.start}..{self.stop - 1}, N={self.motion.n_agents}, "
                f"translation=({self.translation.real:g}, {self.translation.imag:g}), angle={self.angle:g})")
