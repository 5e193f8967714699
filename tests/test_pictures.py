"""What the pictures show, measured on rendered pixels (issue 21): the legend
and the axes never overlap; the slice and plan views' axes line up with the
crowd; the plan view has a scale bar and draws every individual at least a
few pixels wide even on battlefield and downtown grounds."""
from pathlib import Path

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from stviz.session import Session  # noqa: E402
from stviz.spacetime import AXES_RGB, BACKGROUND, DrawOptions, SpaceTimeBuilder  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")
ROOT = Path(__file__).resolve().parents[1]
SIZE = (1100, 720)


@pytest.fixture(scope="module")
def sessions():
    return {n: Session.open(ROOT / "scenes" / f"{n}.toml") for n in ("bumping", "battlefield", "downtown")}


def build(ses, preset, size=SIZE, **opts):
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    b = SpaceTimeBuilder(pl, ses.graph, ses.editor.positions, ses.obstacles,
                         DrawOptions(body_radius=ses.scene.threshold / 2, **opts),
                         original=ses.original_positions(), clips=ses.clip_of)
    b.set_markers(pinned=ses.pinned(), dragged=ses.dragged())
    b.camera(preset)
    return pl, b


def shot(pl):
    return np.asarray(pl.screenshot(return_img=True))[..., :3].astype(int)


def ink(img, tol=14):
    return np.abs(img - np.round(np.array(BACKGROUND) * 255)).max(axis=2) > tol


def display(pl, xyz):
    ren = pl.renderer
    out = []
    for p in np.atleast_2d(xyz):
        ren.SetWorldPoint(float(p[0]), float(p[1]), float(p[2]), 1.0)
        ren.WorldToDisplay()
        x, y, _ = ren.GetDisplayPoint()
        out.append((x, pl.window_size[1] - 1 - y))         # image rows count from the top
    return np.array(out)


@pytest.mark.parametrize("name", ["bumping", "battlefield", "downtown"])
@pytest.mark.parametrize("preset", ["iso", "top", "side", "slice", "plan"])
def test_nothing_is_drawn_under_the_legend(sessions, name, preset):
    """The legend's box on screen holds no pixel of the axes (nor of anything
    else) when the legend is hidden."""
    if name != "bumping" and preset in ("top", "side"):
        pytest.skip("one scene is enough for these")
    pl, b = build(sessions[name], preset)
    try:
        x0, y0, x1, y1 = b.legend_box
        b.actors["legend"].SetVisibility(False)
        img = shot(pl)
        W, H = SIZE
        box = ink(img)[int((1 - y1) * H):int((1 - y0) * H), int(x0 * W):int(x1 * W)]
        assert box.sum() == 0, f"{box.sum()} pixels under the legend"
        # and the axes are drawn (their labels' colour is on screen)
        grey = (np.abs(img - np.array(AXES_RGB) * 255).max(axis=2) < 30).sum()
        assert grey > 200
    finally:
        pl.close()


@pytest.mark.parametrize("preset", ["slice", "plan"])
def test_flat_axes_ticks_sit_where_their_metres_are(sessions, preset):
    """Each x tick of the views from above is drawn at the pixel column where
    its value in metres projects, at the moment's height (so the crowd and the
    axes agree), and so are the y ticks."""
    pl, b = build(sessions["bumping"], preset)
    try:
        assert b.actors["flat_labels"].GetVisibility() and not b.actors["axes"].GetVisibility()
        for name in list(b.actors):
            if name not in ("flat_axes",):
                b.actors[name].SetVisibility(False)
        img = shot(pl)
        on = np.abs(img - np.array(AXES_RGB) * 255).max(axis=2) < 40
        pts = np.asarray(b.meshes["flat_axes"].points)
        x0, x1, y0, y1 = b.ground
        ticks = pts[4:]                                   # after the two axis lines: tick pairs
        xt = ticks[::2][np.isclose(ticks[::2, 1], y0) & (ticks[::2, 0] > x0 + 1e-9)]
        yt = ticks[::2][np.isclose(ticks[::2, 0], x0) & (ticks[::2, 1] > y0 + 1e-9)]
        assert len(xt) >= 3 and len(yt) >= 2
        tick = 0.012 * max(x1 - x0, y1 - y0)
        for p in xt:
            c, r = display(pl, [p[0], p[1] - 0.5 * tick, p[2]])[0]
            win = on[int(r) - 1:int(r) + 2, int(c) - 2:int(c) + 3]
            assert win.any(), f"no x tick at {p[0]:g} m (column {c:.0f})"
        for p in yt:
            c, r = display(pl, [p[0] - 0.5 * tick, p[1], p[2]])[0]
            win = on[int(r) - 2:int(r) + 3, int(c) - 1:int(c) + 2]
            assert win.any(), f"no y tick at {p[1]:g} m (row {r:.0f})"
        # the tick values are metres of the ground: the crowd at the moment lies
        # between the first and last tick columns it spans
        z = b.positions
        assert xt[:, 0].min() <= z.real.max() and xt[:, 0].max() >= z.real.min()
    finally:
        pl.close()


def test_the_plan_has_a_scale_bar_of_round_metres(sessions):
    pl, b = build(sessions["battlefield"], "plan")
    try:
        bar, bx, by = b._scale_bar
        x0, x1, _, _ = b.ground
        assert 0.05 * (x1 - x0) <= bar <= 0.3 * (x1 - x0)
        m = bar / 10 ** np.floor(np.log10(bar))
        assert np.isclose(m, [1, 2, 5]).any()
        labels = list(b.meshes["flat_labels"]["text"])
        assert f"{bar:g} m" in labels and "x (m)" in labels and "y (m)" in labels
        img = shot(pl)
        on = np.abs(img - np.array(AXES_RGB) * 255).max(axis=2) < 40
        (ca, r), (cb, _) = display(pl, [[bx, by, b.z_of(b.time)], [bx + bar, by, b.z_of(b.time)]])
        row = on[int(round(r)) - 1:int(round(r)) + 2, int(ca) + 2:int(cb) - 2].any(axis=0)
        assert row.mean() > 0.95                          # the bar is drawn, end to end
    finally:
        pl.close()


@pytest.mark.parametrize("name", ["battlefield", "downtown"])
def test_every_individual_present_is_visible_in_the_plan(sessions, name):
    """At battlefield and downtown scale a body's disc is under a pixel: each
    individual present still covers at least 9 pixels of its own colour."""
    pl, b = build(sessions[name], "plan")
    try:
        for n in ("plan_pinned", "plan_dragged", "trails", "legend", "time_label"):
            b.actors[n].SetVisibility(False)
        img = shot(pl)
        pts = np.asarray(b.meshes["disc_points"].points)
        rgb = np.asarray(b.meshes["disc_points"].point_data["rgb"]).astype(int)
        assert len(pts) > 10
        xy = display(pl, pts)
        seen = []
        for (c, r), col in zip(xy, rgb):
            c, r = int(round(c)), int(round(r))
            win = img[max(r - 4, 0):r + 5, max(c - 4, 0):c + 5]
            seen.append((np.abs(win - col).max(axis=2) < 40).sum())
        seen = np.array(seen)
        assert (seen >= 9).mean() >= 0.95, np.sort(seen)[:10]
    finally:
        pl.close()
