"""Small space-time scenes for the tests of stviz/spacetime/* (off-screen)."""
from __future__ import annotations

import numpy as np
import pyvista as pv

from solver.dev.synth import marching_group, two_rows
from solver.graph import MotionGraph
from stviz.spacetime import DrawOptions, SpaceTimeBuilder


def graph(kind="two_rows"):
    """two_rows: 5 individuals, 61 frames at 30 fps, a plane every 10 frames (7 planes);
    march: 6 individuals along an s-curve, 61 frames at 10 fps."""
    if kind == "two_rows":
        return MotionGraph(two_rows(61, fps=30.0), sample_every=10)
    return MotionGraph(marching_group(6, 61, fps=10.0, path="s", spacing=2.0), sample_every=10)


def gap_graph():
    """two_rows where individual 1 leaves after frame 24 (present in planes 0-2 only)."""
    from solver.motion import Motion
    m = two_rows(61, fps=30.0)
    P = np.array(m.positions, float)
    P[25:, 1] = np.nan
    return MotionGraph(Motion(P, list(m.ids), m.fps), sample_every=10)


def builder(g=None, size=(640, 480), **options):
    g = graph() if g is None else g
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    b = SpaceTimeBuilder(pl, g, options=DrawOptions(**options))
    return pl, b


def present(g, s):
    """Vertices of plane s (individuals present there)."""
    row = np.asarray(g.vid[s])
    return row[row >= 0]
