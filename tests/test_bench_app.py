"""stviz/bench_app.py: the window and session costs bench (issue 17)."""
import numpy as np
import pytest

from solver import MotionGraph
from solver.dev.synth import marching_group
from solver.errors import InternalError
from stviz import bench_app


def test_largest_planes_are_the_fullest_planes_first():
    m = marching_group(6, 91)
    P = np.array(m.positions)
    P[:30, :3] = np.nan                          # the first planes hold 3 of 6 people
    P[60:, 5] = np.nan                           # the last ones 5
    g = MotionGraph(m.with_(positions=P))
    count = (g.vid >= 0).sum(1)
    got = bench_app._largest_planes(g, 2)
    rest = [s for s in range(g.T) if s not in got]
    assert len(got) == 2 and min(count[got]) >= max(count[rest])
    assert got[0] == int(np.argmax(count))       # the fullest first
    assert count[got[1]] == 5 and got[1] == 2    # of the tied planes, the earliest


def test_an_unknown_crowd_is_refused_by_name():
    with pytest.raises(InternalError, match="nowhere"):
        bench_app._crowd("nowhere")
