"""Real-structured crowds: the bundled ETH/UCY scenes repeated in time, rotated.

Real tracked crowds are not like a marching formation: people come and go all
the time (short and long trajectories, many connected pieces), some stand
still, and the density changes over the scene.  Benchmarks and tests of the
large-graph path build their graphs from the bundled real data (students003:
434 people in 541 frames, zara01: 148 people in 901 frames, both 2.5 fps) laid
end to end in time, each copy rotated about its own centre by a different
angle and overlapping the previous copy by `overlap` of its length, so that
the planes where two copies meet hold two crowds at once.

>>> m = real_structured(2)
>>> m.fps, m.n_agents, len(m.ids) == len(set(m.ids))
(2.5, 582, True)
>>> bool(m.present.any(axis=0).all()), bool((m.present.sum(axis=0) < m.n_frames).all())
(True, True)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..motion import Motion

DATA = Path(__file__).resolve().parents[2] / "scenes" / "data"
SOURCES = ("students003.txt", "crowds_zara01.txt")
GOLDEN = 2.399963229728653          # the golden angle: copies never repeat an orientation


def _runs(name: str):
    """(ids, starts, samples) of one bundled file: each individual's first frame
    and its (L, 2) positions."""
    from ..io import read_motion
    m = read_motion(DATA / name)
    o = m.offsets
    keep = [n for n in range(m.n_agents) if o[n + 1] > o[n]]
    return (m.n_frames, m.fps, [m.ids[n] for n in keep], [int(m.starts[n]) for n in keep],
            [m.xy[o[n]:o[n + 1]] for n in keep])


def real_runs(copies: int, overlap: float = 0.25, sources=SOURCES, seed: int = 0):
    """The runs of `copies` rotated copies, alternating between `sources`:
    (n_frames, fps, ids, starts, samples).  ids are "c<copy>:<id>"."""
    loaded = [_runs(s) for s in sources]
    rng = np.random.default_rng(seed)
    ids, starts, samples = [], [], []
    t0, end = 0, 0
    fps = loaded[0][1]
    for k in range(copies):
        F, fps_k, cid, cst, csm = loaded[k % len(loaded)]
        if fps_k != fps:
            raise ValueError("sources must share one frame rate")
        allp = np.concatenate(csm)
        centre = (allp.min(axis=0) + allp.max(axis=0)) / 2
        a = k * GOLDEN
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        shift = rng.uniform(-2.0, 2.0, 2)                  # not quite on top of each other
        for i, s, p in zip(cid, cst, csm):
            ids.append(f"c{k}:{i}")
            starts.append(t0 + s)
            samples.append((p - centre) @ R.T + centre + shift)
        end = max(end, t0 + F)
        t0 += max(1, int(round(F * (1 - overlap))))
    return end, fps, ids, starts, samples


def real_structured(copies: int, overlap: float = 0.25, sources=SOURCES, seed: int = 0) -> Motion:
    """A Motion of `copies` rotated copies of the bundled real scenes (see the module).

    About 9 000 graph vertices per copy at the default sampling (one plane per
    second): 11 copies give about 100k vertices."""
    F, fps, ids, starts, samples = real_runs(copies, overlap, sources, seed)
    return Motion.from_runs(ids, starts, samples, fps, source=f"real-structured x{copies}",
                            n_frames=F)
