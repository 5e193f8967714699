"""stviz.vtk_export: what it writes reads back (pyvista.read) equal to what it
was given -- the space-time vertices at the session's positions and z = (t -
t0) x time_scale in .vtp and .vtm, each frame of a .pvd at the motion's
positions with its velocity and time -- with the documented arrays, and a
wrong suffix or nothing to write refused."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.dev.synth import marching_group  # noqa: E402
from solver.errors import StvizError  # noqa: E402
from solver.graph import MotionGraph  # noqa: E402
from solver.motion import Motion  # noqa: E402
from stviz.spacetime import DrawOptions  # noqa: E402
from stviz.vtk_export import (POINT_ARRAYS, agent_numbers, motion_frames, spacetime_meshes,  # noqa: E402
                              write_pvd, write_vtk)


@pytest.fixture(scope="module")
def graph():
    m = marching_group(4, 31, fps=10, path="s", spacing=2.0).with_(frame0=100)
    return MotionGraph(m, sample_every=5)


def _gappy():
    """Three individuals, 5 frames; 'b' absent in frame 3, string ids."""
    P = np.zeros((5, 3, 2))
    P[:, 0] = np.column_stack([np.arange(5.0), np.zeros(5)])
    P[:, 1] = np.column_stack([np.zeros(5), 2 * np.arange(5.0)])
    P[:, 2] = [[1.0, 1.0]] * 5
    P[3, 1] = np.nan
    return Motion(P, ["a", "b", "c"], 2.0, frame0=10)


def test_agent_numbers_are_the_integer_ids_else_one_to_n(graph):
    assert agent_numbers(graph.motion).tolist() == [int(a) for a in graph.motion.ids]
    assert agent_numbers(_gappy()).tolist() == [1, 2, 3]


def test_vertex_arrays_follow_the_graph(graph):
    g = graph
    z = g.pos - 0.5j
    v = spacetime_meshes(g, z, options=DrawOptions(time_scale=3.0))["vertices"]
    assert set(POINT_ARRAYS) <= set(v.point_data)
    assert np.array_equal(v.point_data["agent_index"], g.vagent)
    assert np.array_equal(v.point_data["agent_id"], np.asarray(g.ids)[g.vagent])
    assert np.allclose(v.point_data["frame"], 100 + g.times[g.vsample] * 10)
    assert np.allclose(v.points[:, 2], (g.times[g.vsample] - g.times[0]) * 3.0)
    assert v.field_data["frame0"][0] == 100 and v.field_data["time_scale"][0] == 3.0
    planes = spacetime_meshes(g)["planes"]
    assert np.all(planes.point_data["agent_index"] == -1) and np.all(planes.point_data["agent_id"] == -1)


@pytest.mark.parametrize("suffix", [".vtp", ".vtm"])
def test_written_vertices_read_back_at_the_positions(graph, tmp_path, suffix):
    g = graph
    z = g.pos + (0.25 + 1.0j)
    meshes = spacetime_meshes(g, z, options=DrawOptions(time_scale=2.0))
    out = write_vtk(meshes, tmp_path / f"scene{suffix}")
    back = pv.read(out)
    if suffix == ".vtm":
        assert list(back.keys()) == list(meshes)
        v = back["vertices"]
    else:
        names = list(back.field_data["part_names"])
        k = names.index("vertices")
        v = back.extract_cells(np.nonzero(back.cell_data["part"] == k)[0])
        assert set(POINT_ARRAYS) <= set(back.point_data)
    xy = v.points[:, 0] + 1j * v.points[:, 1]
    order = np.argsort(v.point_data["time_s"] * 1000 + v.point_data["agent_index"], kind="stable")
    want = np.argsort(g.times[g.vsample] * 1000 + g.vagent, kind="stable")
    assert np.allclose(xy[order], z[want], atol=1e-5)
    assert np.allclose(v.points[order, 2], ((g.times[g.vsample] - g.times[0]) * 2.0)[want], atol=1e-5)


def test_wrong_suffix_or_nothing_is_refused(graph, tmp_path):
    meshes = spacetime_meshes(graph)
    for name in ("scene.vtk", "scene.csv", "scene.pvd"):
        with pytest.raises(StvizError, match="written as .vtm or .vtp"):
            write_vtk(meshes, tmp_path / name)
    with pytest.raises(StvizError, match="nothing to write"):
        write_vtk({}, tmp_path / "scene.vtp")
    with pytest.raises(StvizError, match="ends in .pvd"):
        write_pvd(graph.motion, tmp_path / "motion.vtm")
    empty = Motion(np.zeros((0, 2, 2)), [1, 2], 10.0)
    with pytest.raises(StvizError, match="nothing to write"):
        write_pvd(empty, tmp_path / "motion.pvd")
    assert list(tmp_path.iterdir()) == []


def test_motion_frames_hold_the_present_individuals_velocity_and_time():
    m = _gappy()
    frames = list(motion_frames(m, agents={"height": np.array([1.6, 1.7, 1.8])}))
    assert len(frames) == 5
    for f, mesh in enumerate(frames):
        w = pv.wrap(mesh)
        present = np.nonzero(~np.isnan(m.positions[f, :, 0]))[0]
        assert np.array_equal(w.point_data["agent_index"], present)
        assert np.allclose(w.points[:, :2], m.positions[f, present]) and np.all(w.points[:, 2] == 0)
        assert np.allclose(w.point_data["height"], np.array([1.6, 1.7, 1.8])[present])
        assert w.field_data["frame"][0] == 10 + f and w.field_data["time_s"][0] == pytest.approx((10 + f) / 2)
    v0 = pv.wrap(frames[0]).point_data["velocity"]
    assert np.allclose(v0, [[2.0, 0, 0], [0, 4.0, 0], [0, 0, 0]])
    v2 = pv.wrap(frames[2]).point_data["velocity"]
    assert np.allclose(v2[1], 0)                           # the next frame is missing: 0
    # the last frame repeats the one before (b's is 0: absent in frame 3)
    assert np.allclose(pv.wrap(frames[4]).point_data["velocity"], [[2.0, 0, 0], [0, 0, 0], [0, 0, 0]])


def test_the_pvd_reads_back_frame_by_frame(tmp_path):
    m = _gappy()
    out = write_pvd(m, tmp_path / "motion.pvd")
    reader = pv.get_reader(out)
    assert np.allclose(reader.time_values, (10 + np.arange(5)) / 2.0)
    for f, t in enumerate(reader.time_values):
        reader.set_active_time_value(t)
        w = reader.read()[0]
        present = np.nonzero(~np.isnan(m.positions[f, :, 0]))[0]
        assert np.allclose(w.points[:, :2], m.positions[f, present])
        assert np.array_equal(w.point_data["agent_id"], present + 1)
