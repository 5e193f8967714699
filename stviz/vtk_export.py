"""The scene for ParaView: the space-time meshes as ``.vtm`` (a multiblock,
one named block per mesh) or ``.vtp`` (one PolyData, the meshes told apart by
the cell array ``part``), and the motion as a ``.pvd`` time series (one
PolyData of the individuals per frame, for ParaView's time slider).

The meshes are the ones :class:`stviz.spacetime.SpaceTimeBuilder` draws
(built into a stand-in for the plotter, so no OpenGL window is made: an
export needs no rendering backend): ``edited_trajectories`` and
``original_trajectories`` (the space-time trajectories as the view draws them:
tubes, or polylines above stviz.spacetime.TUBES_UP_TO individuals), ``vertices``,
``formation_edges`` and ``motion_edges`` (the graph), ``planes`` (time plane
outlines), ``obstacles`` (extruded along time) and ``walls`` (a walkable
area's walls along time, on every ring).  Coordinates are the
scene's: x, y in metres, z = (t - t0) * time_scale.  Every mesh carries the
point arrays ``time_s`` (seconds from the graph's first frame, from z; float64),
``frame`` (the frame number, as the other exports number frames: ``frame0 +
time_s * fps``; float64, fractional between frames), ``agent_id`` (the
individual's id; ids that are not all integers are 1..N in the order of the
field array ``agent_ids``) and ``agent_index`` (index into ``agent_ids``);
both -1 on the meshes of no individual (planes, obstacles).  Field data:
``time_scale``, ``t0``, ``fps``, ``frame0``, ``agent_ids``, ``part_names``.

Writing is replace-safe (:mod:`stviz.vtk_files`): a ``.vtm`` or ``.pvd``
index names its blocks in our own versioned folder ``NAME.vtm.d/v-*/``, and
the index is replaced by one rename once every block is on disk.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from solver.errors import StvizError

from . import vtk_files

SUFFIXES = (".vtm", ".vtp", ".pvd")
#: blocks in file order, and the builder's mesh (or tube actor) each one is
PARTS = (("edited_trajectories", "edited"), ("original_trajectories", "original"),
         ("vertices", "vertices"), ("formation_edges", "formation_edges"),
         ("motion_edges", "motion_edges"),
         ("planes", "planes"), ("obstacles", "obstacles"), ("walls", "walls"))
#: point arrays every mesh carries (the .vtp merge keeps only arrays all blocks share)
POINT_ARRAYS = ("agent_id", "agent_index", "time_s", "frame")


class _Collector:
    """Takes the place of a pyvista Plotter for SpaceTimeBuilder: keeps nothing,
    opens no window (the actors stay in the builder's ``actors``)."""
    window_size = (800, 600)

    def set_background(self, *args, **kw):
        pass

    def add_actor(self, actor, **kw):
        return actor

    def add_text(self, *args, **kw):
        from vtkmodules.vtkRenderingAnnotation import vtkCornerAnnotation
        return vtkCornerAnnotation()


def agent_numbers(motion) -> np.ndarray:
    """(N,) int64: the ids when all are integers, else 1..N (the USD and SQLite rule,
    solver.io.pedpy_data.integer_ids)."""
    from solver.io.pedpy_data import integer_ids
    return np.asarray(integer_ids(motion)[0], np.int64)


def spacetime_meshes(graph, positions=None, original=None, obstacles=(), options=None,
                     frame0=None) -> dict:
    """name -> pyvista.PolyData (copies) of the space-time scene of ``graph``
    (see SpaceTimeBuilder for ``positions``, ``original``, ``options``).
    ``frame0``: the frame number of the graph's first frame (default its
    motion's frame0)."""
    import pyvista as pv

    from .spacetime import DrawOptions, SpaceTimeBuilder

    options = dataclasses.replace(options or DrawOptions(), axes=False, legend=False)  # no overlays
    b = SpaceTimeBuilder(_Collector(), graph, positions, obstacles, options, original=original)
    g = graph
    frame0 = g.motion.frame0 if frame0 is None else int(frame0)
    fps = float(g.motion.fps)
    agent = np.asarray(g.vagent, np.int64)
    numbers = agent_numbers(g.motion)
    vtime = np.asarray(g.times, float)[g.vsample]
    for name in ("original", "motion_edges", "vertices", "formation_edges"):
        b.meshes[name].point_data["agent_index"] = agent   # the tube filter passes point data on
        b.meshes[name].point_data["time_s"] = vtime
    out = {}
    for part, name in PARTS:
        if name in ("edited", "original"):
            mapper = b.actors[name].GetMapper()
            mapper.GetInputAlgorithm().Update()           # the tube filter's output (or the lines)
            mesh = pv.wrap(mapper.GetInput()).copy()
        elif name in b.meshes:
            mesh = b.meshes[name].copy()
        else:
            continue                                      # no obstacles
        if "agent_index" not in mesh.point_data:
            mesh.point_data["agent_index"] = np.full(mesh.n_points, -1, np.int64)
            mesh.point_data["time_s"] = float(g.times[0]) + np.asarray(mesh.points[:, 2], float) / b.time_scale
        index = np.asarray(mesh.point_data["agent_index"], np.int64)
        time_s = np.asarray(mesh.point_data["time_s"], np.float64)
        for drop in [k for k in mesh.point_data if k != "rgb"]:
            del mesh.point_data[drop]
        mesh.point_data["agent_index"] = index
        mesh.point_data["agent_id"] = np.where(index >= 0, numbers[np.maximum(index, 0)], -1)
        mesh.point_data["time_s"] = time_s
        mesh.point_data["frame"] = frame0 + time_s * fps
        out[part] = mesh
    fields = {"time_scale": [b.time_scale], "t0": [float(g.times[0])], "fps": [fps],
              "frame0": [float(frame0)]}
    ids = np.array([str(a) for a in g.ids])
    for mesh in out.values():
        for k, v in fields.items():
            mesh.field_data[k] = np.asarray(v, float)
        mesh.field_data["agent_ids"] = ids
    return out


def write_vtk(meshes: dict, path) -> Path:
    """Write ``meshes`` (from :func:`spacetime_meshes`) to ``path`` (.vtm or .vtp).

    .vtp: one file, written atomically.  .vtm: the index file and its blocks
    in our versioned folder NAME.vtm.d/ (see :mod:`stviz.vtk_files`): a
    reader, a kill or a full disk sees the old export or the new one, and no
    folder stviz did not make is touched.
    """
    import pyvista as pv

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".vtm", ".vtp"):
        raise StvizError(f"{path}: the space-time meshes are written as .vtm or .vtp")
    if not meshes:
        raise StvizError(f"{path}: nothing to write")
    if suffix == ".vtp":
        parts = list(meshes)
        blocks = []
        for k, (name, mesh) in enumerate(meshes.items()):
            m = mesh.copy()
            m.cell_data["part"] = np.full(m.n_cells, k, np.int32)
            if "rgb" in m.point_data:
                del m.point_data["rgb"]                       # only the vertices have it
            blocks.append(m)
        merged = pv.merge(blocks, merge_points=False) if len(blocks) > 1 else blocks[0]
        lost = [k for k in POINT_ARRAYS if k not in merged.point_data]
        if lost:
            raise StvizError(f"{path}: merging the meshes lost the point arrays {', '.join(lost)}")
        for k in ("time_scale", "t0", "fps", "frame0", "agent_ids"):
            merged.field_data[k] = blocks[0].field_data[k]
        merged.field_data["part_names"] = np.array(parts)
        return vtk_files.write_single(path, merged)
    names = list(meshes)
    return vtk_files.write_indexed(
        path, [(f"{name}.vtp", meshes[name]) for name in names],
        lambda files: vtk_files.multiblock_xml(names, files))


def motion_frames(motion, agents=None):
    """One vtkPolyData per frame of ``motion`` (a generator): a vertex per individual
    present, at (x, y, 0), with point arrays ``agent_id`` (as
    :func:`agent_numbers`), ``agent_index``, ``velocity`` (m/s, (p[f+1] - p[f])
    * fps; the last frame repeats the one before, 0 where the next frame is
    missing) and any per-individual arrays in ``agents`` (name -> (N,) or
    (N, k)); field data ``frame`` (frame0 + row), ``time_s`` (frame / fps)
    and ``agent_ids``.  Built with VTK directly: pyvista's per-array checks
    took 4 ms a frame."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkPoints, vtkStringArray
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData

    F = motion.n_frames
    xy = motion.xy
    run, f_of = motion.run_index()                 # run by run: memory follows the samples
    vel = np.zeros((len(xy), 3))
    if F > 1 and len(xy) > 1:
        step = np.nan_to_num((xy[1:] - xy[:-1]) * motion.fps)
        same = run[:-1] == run[1:]
        vel[:-1, :2][same] = step[same]                       # to the next frame ...
        last = np.nonzero(f_of == F - 1)[0]                   # ... the last frame repeats the one before
        last = last[(last > 0) & (run[np.maximum(last - 1, 0)] == run[last])]
        vel[last, :2] = step[last - 1]
    order = motion.sample_order(run, f_of)          # by frame, then N order
    f_all = f_of[order]
    bounds = np.searchsorted(f_all, np.arange(F + 1))
    numbers = agent_numbers(motion)
    extra = {k: np.asarray(v) for k, v in (agents or {}).items()}

    ids = vtkStringArray()                         # one array, shared by every frame
    ids.SetName("agent_ids")
    for a in motion.ids:
        ids.InsertNextValue(str(a))

    def array(name, values):
        a = numpy_to_vtk(np.ascontiguousarray(values), deep=1)
        a.SetName(name)
        return a

    for f in range(F):
        k = order[bounds[f]:bounds[f + 1]]
        idx = run[k]
        xyz = np.zeros((len(idx), 3))
        xyz[:, :2] = xy[k]
        mesh = vtkPolyData()
        pts = vtkPoints()
        pts.SetData(array("Points", xyz))
        mesh.SetPoints(pts)
        cells = vtkCellArray()
        cells.SetData(numpy_to_vtk(np.arange(len(idx) + 1, dtype=np.int64), deep=1),
                      numpy_to_vtk(np.arange(len(idx), dtype=np.int64), deep=1))
        mesh.SetVerts(cells)
        pd = mesh.GetPointData()
        pd.AddArray(array("agent_id", numbers[idx]))
        pd.AddArray(array("agent_index", idx.astype(np.int64)))
        pd.AddArray(array("velocity", vel[k]))
        for k, v in extra.items():
            pd.AddArray(array(k, v[idx]))
        fd = mesh.GetFieldData()
        frame = motion.frame0 + f
        fd.AddArray(array("frame", np.array([frame], np.int64)))
        fd.AddArray(array("time_s", np.array([frame / motion.fps])))
        fd.AddArray(ids)
        yield mesh


def write_pvd(motion, path, agents=None) -> Path:
    """The motion as a ParaView time series: ``NAME.pvd`` naming one .vtp per frame
    (:func:`motion_frames`) at timestep = frame number / fps (seconds), the
    files in our versioned folder NAME.pvd.d/ (replace-safe as .vtm)."""
    path = Path(path)
    if path.suffix.lower() != ".pvd":
        raise StvizError(f"{path}: a ParaView time series ends in .pvd")
    if motion.n_frames == 0:
        raise StvizError(f"{path}: nothing to write")
    frames = motion_frames(motion, agents)
    width = len(str(motion.n_frames - 1))
    names = [f"frame_{f:0{width}d}.vtp" for f in range(motion.n_frames)]
    times = (motion.frame0 + np.arange(motion.n_frames)) / motion.fps
    return vtk_files.write_indexed(path, zip(names, frames),
                                   lambda files: vtk_files.collection_xml(times, files))
