"""stviz/spacetime/axes.py: the axes' ticks are round numbers covering the
data (x, y in metres, time in seconds); the flat axes of the views from above
lie in the moment's plane; the legend keys what is drawn."""
from __future__ import annotations

import math

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from spacetime_common import builder, graph  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


def _round_multiple(v, step):
    return abs(v / step - round(v / step)) < 1e-6


def _is_round(step):
    m = step / 10 ** math.floor(math.log10(step))
    return any(abs(m - k) < 1e-9 for k in (1, 2, 5, 10))


@pytest.mark.parametrize("kind", ["two_rows", "march"])
def test_axes_box_has_round_ends_and_covers_the_data(kind):
    g = graph(kind)
    pl, b = builder(g)
    ax0, ax1, ay0, ay1, az0, az1 = b._axes_bounds
    x0, x1, y0, y1, z0, z1 = b.bounds
    assert ax0 <= x0 + 1e-9 and ax1 >= x1 - 1e-9 and ay0 <= y0 + 1e-9 and ay1 >= y1 - 1e-9
    assert az0 <= z0 + 1e-9 and az1 >= z1 - 1e-9
    axes = b.actors["axes"]
    labels = {"x": axes.GetAxisLabels(0), "y": axes.GetAxisLabels(1), "t": axes.GetAxisLabels(2)}
    for name, arr in labels.items():
        vals = np.array([float(arr.GetValue(k)) for k in range(arr.GetNumberOfValues())])
        assert len(vals) >= 2, name
        steps = np.diff(vals)
        assert np.allclose(steps, steps[0]) and _is_round(steps[0]), (name, vals)
        assert all(_round_multiple(v, steps[0]) for v in vals), (name, vals)
    t = np.array([float(labels["t"].GetValue(k)) for k in range(labels["t"].GetNumberOfValues())])
    assert t[0] <= g.times[0] + 1e-9 and t[-1] >= g.times[-1] - 1e-9   # the time axis is in seconds
    assert t[-1] - t[0] < 3 * (g.times[-1] - g.times[0]) + 1.0
    pl.close()


def test_flat_axes_ticks_are_round_and_inside_the_ground():
    pl, b = builder(graph("march"))
    b.camera("plan")
    lab = b.meshes["flat_labels"]
    text, where = list(lab["text"]), np.asarray(lab.points)
    x0, x1, y0, y1 = b.ground
    numeric = [k for k, t in enumerate(text) if t.replace(".", "").replace("-", "").isdigit()]
    xs = [k for k in numeric if where[k, 1] < y0 and x0 <= where[k, 0] <= x1]      # under the ground
    ys = [k for k in numeric if where[k, 0] < x0 and y0 <= where[k, 1] <= y1]      # left of it
    assert len(xs) >= 2 and len(ys) >= 1 and len(xs) + len(ys) == len(numeric)
    step = np.diff([float(text[k]) for k in xs])
    assert np.allclose(step, step[0]) and _is_round(step[0])   # one round step for x and y
    for group, axis in ((xs, 0), (ys, 1)):
        vals = np.array([float(text[k]) for k in group])
        assert np.all(np.diff(vals) > 0) and np.allclose(np.diff(vals), step[0])
        assert all(_round_multiple(v, step[0]) for v in vals)
        lo, hi = (x0, x1) if axis == 0 else (y0, y1)
        assert vals.min() >= lo - 1e-9 and vals.max() <= hi + 1e-9
        assert np.allclose(where[group, axis], vals)           # each label at its world position
    assert "x (m)" in text and "y (m)" in text
    bar = [t for t in text if t.endswith(" m") and t[0].isdigit()][0]
    length = float(bar[:-2])
    assert _is_round(length) and length <= 0.3 * (x1 - x0) + 1e-9
    # the flat axes lie in the plane of the moment, and follow it
    assert np.allclose(b.meshes["flat_axes"].points[:, 2], b.z_of(b.time), atol=0.01 * b.spacing)
    b.set_time_continuous(float(b.graph.times[-1]))
    assert np.allclose(b.meshes["flat_axes"].points[:, 2], b.z_of(b.time), atol=0.01 * b.spacing)
    pl.close()


def test_legend_keys_the_view_and_a_thumbnail_has_none():
    pl, b = builder(graph())
    assert b.legend_box is not None and "legend" in b.actors
    x0, y0, x1, y1 = b.legend_box
    assert 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1
    pl.close()
    pl, b = builder(graph(), size=(320, 240))
    assert b.legend_box is None and "legend" not in b.actors
    pl.close()
    pl, b = builder(graph(), axes=False, legend=False)
    assert "axes" not in b.actors and "legend" not in b.actors and "flat_axes" not in b.meshes
    pl.close()
