"""The exports carry the real walkable area: JuPedSim geometry (not the bbox),
USD wall meshes with the area's WKT, the VTK 'walls' block, and the PedPy
measures' WalkableArea."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from solver.io import write_motion
from solver.io.jupedsim import read_jupedsim
from solver.motion import Motion
from solver.post.obstacles import Circle
from solver.post.walls import WalkableArea

pytest.importorskip("pedpy")

HALL = shapely.from_wkt("POLYGON ((0 0, 20 0, 20 6, 10 6, 10 12, 0 12, 0 0), (4 2, 6 2, 6 4, 4 4, 4 2))")


def walkers():
    P = np.zeros((41, 2, 2))
    P[:, :, 0] = np.linspace(1, 17, 41)[:, None]
    P[:, 0, 1], P[:, 1, 1] = 1.0, 5.0
    return Motion(P, [1, 2], 10.0)


def test_jupedsim_geometry_is_the_area_and_other_obstacles_are_cut_out(tmp_path):
    area = WalkableArea(HALL)
    p = write_motion(walkers(), tmp_path / "a.sqlite", obstacles=[area])
    back = shapely.from_wkt(read_jupedsim(p).meta["jupedsim"]["geometry_wkt"])
    assert shapely.equals_exact(shapely.normalize(back), shapely.normalize(HALL), tolerance=0)
    pillar = Circle((15, 3), 0.5, "round pillar")
    p = write_motion(walkers(), tmp_path / "b.sqlite", obstacles=[area, pillar])
    back = shapely.from_wkt(read_jupedsim(p).meta["jupedsim"]["geometry_wkt"])
    assert np.isclose(back.area, HALL.area - np.pi * 0.25, rtol=1e-2)
    assert not back.contains(shapely.Point(15, 3)) and back.contains(shapely.Point(15, 4))


def test_usd_walls_stand_on_every_ring_and_carry_the_wkt(tmp_path):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom
    p = write_motion(walkers(), tmp_path / "a.usda", obstacles=[WalkableArea(HALL, name="hall")])
    st = Usd.Stage.Open(str(p))
    prim = st.GetPrimAtPath("/World/Obstacles/hall")
    assert prim.IsValid()
    mesh = UsdGeom.Mesh(prim)
    pts = np.array(mesh.GetPointsAttr().Get(), float)
    world = st.GetPrimAtPath("/World")
    xf = UsdGeom.Xformable(world).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    origin = np.array(xf.ExtractTranslation())
    xy = pts[:, :2] + origin[:2]
    assert shapely.distance(shapely.points(xy), HALL.boundary).max() < 1e-4     # float32 points
    assert len(pts) == 2 * (6 + 4)                                 # both rings, floor and top
    assert np.isclose(pts[:, 2].min(), 0) and pts[:, 2].max() > 0.5
    assert shapely.from_wkt(prim.GetCustomDataByKey("stviz:walkable_wkt")).equals(HALL)
    assert len(mesh.GetFaceVertexCountsAttr().Get()) == 10            # one quad per edge


def test_vtk_walls_block(tmp_path):
    pytest.importorskip("pyvista")
    from solver.graph import MotionGraph
    from stviz.vtk_export import spacetime_meshes
    meshes = spacetime_meshes(MotionGraph(walkers(), sample_every=10), obstacles=[WalkableArea(HALL)])
    w = meshes["walls"]
    assert shapely.distance(shapely.points(w.points[:, :2]), HALL.boundary).max() < 1e-9
    assert (w.point_data["agent_id"] == -1).all() and "time_s" in w.point_data
    assert "obstacles" not in meshes


def test_pedpy_measures_use_the_area(tmp_path):
    from solver.scene.crowd_measures import review_measures
    m = walkers()
    r = review_measures(m, m, obstacles=[WalkableArea(HALL)], area=[(2, 0.5), (16, 0.5), (16, 5.5), (2, 5.5)])
    assert shapely.from_wkt(r["walkable_wkt"]).equals(HALL)
    # the measurement area minus the pillar: PedPy's densities are per walkable square metre
    assert np.isclose(r["original"]["walkable_m2"], 14 * 5 - 4)
    two = shapely.MultiPolygon([shapely.box(0, 0, 18, 6), shapely.box(19, 0, 30, 6)])
    r = review_measures(m, m, obstacles=[WalkableArea(two)], area=[(2, 0.5), (16, 0.5), (16, 5.5), (2, 5.5)])
    assert shapely.from_wkt(r["walkable_wkt"]).equals(shapely.box(0, 0, 18, 6))
