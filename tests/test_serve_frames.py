"""stviz/serve/frames.py: a drag frame drawn from kept still layers and the
moving parts equals the plain render where they do not overlap; the still
parts stay hidden during the drag and come back (with the point sizes) after."""
import io

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from stviz.backend import check_backend
from stviz.serve import frames as F


@pytest.fixture
def scene():
    check_backend(interactive=False)
    pl = pv.Plotter(off_screen=True, window_size=[200, 160])
    pl.disable_anti_aliasing()
    pl.set_background("black")
    still = pl.add_mesh(pv.Box(bounds=(-3, -2, -1, 1, -1, 1)), color="red")          # left
    label = pl.add_text("label", position="upper_left", font_size=10, color="white")
    cloud = pv.PolyData(np.array([[2.0, 0.0, 0.0], [2.5, 0.5, 0.0]]))
    moving = pl.add_mesh(cloud, color="yellow", point_size=9, render_points_as_spheres=False)
    pl.camera_position = [(0, 0, 12), (0, 0, 0), (0, 1, 0)]
    pl.render()
    yield pl, still, label, moving, cloud
    pl.close()


def plain(pl):
    pl.render_window.Render()
    return F.grab(pl.render_window)


def test_a_drag_frame_equals_the_plain_render_and_follows_the_moving_part(scene):
    pl, still, label, moving, cloud = scene
    want = plain(pl)
    fr = F.DragFrames(pl.render_window, lambda: ([still], [label]))
    got = fr.frame()
    assert got.shape == want.shape == (160, 200)
    assert np.array_equal(got, want)
    assert not still.GetVisibility() and not label.GetVisibility()     # hidden for the drag
    cloud.points = cloud.points + np.array([0.0, -1.5, 0.0])              # the crowd follows
    got2 = fr.frame()
    assert not np.array_equal(got2, got)
    fr.reset()
    assert still.GetVisibility() and label.GetVisibility()
    assert np.array_equal(got2, plain(pl))                                # and so does the plain render
    assert fr.frames == 2


def test_the_still_layer_is_kept_and_redrawn_when_the_camera_turns(scene):
    pl, still, label, moving, cloud = scene
    fr = F.DragFrames(pl.render_window, lambda: ([still], [label]))
    fr.frame()
    layers = fr.layers
    fr.frame()
    assert fr.layers is layers                       # kept between moves
    pl.camera.azimuth = 30
    got = fr.frame()
    assert fr.layers is not layers
    fr.reset()
    assert np.array_equal(got, plain(pl))


def test_a_smaller_frame_draws_points_smaller_and_reset_restores_them(scene):
    pl, still, label, moving, cloud = scene
    fr = F.DragFrames(pl.render_window, lambda: ([still], [label]))
    fr.frame(0.5)
    assert moving.GetProperty().GetPointSize() == pytest.approx(4.5)
    fr.reset()
    assert moving.GetProperty().GetPointSize() == pytest.approx(9.0)


def test_the_moving_parts_are_drawn_over_the_still_3d_layer(scene):
    pl, still, label, moving, cloud = scene
    cloud.points = np.array([[-2.5, 0.0, 1.5], [-2.4, 0.2, 1.5]])     # in front of the box
    fr = F.DragFrames(pl.render_window, lambda: ([still], [label]))
    got = F.rgb(fr.frame())
    fr.reset()
    want = F.rgb(plain(pl))
    yellow = (want[..., 0] > 200) & (want[..., 1] > 200) & (want[..., 2] < 80)
    assert yellow.sum() > 20
    assert np.array_equal(got[yellow], want[yellow])    # the moving point over the still box


def test_jpeg_reads_back_close_to_the_frame(scene):
    from PIL import Image
    pl, *_ = scene
    pix = plain(pl)
    for q in (50, 90):
        data = F.jpeg(pix, q)
        back = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=float)
        assert back.shape == (160, 200, 3)
        assert np.abs(back - F.rgb(pix)).mean() < 6.0
    assert len(F.jpeg(pix, 30)) < len(F.jpeg(pix, 90))


def test_jpeg_of_the_grabbed_pixels_is_the_jpeg_of_their_rgb(scene):
    # grab()'s RGBA words are encoded as RGBX (no RGB copy): the same bytes as
    # the JPEG of the (h, w, 3) RGB image; the alpha byte never reaches the file
    pl, *_ = scene
    pix = plain(pl)
    rgb = np.ascontiguousarray(F.rgb(pix))
    assert F.jpeg(pix, 60) == F.jpeg(rgb, 60)
    opaque = pix | np.uint32(0xFF000000) if np.little_endian else pix | np.uint32(0xFF)
    clear = pix & np.uint32(0x00FFFFFF) if np.little_endian else pix & np.uint32(0xFFFFFF00)
    assert F.jpeg(opaque, 60) == F.jpeg(clear, 60)
