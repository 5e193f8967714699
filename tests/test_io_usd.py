"""solver.io.usd: the stage written holds the motion's positions at its time codes
(read back with pxr, measured), absent individuals invisible and parked, the
velocities the forward difference, both up axes, the obstacles; bad names refused."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io.usd import local_origin, parked_positions, to_stage, write_usd
from solver.motion import Motion
from solver.post.obstacles import Circle, ConvexPolygon

pxr = pytest.importorskip("pxr")
from pxr import Usd, UsdGeom  # noqa: E402


def motion():
    F = 5
    t = np.arange(F)
    P = np.stack([np.stack([100 + t * 0.5, 20 + 0 * t], 1), np.stack([101 + 0 * t, 21 + t * 0.25], 1)], 1)
    P[:2, 1] = np.nan                      # the second arrives at row 2
    return Motion(P, [5, 8], 10.0, frame0=30)


def test_positions_time_codes_and_invisible_ids(tmp_path):
    m = motion()
    p = write_usd(m, tmp_path / "c.usda")
    st = Usd.Stage.Open(str(p))
    assert UsdGeom.GetStageUpAxis(st) == "Z" and UsdGeom.GetStageMetersPerUnit(st) == 1
    assert st.GetTimeCodesPerSecond() == 10 and st.GetStartTimeCode() == 30 and st.GetEndTimeCode() == 34
    inst = UsdGeom.PointInstancer(st.GetPrimAtPath("/World/Crowd/Agents"))
    origin = np.array(UsdGeom.Xformable(st.GetPrimAtPath("/World")).ComputeLocalToWorldTransform(0)
                      .ExtractTranslation())[:2]
    assert np.array_equal(origin, local_origin(m))
    assert list(inst.GetIdsAttr().Get()) == [5, 8]
    for f in range(5):
        pts = np.array(inst.GetPositionsAttr().Get(30 + f))
        world = pts[:, :2] + origin
        here = m.present[f]
        assert np.allclose(world[here], m.positions[f, here], atol=1e-5)
        assert list(inst.GetInvisibleIdsAttr().Get(30 + f)) == ([8] if f < 2 else [])
    # the absent one is parked at its first position
    assert np.allclose(np.array(inst.GetPositionsAttr().Get(30))[1, :2] + origin, m.positions[2, 1], atol=1e-5)
    v = np.array(inst.GetVelocitiesAttr().Get(32))
    assert np.allclose(v[0, :2], [5.0, 0], atol=1e-3) and np.allclose(v[1, :2], [0, 2.5], atol=1e-3)


def test_y_up_turns_the_plan():
    xyz = np.array([1.0, 2.0, 3.0])
    assert to_stage(xyz, "y").tolist() == [1, 3, -2] and to_stage(xyz, "z").tolist() == [1, 2, 3]


def test_y_up_stage_and_obstacles(tmp_path):
    obs = [Circle((100, 25), 1, name="pillar"), ConvexPolygon([(95, 15), (96, 15), (96, 16)], name="wall")]
    p = write_usd(motion(), tmp_path / "c.usdc", obstacles=obs, up_axis="Y")
    st = Usd.Stage.Open(str(p))
    assert UsdGeom.GetStageUpAxis(st) == "Y"
    names = sorted(c.GetName() for c in st.GetPrimAtPath("/World/Obstacles").GetChildren())
    assert names == ["pillar", "wall"]
    mesh = UsdGeom.Mesh(st.GetPrimAtPath("/World/Obstacles/wall"))
    y = np.array(mesh.GetPointsAttr().Get())[:, 1]
    assert np.isclose(y.min(), 0) and np.isclose(y.max(), 1.0)     # heights on Y


def test_parked_positions_fill_from_the_nearest_present_frame():
    P = np.full((5, 1, 2), np.nan)
    P[1:3, 0] = [[1, 1], [2, 2]]
    out = parked_positions(P)
    assert out[:, 0, 0].tolist() == [1, 1, 2, 2, 2]


def test_bad_names_and_axes_are_refused(tmp_path):
    with pytest.raises(StvizError, match="a USD file name ends in"):
        write_usd(motion(), tmp_path / "c.txt")
    with pytest.raises(StvizError, match="up axis must be 'y' or 'z'"):
        write_usd(motion(), tmp_path / "c.usda", up_axis="x")
    assert not list(tmp_path.iterdir())
