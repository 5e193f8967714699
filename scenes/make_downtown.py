#!/usr/bin/env python
"""Write scenes/downtown.toml: the paper's town example (§7, Fig. 13).

About 348 individuals in 15 groups over 900 frames (30 s at 30 fps),
composed from 19 clips of 5 to 50 individuals and 10 to 30 s cut from the
battlefield motion (scenes/motions/battlefield.csv.xz), placed on the
streets of a town of building blocks, 4 pairs merged into larger groups, a
few groups bent along their street, and a collision pass at the end.

    python scenes/make_downtown.py        # deterministic: same file every run
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from solver.io import atomic_write_text, read_motion  # noqa: E402

SIZES = [50, 40, 30, 25, 25, 20, 20, 20, 15, 15, 15, 12, 12, 10, 10, 8, 8, 7, 6]   # 348 in all
BLOCK, STREET = 30.0, 16.0          # building blocks and the streets between them (m)
GRID = 3                             # 3 x 3 blocks
FRAMES = 900


def blocks():
    pitch = BLOCK + STREET
    out = []
    for i in range(GRID):
        for j in range(GRID):
            cx, cy = i * pitch, j * pitch
            h = BLOCK / 2
            out.append([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]])
    return out


def main():
    rng = np.random.default_rng(20081113)
    m = read_motion(HERE / "motions" / "battlefield.csv.xz", fps=30)
    P = m.positions[..., 0] + 1j * m.positions[..., 1]
    pitch = BLOCK + STREET
    streets = [("x", (k + 0.5) * pitch) for k in range(GRID - 1)] + \
              [("y", (k + 0.5) * pitch) for k in range(GRID - 1)]
    lines = ['# The town example (paper §7, Fig. 13), written by scenes/make_downtown.py.',
             '# 19 clips cut from the battlefield motion, placed on the streets of a',
             '# 3 x 3 block town, 4 pairs merged (15 groups), a few groups bent along',
             '# their street, then a collision pass.', '',
             '[scene]', 'name = "downtown"', 'figure = "Fig. 13"',
             'claim = "A large crowd in a town is authored from a few short clips, cut, placed, merged '
             'and bent along the streets, then made collision-free (§7)."', 'sample_every = 30', 'threshold = 0.4', '']
    # the straight first 30 s of the battlefield corridor, where the stream is compact
    straight = [(0, 900), (0, 900)]
    names, starts = [], []
    entries = [(axis, pos, fwd) for axis, pos in streets for fwd in (True, False)]
    for k, n in enumerate(SIZES):
        # clips enter the town at the ends of its streets, 10 s apart at one entry,
        # so no clip appears on top of another group
        axis, pos, forward = entries[k % len(entries)]
        start = (k // len(entries)) * 300
        length = int(rng.integers(300, FRAMES - start + 1) // 30 * 30)
        lo, hi = straight[k % 2]
        lo = min(lo, m.n_frames - length)
        w0 = int(rng.integers(lo, max(lo + 1, min(hi, m.n_frames) - length + 1)))
        agents = sorted(rng.choice(m.ids, size=n, replace=False).tolist())
        cols = [m.index_of(a) for a in agents]
        z0 = P[w0, cols]
        heading = np.angle(np.nanmean(P[w0 + 60, cols]) - np.nanmean(z0))
        want = (0.0 if forward else np.pi) if axis == "x" else (np.pi / 2 if forward else -np.pi / 2)
        angle = float(np.angle(np.exp(1j * (want - heading))))
        edge = BLOCK / 2 + 6.0
        along = -edge if forward else pitch * (GRID - 1) + edge
        target = complex(along, pos) if axis == "x" else complex(pos, along)
        # the clip's first-frame centroid goes to the street's entry; it walks in
        c = np.nanmean(z0) * np.exp(1j * angle)
        t = target - c
        name = f"c{k + 1:02d}"
        names.append(name)
        starts.append(start)
        lines += ['[[clips]]', f'name = "{name}"', 'source = "motions/battlefield.csv.xz"', 'fps = 30',
                  f'window = [{w0}, {w0 + length}]', f'agents = {agents}', f'start = {start}',
                  f'translation = [{t.real:.3f}, {t.imag:.3f}]', f'angle = {angle:.6f}', '']
    for b in blocks():
        lines += ['[[obstacles]]', 'type = "polygon"', f'points = {b}', '']
    lines += ['[solver]', 'alpha = 1.0', 'beta = 1.0', '']
    for a, b in ((0, 5), (2, 9), (4, 11), (6, 13)):
        lines += ['[[compose]]', 'op = "merge"', f'clips = ["{names[a]}", "{names[b]}"]', '']
    for k in (14, 15, 16):
        # a group bent along its street: its first plane held, the plane 9 s
        # later moved (frames are timeline frames: the clip starts at starts[k])
        lines += ['[[constraints]]', 'op = "pin"', f'clip = "{names[k]}"', 'agent = "all"',
                  f'frame = {starts[k]}', '',
                  '[[constraints]]', 'op = "drag"', f'clip = "{names[k]}"', 'agent = "all"',
                  f'frame = {starts[k] + 270}',
                  f'by = [{rng.uniform(-3, 3):.2f}, {rng.uniform(-3, 3):.2f}]', '']
    lines += ['[[post]]', 'op = "collisions"', 'sample_every = 5', 'max_seconds = 60.0', '']
    atomic_write_text(HERE / "downtown.toml", "\n".join(lines))
    print(f"wrote {HERE / 'downtown.toml'}: {len(SIZES)} clips, {sum(SIZES)} individuals")


if __name__ == "__main__":
    main()
