"""Exports a DCC (Houdini, Maya) or ParaView user relies on, read back with pxr,
pyvista and sqlite: up axis, velocities, per-agent primvars, agent ids, the
.pvd time series, the source's frame numbers and --output-fps resampling."""
import sqlite3

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from conftest import ROOT
from solver.graph import MotionGraph
from solver.io import read_motion, write_motion
from solver.motion import Motion
from solver.post.obstacles import Circle, ConvexPolygon
from stviz.cli import main

pv = pytest.importorskip("pyvista")
pxr = pytest.importorskip("pxr")
from pxr import Gf, Usd, UsdGeom  # noqa: E402

from stviz.vtk_export import spacetime_meshes, write_pvd, write_vtk  # noqa: E402

TRUTH = ROOT / "tests" / "data" / "pedpy_formats" / "truth.csv"


def curved(ids=(32, 5, 17), F=40, fps=10.0, frame0=0):
    """Individuals on circles (curved paths); the second enters at frame 10."""
    t = np.arange(F) / fps
    P = np.zeros((F, len(ids), 2))
    for n in range(len(ids)):
        a = 0.4 * t + n
        P[:, n] = np.stack([3 * np.cos(a) + 4 * n + 100.3, 3 * np.sin(a) - 50.7], axis=1)
    P[:10, 1] = np.nan
    return Motion(P, list(ids), fps, frame0, None, {})


def stage_of(path):
    stage = Usd.Stage.Open(str(path))
    inst = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Crowd/Agents"))
    return stage, inst


def world_points(stage, inst, t):
    m = UsdGeom.Xformable(inst.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode(t))
    return np.array([list(m.Transform(Gf.Vec3d(*p))) for p in inst.GetPositionsAttr().Get(t)])


# -- USD ---------------------------------------------------------------------------------

@pytest.mark.parametrize("up", ["y", "z"])
def test_usd_up_axis_maps_the_plan_and_says_so(tmp_path, up):
    m = curved()
    path = write_motion(m, tmp_path / "c.usda", up_axis=up)
    stage, inst = stage_of(path)
    assert UsdGeom.GetStageUpAxis(stage) == up.upper()
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    for f in (0, 17, m.n_frames - 1):
        w = world_points(stage, inst, m.frame0 + f)
        x, y = m.positions[f, :, 0], m.positions[f, :, 1]
        want = np.stack([x, 0 * x, -y], 1) if up == "y" else np.stack([x, y, 0 * x], 1)
        ok = m.present[f]
        assert np.allclose(w[ok], want[ok], atol=1e-5)
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Crowd/Trajectories"))
    to_world = UsdGeom.Xformable(curves.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    first = np.array(to_world.Transform(Gf.Vec3d(*curves.GetPointsAttr().Get()[0])))
    x, y = m.positions[0, 0]
    assert np.allclose(first, (x, 0, -y) if up == "y" else (x, y, 0), atol=1e-5)


@pytest.mark.parametrize("up", ["y", "z"])
def test_usd_people_stand_on_the_up_axis_and_face_their_walk(tmp_path, up):
    m = curved()
    stage, inst = stage_of(write_motion(m, tmp_path / "c.usdc", up_axis=up))
    proto = stage.GetPrimAtPath("/World/Crowd/Agents/Prototypes")
    assert proto.GetTypeName() == "Scope"
    body = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeLocalBound(
        stage.GetPrimAtPath("/World/Crowd/Agents/Prototypes/Person")).ComputeAlignedRange()
    k = "xyz".index(up)
    assert body.GetMin()[k] == pytest.approx(0, abs=1e-6)
    assert body.GetMax()[k] == pytest.approx(1.7, abs=1e-3)
    f = 20
    q = inst.GetOrientationsAttr().Get(m.frame0 + f)[0]
    facing = np.array(Gf.Rotation(Gf.Quatd(q)).TransformDir(Gf.Vec3d(1, 0, 0)))
    d = m.positions[f + 1, 0] - m.positions[f - 1, 0]
    d /= np.linalg.norm(d)
    want = np.array([d[0], 0, -d[1]]) if up == "y" else np.array([d[0], d[1], 0])
    assert np.allclose(facing, want, atol=0.02)


@pytest.mark.parametrize("up", ["y", "z"])
def test_usd_velocities_are_the_forward_difference_per_second(tmp_path, up):
    m = curved()
    stage, inst = stage_of(write_motion(m, tmp_path / "c.usdc", up_axis=up))
    fps = stage.GetTimeCodesPerSecond()
    assert fps == m.fps and stage.GetFramesPerSecond() == m.fps
    vel = inst.GetVelocitiesAttr()
    assert len(vel.GetTimeSamples()) == m.n_frames
    speed = []
    for f in range(m.n_frames - 1):
        t = m.frame0 + f
        p0, p1 = np.array(inst.GetPositionsAttr().Get(t)), np.array(inst.GetPositionsAttr().Get(t + 1))
        v = np.array(vel.Get(t))
        assert np.allclose(v, (p1 - p0) * fps, atol=1e-3)
        both = m.present[f] & m.present[f + 1]
        speed += list(np.linalg.norm(v[both], axis=1))
    assert np.allclose(speed, 0.4 * 3, rtol=0.01)          # 3 m circles at 0.4 rad/s
    assert np.allclose(vel.Get(m.frame0 + 3)[1], 0)          # not yet entered: parked, still


def test_usd_has_per_agent_primvars_on_instances_and_curves(tmp_path):
    m = curved()
    rgb = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    agents = {"group": np.array([0, 1, 0], np.int32), "clip": ["a", "b", "a"], "displayColor": rgb}
    stage, inst = stage_of(write_motion(m, tmp_path / "c.usda", agents=agents))
    api = UsdGeom.PrimvarsAPI(inst)
    assert list(inst.GetIdsAttr().Get()) == [32, 5, 17]
    assert list(api.GetPrimvar("agent_id").Get()) == [32, 5, 17]
    assert list(api.GetPrimvar("group").Get()) == [0, 1, 0]
    assert list(api.GetPrimvar("clip").Get()) == ["a", "b", "a"]
    assert np.allclose(np.array(api.GetPrimvar("displayColor").Get()), rgb)
    for name in ("agent_id", "group", "clip", "displayColor"):
        assert api.GetPrimvar(name).GetInterpolation() == "vertex"      # one per instance
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Crowd/Trajectories"))
    capi = UsdGeom.PrimvarsAPI(curves)
    assert list(capi.GetPrimvar("agent_id").Get()) == [32, 5, 17]
    assert capi.GetPrimvar("clip").GetInterpolation() == "uniform"        # one per curve
    assert len(curves.GetCurveVertexCountsAttr().Get()) == 3


def test_usd_string_ids_get_numbers_and_names(tmp_path):
    m = curved(ids=("anna", "ben", "cy"))
    stage, inst = stage_of(write_motion(m, tmp_path / "c.usda"))
    api = UsdGeom.PrimvarsAPI(inst)
    assert list(api.GetPrimvar("agent_id").Get()) == [1, 2, 3]
    assert list(api.GetPrimvar("agentName").Get()) == ["anna", "ben", "cy"]


def test_usd_y_up_obstacles_stand_up(tmp_path):
    m = curved()
    obs = [ConvexPolygon([(100, -50), (101, -50), (101, -49)], name="tri"), Circle((105, -52), 0.5)]
    stage, _ = stage_of(write_motion(m, tmp_path / "o.usda", obstacles=obs, up_axis="y",
                                     obstacle_height=2.0))
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"])
    box = cache.ComputeWorldBound(stage.GetPrimAtPath("/World/Obstacles/tri")).ComputeAlignedRange()
    assert np.allclose(box.GetMin(), (100, 0, 49), atol=1e-4)
    assert np.allclose(box.GetMax(), (101, 2, 50), atol=1e-4)


# -- VTK ---------------------------------------------------------------------------------

def test_vtk_agent_id_is_the_id_not_the_index(tmp_path):
    m = read_motion(TRUTH, fps=10)                       # ids 1, 2, 7, 3: index 2 is id 7
    g = MotionGraph(m, sample_every=5)
    meshes = spacetime_meshes(g)
    v = meshes["vertices"]
    assert np.array_equal(v.point_data["agent_id"], np.array(m.ids)[g.vagent])
    assert np.array_equal(v.point_data["agent_index"], g.vagent)
    tubes = meshes["edited_trajectories"]
    assert set(np.unique(tubes.point_data["agent_id"])) == {1, 2, 3, 7}
    assert np.all(meshes["planes"].point_data["agent_id"] == -1)
    write_vtk(meshes, tmp_path / "s.vtm")
    assert np.array_equal(pv.read(tmp_path / "s.vtm")["vertices"].point_data["agent_id"],
                          np.array(m.ids)[g.vagent])


def test_single_vtp_keeps_time_frame_and_ids_with_obstacles(tmp_path):
    m = read_motion(TRUTH, fps=10)
    g = MotionGraph(m, sample_every=5)
    obs = [Circle((5, 2), 0.5), ConvexPolygon([(0, 5), (1, 5), (1, 6)])]
    meshes = spacetime_meshes(g, obstacles=obs, frame0=100)
    one = pv.read(write_vtk(meshes, tmp_path / "s.vtp"))
    for k in ("time_s", "frame", "agent_id", "agent_index"):
        assert k in one.point_data, k
    parts = list(one.field_data["part_names"])
    obst = one.extract_cells(np.nonzero(one.cell_data["part"] == parts.index("obstacles"))[0])
    assert obst.n_points > 0 and np.all(obst.point_data["agent_id"] == -1)
    t = one.point_data["time_s"]
    assert np.allclose(one.point_data["frame"], 100 + t * m.fps)
    assert t.min() == pytest.approx(0) and t.max() == pytest.approx(g.times[-1])


def test_pvd_plays_the_motion_in_paraviews_time(tmp_path):
    m = curved(frame0=50)
    path = write_pvd(m, tmp_path / "c.pvd")
    r = pv.get_reader(path)
    assert np.allclose(r.time_values, (50 + np.arange(m.n_frames)) / m.fps)
    for f in (0, 5, 10, 39):
        r.set_active_time_value(r.time_values[f])
        mesh = r.read()[0]
        ok = m.present[f]
        assert np.allclose(np.asarray(mesh.points)[:, :2], m.positions[f, ok])
        assert list(mesh.point_data["agent_id"]) == list(np.array(m.ids)[ok])
        assert int(mesh.field_data["frame"][0]) == 50 + f
        if f < m.n_frames - 1:
            nxt = m.positions[f + 1, ok]
            assert np.allclose(np.asarray(mesh.point_data["velocity"])[:, :2],
                               np.nan_to_num((nxt - m.positions[f, ok]) * m.fps))


# -- the source's frame numbers ----------------------------------------------------------

def _shifted_csv(tmp_path, by=1000):
    """truth.csv with its frame numbers moved by ``by``."""
    lines = TRUTH.read_text().splitlines()
    out = [lines[0]] + [f"{int(ln.split(',')[0]) + by},{ln.split(',', 1)[1]}" for ln in lines[1:]]
    p = tmp_path / "src" / "shifted.csv"
    p.parent.mkdir()
    p.write_text("\n".join(out) + "\n")
    return p


@pytest.mark.parametrize("window, first", [(None, 1000), ("10:25", 1010), ("1s:2s", 1010)])
def test_every_format_keeps_the_sources_frame_numbers(tmp_path, monkeypatch, window, first):
    src = _shifted_csv(tmp_path)
    monkeypatch.chdir(tmp_path)
    win = [] if window is None else ["--window", window]
    last = 1029 if window is None else (1024 if window == "10:25" else 1019)
    args = ["export", str(src), "--fps", "10", "-q", *win, "-o"]
    assert main(args + ["o.csv"]) == 0
    frames = sorted({int(ln.split(",")[0]) for ln in (tmp_path / "o.csv").read_text().splitlines()[1:]})
    assert frames[0] == first and frames[-1] == last
    assert main(args + ["o.txt"]) == 0
    rows = [ln.split() for ln in (tmp_path / "o.txt").read_text().splitlines() if ln and ln[0] != "#"]
    assert min(int(r[1]) for r in rows) == first
    assert main(args + ["o.sqlite"]) == 0
    con = sqlite3.connect(tmp_path / "o.sqlite")
    assert con.execute("SELECT value FROM metadata WHERE key='stviz_frame0'").fetchone()[0] == str(first)
    assert con.execute("SELECT min(frame), max(frame) FROM trajectory_data").fetchone() == (0, last - first)
    con.close()
    assert main(args + ["o.usda"]) == 0
    stage = Usd.Stage.Open(str(tmp_path / "o.usda"))
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (first, last)
    assert main(args + ["o.vtm"]) == 0
    frame = pv.read(tmp_path / "o.vtm")["vertices"].point_data["frame"]
    assert frame.min() == first
    assert main(args + ["o.pvd"]) == 0
    assert pv.get_reader(tmp_path / "o.pvd").time_values[0] == pytest.approx(first / 10)


def test_the_original_keeps_the_sources_numbers_too(tmp_path):
    src = _shifted_csv(tmp_path)
    out = tmp_path / "o.usda"
    assert main(["export", str(src), "--fps", "10", "--window", "5:9", "--original", "-q",
                 "-o", str(out)]) == 0
    stage = Usd.Stage.Open(str(out))
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (1005, 1008)


def test_a_scene_with_a_placed_window_keeps_the_sources_numbers(tmp_path):
    src = _shifted_csv(tmp_path)
    scene = tmp_path / "s.toml"
    scene.write_text(f'[scene]\nsample_every = 5\n\n[[clips]]\nname = "a"\nsource = "{src}"\n'
                     f'fps = 10\nwindow = [10, 20]\nstart = 3\n')
    assert main(["export", str(scene), "-q", "-o", str(tmp_path / "o.csv")]) == 0
    frames = [int(ln.split(",")[0]) for ln in (tmp_path / "o.csv").read_text().splitlines()[1:]]
    assert (min(frames), max(frames)) == (1010, 1019)


def test_clips_numbered_differently_use_the_timeline_and_say_so(tmp_path, capsys):
    src = _shifted_csv(tmp_path)
    scene = tmp_path / "s.toml"
    scene.write_text(f'[scene]\nsample_every = 5\n\n[[clips]]\nname = "a"\nsource = "{src}"\nfps = 10\n'
                     f'window = [10, 20]\n\n[[clips]]\nname = "b"\nsource = "{src}"\nfps = 10\n'
                     f'translation = [30, 0]\n')
    assert main(["export", str(scene), "-q", "-o", str(tmp_path / "o.csv")]) == 0
    assert "number their frames differently" in capsys.readouterr().err
    frames = [int(ln.split(",")[0]) for ln in (tmp_path / "o.csv").read_text().splitlines()[1:]]
    assert min(frames) == 0


# -- --output-fps ------------------------------------------------------------------------

def test_output_fps_resamples_through_every_source_frame_with_the_spline(tmp_path):
    m = read_motion(TRUTH, fps=10)
    out = tmp_path / "o.csv"
    assert main(["export", str(TRUTH), "--fps", "10", "--window", "10:25", "-q",
                 "--output-fps", "24", "-o", str(out)]) == 0
    r = read_motion(out, fps=24)
    assert r.frame0 == 24                                # 1 s: frame 10 at 10 fps, 24 at 24 fps
    n = r.frame0 + np.arange(r.n_frames)
    for j, a in enumerate(m.ids):
        rows = np.nonzero(m.present[10:25, j])[0] + 10
        t = rows / 10
        k = r.index_of(a)
        want = CubicSpline(t, m.positions[rows, j])(n / 24)
        inside = (n / 24 >= t[0] - 1e-9) & (n / 24 <= t[-1] + 1e-9)
        assert np.array_equal(r.present[:, k], inside)
        assert np.allclose(r.positions[inside, k], want[inside], atol=1e-9)


def test_output_fps_at_the_sources_rate_changes_nothing(tmp_path):
    assert main(["export", str(TRUTH), "--fps", "10", "-q", "--output-fps", "10",
                 "-o", str(tmp_path / "o.csv")]) == 0
    assert main(["export", str(TRUTH), "--fps", "10", "-q", "-o", str(tmp_path / "p.csv")]) == 0
    assert (tmp_path / "o.csv").read_text() == (tmp_path / "p.csv").read_text()
    a, b = read_motion(tmp_path / "o.csv", fps=10), read_motion(TRUTH, fps=10)
    assert np.array_equal(a.positions, b.positions, equal_nan=True) and a.ids == b.ids


def test_output_fps_in_usd_sets_the_rate_and_time_codes(tmp_path):
    out = tmp_path / "o.usdc"
    assert main(["export", str(TRUTH), "--fps", "10", "--window", "10:25", "-q",
                 "--output-fps", "30", "--up-axis", "y", "-o", str(out)]) == 0
    stage, inst = stage_of(out)
    assert stage.GetTimeCodesPerSecond() == 30
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (30, 72)
    assert len(inst.GetPositionsAttr().GetTimeSamples()) == 43
    m = read_motion(TRUTH, fps=10)
    w = world_points(stage, inst, 36)                    # = source frame 12
    ids = list(inst.GetIdsAttr().Get())
    for j, a in enumerate(m.ids):
        if m.present[12, j]:
            x, y = m.positions[12, j]
            assert np.allclose(w[ids.index(a)], (x, 0, -y), atol=1e-5)


@pytest.mark.parametrize("extra, out, said", [
    (["--output-fps", "0"], "o.csv", "--output-fps must be a frame rate > 0"),
    (["--output-fps", "-2"], "o.usda", "--output-fps must be a frame rate > 0"),
    (["--output-fps", "nan"], "o.csv", "--output-fps must be a frame rate > 0"),
    (["--output-fps", "inf"], "o.csv", "--output-fps must be a frame rate > 0"),
    (["--output-fps", "25"], "o.vtm", "are not frames"),
    (["--output-fps", "1e9"], "o.csv", "choose a lower rate"),
    (["--up-axis", "y"], "o.csv", "--up-axis is for USD"),
    (["--up-axis", "y"], "o.vtm", "--up-axis is for USD"),
])
def test_export_option_misuse_is_one_line_and_exit_2(tmp_path, capsys, extra, out, said):
    assert main(["export", str(TRUTH), "--fps", "10", *extra, "-o", str(tmp_path / out)]) == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err
    assert not (tmp_path / out).exists()


def test_fps_with_a_toml_scene_points_at_output_fps(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(f'[[clips]]\nname = "a"\nsource = "{TRUTH}"\nfps = 10\n')
    assert main(["export", str(scene), "--fps", "25", "-o", str(tmp_path / "o.usda")]) == 2
    assert "--output-fps" in capsys.readouterr().err


def test_usd_on_a_full_disk_is_one_short_error_and_keeps_the_old_file(tmp_path):
    import os
    import subprocess
    from solver.errors import StvizError
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(disk)],
                      capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        small = curved(F=5)
        write_motion(small, disk / "c.usda")
        old = (disk / "c.usda").read_bytes()
        big = Motion(np.repeat(curved(ids=tuple(range(40)), F=40).positions, 10, axis=0),
                     list(range(40)), 10.0)
        with pytest.raises(StvizError) as e:
            write_motion(big, disk / "c.usda")
        msg = str(e.value)
        assert "No space left on device" in msg and len(msg) < 400 and "\n" not in msg
        assert (disk / "c.usda").read_bytes() == old
        assert sorted(os.listdir(disk)) == ["c.usda"]
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)
