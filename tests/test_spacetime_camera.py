"""stviz/spacetime/camera.py: each preset looks where its docstring says
(iso: perspective from a corner, top/side/slice/plan: orthographic; top,
slice and plan down the time axis), and fit() frames the shown box inside
the window's free part."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import StvizError  # noqa: E402
from spacetime_common import builder, graph  # noqa: E402
from stviz.spacetime.options import TOP_RESERVED  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


def _view(b):
    cam = b.plotter.renderer.GetActiveCamera()
    d = np.array(cam.GetFocalPoint()) - np.array(cam.GetPosition())
    return d / np.linalg.norm(d), np.array(cam.GetViewUp()), bool(cam.GetParallelProjection()), cam


@pytest.mark.parametrize("preset,direction,parallel", [
    ("top", (0, 0, -1), True), ("slice", (0, 0, -1), True), ("plan", (0, 0, -1), True),
    ("side", (0, 1, 0), True)])
def test_orthographic_presets_look_along_their_axis(preset, direction, parallel):
    pl, b = builder(graph("march"))
    b.camera(preset)
    d, up, par, _ = _view(b)
    assert b.preset == preset
    assert np.allclose(d, direction, atol=1e-9)
    assert par is parallel
    assert abs(np.dot(up, d)) < 1e-9                          # a proper up vector
    if preset in ("top", "slice", "plan"):
        assert np.allclose(up, (0, 1, 0))                     # north up: y grows upwards on screen
    else:
        assert np.allclose(up, (0, 0, 1))                     # time grows upwards
    pl.close()


def test_iso_is_a_perspective_from_above_a_corner():
    pl, b = builder(graph("march"))
    b.camera("top")
    b.camera("iso")
    d, up, par, _ = _view(b)
    assert not par
    assert d[2] < 0 and abs(d[0]) > 0 and abs(d[1]) > 0        # looks down, obliquely
    pl.close()


def test_plan_and_slice_focus_on_the_moment():
    g = graph("march")
    pl, b = builder(g)
    b.set_time_continuous(float(g.times[2]) + 0.3)
    b.camera("plan")
    assert _view(b)[3].GetFocalPoint()[2] == pytest.approx(b.z_of(b.time))
    b.camera("slice")
    assert _view(b)[3].GetFocalPoint()[2] == pytest.approx(b.sample_z[b.sample])
    assert b._slab == b.sample                                # the slice shows its plane alone
    b.camera("iso")
    assert b._slab is None
    pl.close()


def _free(b, right_reserved):
    """The free part of the window in normalised device coordinates (as fit() means it)."""
    W, H = b.plotter.window_size
    mx, my = b._margins()
    return (2.0 * mx / W - 1.0, 2.0 * (my + getattr(b, "bottom_px", 0)) / H - 1.0,
            2.0 * ((1.0 - right_reserved) * W - mx) / W - 1.0, 1.0 - 2.0 * TOP_RESERVED - 2.0 * 10 / H)


def _framed(box, free, eps=2e-3):
    """`box` lies inside `free`, fills it in one direction and is centred in the other."""
    fx0, fy0, fx1, fy1 = free
    x0, y0, x1, y1 = box
    inside = fx0 - eps <= x0 < x1 <= fx1 + eps and fy0 - eps <= y0 < y1 <= fy1 + eps
    wide = (x1 - x0) / (fx1 - fx0) > 0.99
    tall = (y1 - y0) / (fy1 - fy0) > 0.99
    centred = (abs((y0 + y1) - (fy0 + fy1)) / 2 < 1e-2) if wide else \
        (abs((x0 + x1) - (fx0 + fx1)) / 2 < 1e-2)
    return inside and (wide or tall) and centred


@pytest.mark.parametrize("size", [(800, 600), (1200, 500), (500, 900)])
@pytest.mark.parametrize("preset", ["iso", "top", "side", "slice", "plan"])
def test_fit_frames_the_shown_box_inside_the_free_window(preset, size):
    pl, b = builder(graph("march"), size=size)
    b.camera(preset)
    legend = 0.0 if b.legend_box is None else 1.0 - b.legend_box[0]
    if preset in ("slice", "plan"):
        assert _framed(b._ndc_box(b._fit_box()), _free(b, legend))
    else:
        # the data, or the axes' box left of the legend when their labels would run under it
        assert _framed(b._ndc_box(b.bounds), _free(b, 0.0)) or \
            _framed(b._ndc_box(b._axes_bounds), _free(b, legend))
    pl.close()


@pytest.mark.parametrize("preset", ["iso", "top", "plan"])
def test_fit_is_a_fixed_point(preset):
    pl, b = builder(graph("march"), size=(800, 600))
    b.camera(preset)
    cam = pl.renderer.GetActiveCamera()
    state = lambda: np.r_[cam.GetParallelScale(), cam.GetWindowCenter(), cam.GetViewAngle(), cam.GetPosition()]
    before = state()
    b.fit()
    assert np.allclose(state(), before, rtol=1e-5, atol=1e-6)
    pl.close()


def test_an_unknown_preset_is_refused_and_changes_nothing():
    pl, b = builder(graph())
    b.camera("top")
    with pytest.raises(StvizError) as e:
        b.camera("fisheye")
    assert "fisheye" in str(e.value)
    assert b.preset == "top" and _view(b)[2]
    pl.close()
