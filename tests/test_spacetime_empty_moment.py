"""A moment where nobody is present (people come and go: a plane between two
groups is empty) is drawn with no glyphs, in the space-time and the plan
presets, instead of failing in pyvista ('Empty arrays are not allowed'):
the review of a long real-structured crowd hit it at its middle plane."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from spacetime_common import builder  # noqa: E402

from solver.graph import MotionGraph  # noqa: E402
from solver.motion import Motion  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


def one_then_another():
    """Individual a walks frames 0..20, b frames 40..60: the plane at frame 30 is empty."""
    t = np.arange(21) / 10
    a = np.c_[t, np.zeros_like(t)]
    return MotionGraph(Motion.from_runs(["a", "b"], [0, 40], [a, a + (0, 2)], 10.0, n_frames=61),
                       sample_every=10)


@pytest.mark.parametrize("preset", ["iso", "plan"])
def test_an_empty_middle_plane_draws_no_glyphs_and_the_next_moment_does(preset):
    g = one_then_another()
    assert g.T == 7 and len(g.plane(3)) == 0
    pl, b = builder(g)                       # the middle plane first: it used to fail here
    assert b.sample == 3 and b.meshes["glyph_points"].n_points == 0
    b.camera(preset)
    b.set_time(float(g.times[3]))
    assert b.meshes["glyph_points"].n_points == 0
    b.set_time(float(g.times[5]))
    assert b.meshes["glyph_points"].n_points == 1
    np.testing.assert_allclose(b.meshes["glyph_points"].points[0, :2], [1.0, 2.0])
    b.set_time_continuous(float(g.times[3]) + 0.1)
    assert b.meshes["glyph_points"].n_points == 0
    pl.close()
