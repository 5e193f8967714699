"""stviz/spacetime/builder.py: SpaceTimeBuilder's geometry (time on z, the
stack as tall as the ground is wide by default, the ground covering the data,
obstacles and extent), its refusals, and remove()."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import StvizError  # noqa: E402
from spacetime_common import builder, graph  # noqa: E402
from stviz.spacetime import DrawOptions, SpaceTimeBuilder  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.mark.parametrize("kind", ["two_rows", "march"])
def test_the_stack_is_as_tall_as_the_ground_is_wide(kind):
    g = graph(kind)
    pl, b = builder(g)
    allz = g.pos
    width = max(np.ptp(allz.real), np.ptp(allz.imag))
    assert b.bounds[5] - b.bounds[4] == pytest.approx(width)
    assert np.allclose(b.sample_z, (g.times - g.times[0]) * b.time_scale)
    assert np.allclose(b.z, b.sample_z[g.vsample])
    assert b.spacing == pytest.approx(b.sample_z[1] - b.sample_z[0])
    for t in (g.times[0], g.times[-1], 0.5 * (g.times[1] + g.times[2])):
        assert b.z_of(t) == pytest.approx((t - g.times[0]) * b.time_scale)
    pl.close()


def test_a_time_scale_sets_the_height_per_second():
    g = graph()
    pl, b = builder(g, time_scale=3.0)
    assert b.bounds[5] == pytest.approx(3.0 * (g.times[-1] - g.times[0]))
    pl.close()


def test_the_ground_covers_positions_original_and_extent():
    g = graph()
    pl = pv.Plotter(off_screen=True, window_size=[640, 480])
    moved = g.pos + 5.0
    far = np.array([-20 - 3j])
    b = SpaceTimeBuilder(pl, g, positions=moved, original=g.pos, extent=far, options=DrawOptions())
    x0, x1, y0, y1 = b.ground
    for z in np.r_[g.pos, moved, far]:
        assert x0 < z.real < x1 and y0 < z.imag < y1
    assert np.allclose(b.meshes["vertices"].points[:, 0], moved.real)        # drawn as given
    assert np.allclose(b.meshes["original"].points[:, 0], g.pos.real)
    pl.close()


@pytest.mark.parametrize("what", ["positions", "original"])
def test_positions_of_the_wrong_shape_are_refused(what):
    g = graph()
    pl = pv.Plotter(off_screen=True, window_size=[320, 240])
    with pytest.raises(StvizError) as e:
        SpaceTimeBuilder(pl, g, **{what: g.pos[:-1]})
    assert f"({g.V},)" in str(e.value)
    pl.close()


def test_a_bad_obstacle_is_refused():
    pl = pv.Plotter(off_screen=True, window_size=[320, 240])
    with pytest.raises(StvizError):
        SpaceTimeBuilder(pl, graph(), obstacles=[{"type": "circle", "center": [0, 0], "radius": -1}])
    pl.close()


def test_xyz_puts_each_vertex_at_its_planes_height():
    g = graph()
    pl, b = builder(g)
    p = b.xyz(g.pos)
    assert p.shape == (g.V, 3)
    assert np.allclose(p[:, 2], b.sample_z[g.vsample])
    pl.close()


def test_colour_by_clip_uses_the_clips_callable():
    g = graph()
    pl = pv.Plotter(off_screen=True, window_size=[320, 240])
    b = SpaceTimeBuilder(pl, g, clips=lambda v: "a" if g.vagent[v] < 2 else "b",
                         options=DrawOptions(colour="clip"))
    rgb = b.meshes["vertices"].point_data["rgb"]
    assert len(np.unique(rgb, axis=0)) == 2
    assert len(np.unique(rgb[g.vagent < 2], axis=0)) == 1
    pl.close()


def test_remove_takes_every_actor_off_and_another_scene_can_be_built():
    g = graph()
    pl, b = builder(g)
    ours = [a for n, a in b.actors.items() if n != "axes"]
    assert all(pl.renderer.HasViewProp(a) for a in ours)
    b.remove()
    assert b.actors == {}
    assert not any(pl.renderer.HasViewProp(a) for a in ours)
    n_props = pl.renderer.GetViewProps().GetNumberOfItems()
    b2 = SpaceTimeBuilder(pl, g, options=DrawOptions())
    b2.remove()
    assert pl.renderer.GetViewProps().GetNumberOfItems() <= n_props   # nothing piles up
    pl.close()
