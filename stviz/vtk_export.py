"""The space-time scene's meshes as VTK files for ParaView: ``.vtm`` (a
multiblock, one named block per mesh) or ``.vtp`` (one PolyData, the meshes
told apart by the cell array ``part``).

The meshes are the ones :class:`stviz.spacetime.SpaceTimeBuilder` draws
(built into a stand-in for the plotter, so no OpenGL window is made: an
export needs no rendering backend): ``edited_trajectories`` and
``original_trajectories`` (the space-time trajectories as the view draws them:
tubes, or polylines above stviz.spacetime.TUBES_UP_TO individuals), ``vertices``,
``formation_edges`` and ``motion_edges`` (the graph), ``planes`` (time plane
outlines) and ``obstacles`` (extruded along time).  Coordinates are the
scene's: x, y in metres, z = (t - t0) * time_scale.  Every mesh carries the
point array ``time_s`` (seconds, from z); the trajectory and graph meshes
also ``agent`` (index into the field array ``agent_ids``; -1 elsewhere).
Field data: ``time_scale``, ``t0``, ``fps``, ``part_names``.
"""
from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from solver.errors import StvizError
from solver.io.files import atomic_path, check_output

SUFFIXES = (".vtm", ".vtp")
#: blocks in file order, and the builder's mesh (or tube actor) each one is
PARTS = (("edited_trajectories", "edited"), ("original_trajectories", "original"),
         ("vertices", "vertices"), ("formation_edges", "formation_edges"),
         ("motion_edges", "motion_edges"),
         ("planes", "planes"), ("obstacles", "obstacles"))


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


def spacetime_meshes(graph, positions=None, original=None, obstacles=(), options=None) -> dict:
    """name -> pyvista.PolyData (copies) of the space-time scene of ``graph``
    (see SpaceTimeBuilder for ``positions``, ``original``, ``options``)."""
    import pyvista as pv

    from .spacetime import DrawOptions, SpaceTimeBuilder

    options = dataclasses.replace(options or DrawOptions(), axes=False, legend=False)  # no overlays
    b = SpaceTimeBuilder(_Collector(), graph, positions, obstacles, options, original=original)
    g = graph
    agent = np.asarray(g.vagent, np.int64)
    vtime = np.asarray(g.times, float)[g.vsample]
    for name in ("original", "motion_edges", "vertices", "formation_edges"):
        b.meshes[name].point_data["agent"] = agent      # the tube filter passes point data on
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
        if "agent" not in mesh.point_data:
            mesh.point_data["agent"] = np.full(mesh.n_points, -1, np.int64)
            mesh.point_data["time_s"] = float(g.times[0]) + mesh.points[:, 2] / b.time_scale
        for drop in [k for k in mesh.point_data if k not in ("agent", "time_s", "rgb")]:
            del mesh.point_data[drop]
        out[part] = mesh
    fields = {"time_scale": [b.time_scale], "t0": [float(g.times[0])], "fps": [g.motion.fps]}
    ids = np.array([str(a) for a in g.ids])
    for mesh in out.values():
        for k, v in fields.items():
            mesh.field_data[k] = np.asarray(v, float)
        mesh.field_data["agent_ids"] = ids
    return out


def write_vtk(meshes: dict, path) -> Path:
    """Write ``meshes`` (from :func:`spacetime_meshes`) to ``path`` (.vtm or .vtp).

    .vtp: one file, written atomically.  .vtm: the index file and a folder of
    the same stem holding one .vtp per block; the folder is swapped in first,
    then the index replaced, each with a rename, so a reader sees the old or
    the new scene (never a half-written block).
    """
    import pyvista as pv

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise StvizError(f"{path}: a VTK export ends in .vtm or .vtp")
    if not meshes:
        raise StvizError(f"{path}: nothing to write")
    check_output(path)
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
        for k in ("time_scale", "t0", "fps", "agent_ids"):
            merged.field_data[k] = blocks[0].field_data[k]
        merged.field_data["part_names"] = np.array(parts)
        with atomic_path(path) as tmp:
            merged.save(str(tmp))
        return path
    return _write_vtm(pv.MultiBlock(meshes), path)


def _write_vtm(block, path: Path) -> Path:
    folder = path.with_suffix("")
    if folder.exists() and not folder.is_dir():
        raise StvizError(f"{path}: its block folder {folder} exists and is not a folder")
    directory = path.parent if str(path.parent) else Path(".")
    try:
        work = Path(tempfile.mkdtemp(dir=directory, prefix=f".{path.stem}."))
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    old = None
    try:
        block.save(str(work / path.name))
        if folder.exists():
            old = directory / f"{work.name}.old"
            os.rename(folder, old)
        os.rename(work / folder.name, folder)
        os.replace(work / path.name, path)
    except OSError as exc:
        raise StvizError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    return path
