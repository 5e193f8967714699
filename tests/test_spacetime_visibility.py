"""stviz/spacetime/visibility.py: fading falls with the distance from the
moment; the options show and hide what they name; the light drawing of a
drag swaps tubes for lines and back; a slab clips to one plane."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import StvizError  # noqa: E402
from spacetime_common import builder, graph  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


def _alpha(b):
    return (b.meshes["formation_edges"].point_data["rgba"][:, 3].astype(int),
            b.meshes["planes"].point_data["rgba"][:, 3].astype(int))


@pytest.mark.parametrize("s", [0, 3, 6])
def test_fading_decreases_with_distance_from_the_moment(s):
    g = graph()
    pl, b = builder(g)
    b.set_sample(s)
    ae, ap = _alpha(b)
    zt = b.z_of(b.time)
    for alpha, z in ((ae, b.z), (ap, b._plane_z)):
        d = np.abs(z - zt)
        order = np.argsort(d, kind="stable")
        assert np.all(np.diff(alpha[order]) <= 0)             # farther: never more opaque
        assert alpha[d == d.min()].min() == 255               # the moment's own plane: opaque
        assert alpha[d == d.max()].max() < 255 or d.max() == 0  # the farthest: faded
        assert alpha.min() > 0                                 # never invisible
    pl.close()


def test_fade_off_makes_everything_opaque_and_back():
    pl, b = builder(graph())
    b.set_option(fade=False)
    ae, ap = _alpha(b)
    assert np.all(ae == 255) and np.all(ap == 255)
    b.set_option(fade=True)
    ae, ap = _alpha(b)
    assert ae.min() < 255
    pl.close()


def _visible(b, name):
    return bool(b.actors[name].GetVisibility())


@pytest.mark.parametrize("show,orig,edit", [("both", True, True), ("original", True, False),
                                            ("edited", False, True)])
def test_show_option_shows_the_named_trajectories(show, orig, edit):
    pl, b = builder(graph())
    b.set_option(show=show)
    assert (_visible(b, "original"), _visible(b, "edited")) == (orig, edit)
    assert _visible(b, "motion_edges") == (show == "original")   # only when the edited tubes are hidden
    pl.close()


def test_edges_and_planes_options():
    pl, b = builder(graph())
    b.set_option(edges=False, planes=False)
    assert not _visible(b, "formation_edges") and not _visible(b, "planes")
    b.set_option(edges=True, planes=True)
    assert _visible(b, "formation_edges") and _visible(b, "planes")
    pl.close()


@pytest.mark.parametrize("bad", [dict(colour="group"), dict(time_scale=2.0), dict(show="nothing")])
def test_set_option_refuses_what_needs_a_rebuild_or_is_invalid(bad):
    pl, b = builder(graph())
    with pytest.raises(StvizError):
        b.set_option(**bad)
    pl.close()


def test_plan_view_shows_the_discs_and_hides_the_stack():
    pl, b = builder(graph())
    b.camera("plan")
    assert _visible(b, "discs") and _visible(b, "trails") and not _visible(b, "vertices")
    assert not _visible(b, "original") and not _visible(b, "axes") and _visible(b, "flat_axes")
    b.camera("iso")
    assert not _visible(b, "discs") and _visible(b, "vertices") and _visible(b, "axes")
    assert not _visible(b, "flat_axes")
    pl.close()


def test_interactive_swaps_tubes_for_lines_and_back():
    g = graph()
    pl, b = builder(g)
    assert b.actors["edited"].mapper is b._tube_mappers["edited"]
    b.set_interactive(True, planes=[2])
    assert b.actors["edited"].mapper is b._line_mappers["edited"]
    assert not b.actors["vertices"].prop.render_points_as_spheres
    assert not _visible(b, "planes") and _visible(b, "formation_edges_lod")
    lod = b.meshes["formation_edges_lod"]
    kept = {int(g.vsample[lod.get_cell(k).point_ids[0]]) for k in range(lod.n_cells)}
    assert {2, b.sample} <= kept                               # the dragged plane and the moment
    b.set_interactive(False)
    assert b.actors["edited"].mapper is b._tube_mappers["edited"]
    assert b.actors["vertices"].prop.render_points_as_spheres and _visible(b, "planes")
    pl.close()


def test_a_slab_clips_every_mapper_to_one_plane_and_none_removes_it():
    g = graph()
    pl, b = builder(g)
    b.set_slab(3)
    mappers = set(b._mappers())
    assert mappers and all(m.GetClippingPlanes().GetNumberOfItems() == 2 for m in mappers)
    lo, hi = b._slab_planes
    assert lo.GetOrigin()[2] == pytest.approx(b.sample_z[3] - 0.5 * b.spacing)
    assert hi.GetOrigin()[2] == pytest.approx(b.sample_z[3] + 0.5 * b.spacing)
    b.set_interactive(True)                                    # a mapper swapped in keeps the clip
    assert b.actors["edited"].mapper.GetClippingPlanes().GetNumberOfItems() == 2
    b.set_interactive(False)
    b.set_slab(None)
    assert all(m.GetClippingPlanes() is None or m.GetClippingPlanes().GetNumberOfItems() == 0
               for m in set(b._mappers()))
    pl.close()


@pytest.mark.parametrize("bad", [dict(show="nothing"), dict(edges=False, colour="group"),
                                 dict(planes=False, show="nothing")])
def test_a_refused_option_change_changes_nothing(bad):
    pl, b = builder(graph())
    before = b.options.copy()
    with pytest.raises(StvizError):
        b.set_option(**bad)
    assert b.options == before
    assert _visible(b, "formation_edges") and _visible(b, "planes") and _visible(b, "edited")
    pl.close()
