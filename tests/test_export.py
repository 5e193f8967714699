"""`stviz export SCENE -o OUT` and the VTK export of the space-time meshes."""
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, SCENES
from solver.graph import MotionGraph
from solver.io import read_motion
from solver.post.obstacles import Circle, ConvexPolygon
from solver.scene.replay import run_scene
from solver.scene.document import load_scene
from stviz.cli import main

pedpy = pytest.importorskip("pedpy")
pv = pytest.importorskip("pyvista")

FIXTURES = ROOT / "tests" / "data" / "pedpy_formats"


@pytest.fixture(scope="module")
def bumping_motion():
    return run_scene(load_scene(SCENES / "bumping.toml")).motion


@pytest.mark.parametrize("suffix", [".csv", ".txt", ".sqlite"])
def test_export_writes_the_scenes_result_by_suffix(bumping_motion, tmp_path, capsys, suffix):
    out = tmp_path / f"bumping{suffix}"
    assert main(["export", str(SCENES / "bumping.toml"), "-o", str(out)]) == 0
    back = read_motion(out, fps=30 if suffix == ".csv" else None)
    assert back.fps == 30 and back.ids == bumping_motion.ids
    assert np.abs(back.positions - bumping_motion.positions).max() <= 1e-6
    assert f"wrote {out}" in capsys.readouterr().out


def test_export_to_usd_holds_the_obstacles_and_reports_progress(tmp_path, capsys):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom
    out = tmp_path / "battlefield.usdc"
    assert main(["export", str(SCENES / "battlefield.toml"), "-o", str(out)]) == 0
    stage = Usd.Stage.Open(str(out))
    assert stage.GetPrimAtPath("/World/Obstacles/obstacle_0").IsA(UsdGeom.Mesh)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 3957)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "writing" in ln]
    assert len(lines) >= 3 and lines[-1].endswith("100% (3958/3958 frames)")


def test_export_of_a_trajectory_file_in_another_tools_format(tmp_path):
    out = tmp_path / "from_viswalk.csv"
    assert main(["export", str(FIXTURES / "viswalk.att"), "-o", str(out)]) == 0
    truth = read_motion(FIXTURES / "truth.csv", fps=10)
    assert np.array_equal(read_motion(out, fps=10).positions, truth.positions, equal_nan=True)


def test_export_errors_are_one_line_and_exit_2(tmp_path, capsys):
    src = tmp_path / "run.txt"
    src.write_bytes((FIXTURES / "pedpy.txt").read_bytes())
    cases = [(["export", str(src), "-o", str(src)], "refusing to write over a file this command read"),
             (["export", str(src), "-o", str(tmp_path / "x.obj")], "unknown output format '.obj'"),
             (["export", str(FIXTURES / "vadere_postvis.traj"), "-o", str(tmp_path / "v.csv")],
              "event-driven"),
             (["export", str(tmp_path / "nowhere.toml"), "-o", str(tmp_path / "n.csv")], "nowhere.toml")]
    for args, match in cases:
        assert main(args) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and match in err
    assert src.read_bytes() == (FIXTURES / "pedpy.txt").read_bytes()
    r = subprocess.run([sys.executable, "-m", "stviz", *cases[0][0]], capture_output=True, text=True,
                       cwd=ROOT)                      # the real process: status 2, no traceback
    assert r.returncode == 2 and "Traceback" not in r.stderr


# -- VTK ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_graph():
    m = read_motion(FIXTURES / "truth.csv", fps=10)
    return MotionGraph(m, sample_every=5)


def test_vtk_meshes_are_the_space_time_builders(small_graph):
    from stviz.spacetime import DrawOptions
    from stviz.vtk_export import spacetime_meshes
    g = small_graph
    obs = [Circle((5, 2), 0.5), ConvexPolygon([(0, 5), (1, 5), (1, 6)])]
    z = g.pos + 1.0                                   # "edited": everyone 1 m along x
    meshes = spacetime_meshes(g, z, obstacles=obs, options=DrawOptions(time_scale=2.0, axes=False))
    assert list(meshes) == ["edited_trajectories", "original_trajectories", "vertices", "formation_edges",
                            "motion_edges", "planes", "obstacles"]
    v = meshes["vertices"]
    assert np.allclose(v.points[:, 0] + 1j * v.points[:, 1], z)
    assert np.allclose(v.points[:, 2], (g.times[g.vsample] - g.times[0]) * 2.0)
    assert np.allclose(v.point_data["time_s"], g.times[g.vsample])
    assert list(v.field_data["agent_ids"]) == [str(a) for a in g.ids]
    for name in ("edited_trajectories", "original_trajectories"):
        t = meshes[name]
        assert t.n_points > g.V and set(np.unique(t.point_data["agent_index"])) == set(range(g.N))
        assert t.point_data["time_s"].min() == pytest.approx(g.times[0])
        assert t.point_data["time_s"].max() == pytest.approx(g.times[-1])
    shift = meshes["edited_trajectories"].points[:, 0].mean() - meshes["original_trajectories"].points[:, 0].mean()
    assert shift == pytest.approx(1.0)
    assert meshes["obstacles"].n_cells > 0 and np.all(meshes["obstacles"].point_data["agent_index"] == -1)


def test_vtm_and_vtp_read_back_in_vtk(small_graph, tmp_path):
    from stviz.vtk_export import spacetime_meshes, write_vtk
    meshes = spacetime_meshes(small_graph)
    for _ in range(2):                                 # the second write replaces the first
        write_vtk(meshes, tmp_path / "scene.vtm")
    write_vtk(meshes, tmp_path / "scene.vtp")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.vtm", "scene.vtm.d", "scene.vtp"]
    mb = pv.read(tmp_path / "scene.vtm")
    assert list(mb.keys()) == list(meshes)
    for name in meshes:
        assert mb[name].n_points == meshes[name].n_points
    one = pv.read(tmp_path / "scene.vtp")
    assert one.n_cells == sum(m.n_cells for m in meshes.values())
    names = list(one.field_data["part_names"])
    parts = one.cell_data["part"]
    assert [int((parts == k).sum()) for k in range(len(names))] == [meshes[n].n_cells for n in names]


def test_export_writes_vtm_of_a_scene(tmp_path):
    out = tmp_path / "bumping.vtm"
    assert main(["export", str(SCENES / "bumping.toml"), "-o", str(out)]) == 0
    mb = pv.read(out)
    assert "edited_trajectories" in mb.keys() and mb["edited_trajectories"].n_points > 0
