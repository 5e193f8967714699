"""Synthetic group motions for tests, benchmarks and the figure cases.

Formations marching along a path: the shapes of the paper's experiments,
made deterministic from a seed.  (Crowd-simulator scenes live in scenes/.)
"""
from __future__ import annotations

import numpy as np

from ..motion import Motion


def _path(kind: str, s: np.ndarray, length: float):
    """Centre line and unit heading at arc-length fractions s in [0, 1]."""
    if kind == "line":
        c = s * length + 0j
        h = np.ones_like(c)
    elif kind == "s":
        x = s * length
        amp = 0.15 * length
        c = x + 1j * amp * np.sin(2 * np.pi * s)
        dc = 1 + 1j * amp * 2 * np.pi / length * np.cos(2 * np.pi * s)
        h = dc / np.abs(dc)
    elif kind == "arc":
        r = length / np.pi
        a = np.pi * s
        c = r * (1 - np.exp(1j * a)) * 1j
        h = np.exp(1j * a)
    else:
        raise ValueError(kind)
    return c, h


def marching_group(n_agents: int, n_frames: int, fps: float = 30.0, spacing: float = 1.0,
                   speed: float = 1.3, path: str = "line", columns: int | None = None,
                   jitter: float = 0.0, seed: int = 0, origin=(0.0, 0.0)) -> Motion:
    """A grid formation of `n_agents` walking along `path` ('line', 's', 'arc').

    Each individual keeps its offset in the formation's moving frame (so the
    formation turns with the path), plus smooth per-person sway of amplitude
    `jitter` metres.  Returns a Motion with ids 0..n-1.
    """
    rng = np.random.default_rng(seed)
    cols = columns or int(np.ceil(np.sqrt(n_agents)))
    k = np.arange(n_agents)
    row, col = k // cols, k % cols
    offs = (-(row - row.mean()) * spacing) + 1j * ((col - (cols - 1) / 2) * spacing)
    t = np.arange(n_frames) / fps
    length = speed * t[-1] if n_frames > 1 else 1.0
    s = t / t[-1] if n_frames > 1 else np.zeros(1)
    c, h = _path(path, s, max(length, 1e-9))
    z = c[:, None] + h[:, None] * offs[None, :]
    if jitter:
        ph = rng.uniform(0, 2 * np.pi, (2, n_agents))
        fr = rng.uniform(0.1, 0.3, (2, n_agents))
        z = z + jitter * (np.sin(2 * np.pi * fr[0] * t[:, None] + ph[0])
                          + 1j * np.sin(2 * np.pi * fr[1] * t[:, None] + ph[1]))
    z = z + complex(*origin)
    P = np.stack([z.real, z.imag], axis=2)
    return Motion(P, list(range(n_agents)), fps)


def two_rows(n_frames: int = 91, fps: float = 30.0, speed: float = 1.3, spacing: float = 1.0) -> Motion:
    """Fig. 3: five individuals marching in two rows (3 in front, 2 behind)."""
    offs = np.array([0 + 1j, 0 + 0j, 0 - 1j, -1 + 0.5j, -1 - 0.5j]) * spacing
    t = np.arange(n_frames) / fps
    z = (speed * t)[:, None] + offs[None, :]
    return Motion(np.stack([z.real, z.imag], axis=2), list(range(5)), fps)
