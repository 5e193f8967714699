"""write_motion by suffix: round trips through the library that owns each format
(PedPy for .txt and .sqlite, JuPedSim's Recording, pxr for USD)."""
import os
import sqlite3

import numpy as np
import pytest

from conftest import ROOT, SCENES
from solver.errors import StvizError
from solver.motion import Motion
from solver.post.obstacles import Circle, ConvexPolygon
from solver.io import read_motion, write_motion
from solver.io.heading import headings

pedpy = pytest.importorskip("pedpy")

FIXTURES = ROOT / "tests" / "data" / "pedpy_formats"


@pytest.fixture(scope="module")
def bumping():
    return read_motion(SCENES / "motions/two_groups_bumping.csv.gz", fps=30)


@pytest.fixture(scope="module")
def truth():
    m = read_motion(FIXTURES / "truth.csv", fps=10)
    return Motion(m.positions, m.ids, m.fps, 7, m.source, m.meta)    # frame0 7: time codes 7..36


def pxr():
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom
    return Usd, UsdGeom


def cells(traj, ids):
    """(F, N, 2) positions of PedPy TrajectoryData rows, N in the order of `ids`."""
    d = traj.data
    f0 = int(d.frame.min())
    out = np.full((int(d.frame.max()) - f0 + 1, len(ids), 2), np.nan)
    col = {a: k for k, a in enumerate(ids)}
    out[d.frame.to_numpy() - f0, [col[a] for a in d.id], :] = d[["x", "y"]].to_numpy()
    return out, f0


def test_txt_reads_back_in_pedpy_exactly(bumping, tmp_path):
    p = write_motion(bumping, tmp_path / "bumping.txt")
    traj = pedpy.load_trajectory_from_txt(trajectory_file=p)
    P, f0 = cells(traj, bumping.ids)
    assert traj.frame_rate == 30 and f0 == bumping.frame0
    assert np.array_equal(P, bumping.positions, equal_nan=True)
    back = read_motion(p)
    assert back.ids == bumping.ids and back.fps == bumping.fps
    assert np.array_equal(back.positions, bumping.positions, equal_nan=True)


def test_txt_keeps_entering_and_leaving_people_and_frame0(truth, tmp_path):
    back = read_motion(write_motion(truth, tmp_path / "t.txt"))
    assert back.frame0 == 7 and back.ids == truth.ids
    assert np.array_equal(back.positions, truth.positions, equal_nan=True)


def test_sqlite_reads_back_in_pedpy_with_fps_geometry_and_headings(bumping, tmp_path):
    p = write_motion(bumping, tmp_path / "bumping.sqlite")
    traj = pedpy.load_trajectory_from_jupedsim_sqlite(trajectory_file=p)
    P, f0 = cells(traj, bumping.ids)
    assert traj.frame_rate == 30 and f0 == 0                # JuPedSim frames count from 0
    assert np.abs(P - bumping.positions).max() <= 1e-6
    area = pedpy.load_walkable_area_from_jupedsim_sqlite(trajectory_file=p)
    assert area.polygon.covers(pedpy.TrajectoryData(traj.data, 30).data.point).all()
    con = sqlite3.connect(p)
    ori = np.array(con.execute("SELECT ori_x, ori_y FROM trajectory_data ORDER BY frame, id").fetchall())
    n_frames = con.execute("SELECT count(*) FROM frame_data").fetchone()[0]
    con.close()
    assert np.allclose(np.hypot(ori[:, 0], ori[:, 1]), 1.0) and n_frames == bumping.n_frames


def test_sqlite_schema_is_jupedsims(tmp_path, truth):
    from solver.io.jupedsim import SCHEMA
    con = sqlite3.connect(write_motion(truth, tmp_path / "t.sqlite"))
    have = {r[0] for r in con.execute("SELECT sql FROM sqlite_master WHERE sql IS NOT NULL")}
    meta = dict(con.execute("SELECT key, value FROM metadata"))
    con.close()
    assert set(SCHEMA) <= have and meta["version"] == "2" and float(meta["fps"]) == 10


def test_sqlite_opens_in_jupedsims_own_recording(tmp_path, truth):
    jps = pytest.importorskip("jupedsim")
    rec = jps.Recording(str(write_motion(truth, tmp_path / "t.sqlite")))
    assert rec.num_frames == truth.n_frames and rec.fps == 10
    frame = rec.frame(25)                                   # agent 2 left after frame 19
    assert sorted(a.id for a in frame.agents) == [1, 3, 7]


def test_usd_time_codes_frame_rate_and_positions_match_the_motion(truth, tmp_path):
    Usd, UsdGeom = pxr()
    p = write_motion(truth, tmp_path / "t.usdc", obstacles=[Circle((5, 2), 0.5, name="pillar")])
    stage = Usd.Stage.Open(str(p))
    assert stage.GetTimeCodesPerSecond() == 10 and stage.GetFramesPerSecond() == 10
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (7, 36)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z and UsdGeom.GetStageMetersPerUnit(stage) == 1
    inst = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Crowd/Agents"))
    assert list(inst.GetIdsAttr().Get()) == truth.ids
    assert inst.GetPositionsAttr().GetTimeSamples() == list(range(7, 37))
    M = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(inst.GetPrim()))
    h = headings(truth.positions, truth.fps)
    for i in range(truth.n_frames):
        t = 7 + i
        world = np.array(inst.GetPositionsAttr().Get(t), float) @ M[:3, :3] + M[3, :3]
        here = truth.present[i]
        assert np.abs(world[here, :2] - truth.positions[i, here]).max() <= 1e-6
        assert set(inst.GetInvisibleIdsAttr().Get(t)) == {a for a, q in zip(truth.ids, here) if not q}
        q = np.array([[o.GetReal(), *o.GetImaginary()] for o in inst.GetOrientationsAttr().Get(t)])
        turn = 2 * np.arctan2(q[:, 3], q[:, 0])
        assert np.allclose(np.exp(1j * turn[here]), np.exp(1j * h[i, here]), atol=2e-3)
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Crowd/Trajectories"))
    assert list(curves.GetCurveVertexCountsAttr().Get()) == truth.present.sum(axis=0).tolist()


def test_usd_positions_are_float32_near_a_local_origin(tmp_path):
    """USD points are float32: /World is moved to the crowd, so a crowd at map
    coordinates keeps micrometres (without the origin: 6 cm at 5600 km)."""
    Usd, UsdGeom = pxr()
    P = np.array([[[500_000.25, 5_600_000.5], [500_010.0, 5_600_003.0]]] * 3)
    P[:, 0, 0] += np.arange(3) * 0.1
    m = Motion(P, [1, 2], 10)
    stage = Usd.Stage.Open(str(write_motion(m, tmp_path / "far.usda")))
    inst = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Crowd/Agents"))
    M = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(inst.GetPrim()))
    world = np.array(inst.GetPositionsAttr().Get(2), float) @ M[:3, :3] + M[3, :3]
    assert np.abs(world[:, :2] - P[2]).max() <= 1e-6


@pytest.mark.parametrize("suffix, magic", [(".usda", b"#usda"), (".usdc", b"PXR-USDC"), (".usd", b"PXR-USDC")])
def test_usd_file_format_follows_the_suffix(truth, tmp_path, suffix, magic):
    pxr()
    p = write_motion(truth, tmp_path / f"t{suffix}")
    assert p.read_bytes().startswith(magic)


def test_usd_obstacles_are_closed_meshes(truth, tmp_path):
    Usd, UsdGeom = pxr()
    obs = [ConvexPolygon([(0, 0), (2, 0), (2, 1), (0, 1)], name="wall"), Circle((5, 2), 0.5, name="pillar")]
    stage = Usd.Stage.Open(str(write_motion(truth, tmp_path / "o.usda", obstacles=obs)))
    for name, n_side in (("wall", 4), ("pillar", 32)):
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath(f"/World/Obstacles/{name}"))
        counts = list(mesh.GetFaceVertexCountsAttr().Get())
        idx = list(mesh.GetFaceVertexIndicesAttr().Get())
        assert counts == [n_side, n_side] + [4] * n_side
        edges = {}
        k = 0
        for c in counts:                                      # closed and consistently wound:
            f = idx[k:k + c]                                  # every directed edge once, its
            k += c                                            # reverse once
            for a, b in zip(f, f[1:] + f[:1]):
                edges[(a, b)] = edges.get((a, b), 0) + 1
        assert all(v == 1 for v in edges.values()) and all((b, a) in edges for a, b in edges)


@pytest.mark.parametrize("suffix", [".csv", ".txt", ".sqlite", ".usda"])
def test_writers_refuse_the_source_and_leave_no_temporary_files(truth, tmp_path, suffix):
    src = tmp_path / f"source{suffix}"
    src.write_bytes(b"original")
    m = Motion(truth.positions, truth.ids, truth.fps, 0, str(src))
    with pytest.raises(StvizError, match="refusing"):
        write_motion(m, src)
    assert src.read_bytes() == b"original" and os.listdir(tmp_path) == [src.name]


@pytest.mark.parametrize("suffix", [".txt", ".sqlite", ".usdc"])
def test_a_failed_write_leaves_the_old_file(truth, tmp_path, suffix):
    out = tmp_path / f"out{suffix}"
    out.write_bytes(b"old")

    def boom(done, total):
        if done:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_motion(truth, out, progress=boom)
    assert out.read_bytes() == b"old" and os.listdir(tmp_path) == [out.name]


@pytest.mark.parametrize("suffix", [".txt", ".sqlite", ".usdc"])
def test_progress_runs_to_the_total(suffix, tmp_path):
    m = read_motion(SCENES / "motions/battlefield.csv.xz", fps=30).window(0, 1000)
    seen = []
    write_motion(m, tmp_path / f"b{suffix}", progress=lambda d, n: seen.append((d, n)))
    assert seen[0] == (0, 1000) and seen[-1] == (1000, 1000) and len(seen) > 2
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))


def test_string_ids_are_numbered_and_named(truth, tmp_path):
    m = Motion(truth.positions, ["a:1", "a:2", "b:1", "b:2"], 10)
    back = read_motion(write_motion(m, tmp_path / "s.txt"))
    assert back.ids == ["a:1", "a:2", "b:1", "b:2"]            # the names, read back
    assert '#   3 "b:1"' in (tmp_path / "s.txt").read_text()
    con = sqlite3.connect(write_motion(m, tmp_path / "s.sqlite"))
    assert con.execute("SELECT name FROM stviz_agent_names WHERE id = 3").fetchone()[0] == "b:1"
    con.close()


def test_unknown_suffix_is_named(truth, tmp_path):
    with pytest.raises(StvizError, match=r"out.xyz: unknown output format '.xyz'"):
        write_motion(truth, tmp_path / "out.xyz")
