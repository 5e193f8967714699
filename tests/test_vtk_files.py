"""stviz.vtk_files: the replace-safe writer's own API -- vtk_bytes serializes a
mesh that reads back equal; write_file never writes over an existing file;
write_single and write_indexed give files pyvista reads back equal, the
index naming blocks only in our marked, versioned folder; a second write
leaves one version; referenced_versions reads the index; check_block_folder
refuses a folder stviz did not make."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver.errors import StvizError  # noqa: E402
from stviz.vtk_files import (CONTAINER_MARK, VERSION_MARK, VERSION_PREFIX, check_block_folder,  # noqa: E402
                             collection_xml, container_of, multiblock_xml, referenced_versions,
                             vtk_bytes, write_file, write_indexed, write_single)


def _mesh(shift=0.0, n=7):
    rng = np.random.default_rng(n)
    m = pv.PolyData(rng.normal(size=(n, 3)) + shift)
    m.point_data["agent_id"] = np.arange(n, dtype=np.int64)
    return m


def test_vtk_bytes_read_back_equal(tmp_path):
    m = _mesh()
    data = vtk_bytes(m, "probe")
    assert data.startswith(b"<?xml") and data.rstrip().endswith(b"</VTKFile>")
    (tmp_path / "m.vtp").write_bytes(data)
    back = pv.read(tmp_path / "m.vtp")
    assert np.array_equal(back.points, m.points)
    assert np.array_equal(back.point_data["agent_id"], m.point_data["agent_id"])


def test_write_file_never_writes_over_a_file(tmp_path):
    p = tmp_path / "x.vtp"
    write_file(p, b"new")
    assert p.read_bytes() == b"new"
    with pytest.raises(StvizError, match="cannot write"):
        write_file(p, b"other")
    assert p.read_bytes() == b"new"


def test_write_single_replaces_the_target_of_a_link_and_reads_back(tmp_path):
    real = tmp_path / "real.vtp"
    real.write_bytes(b"old")
    link = tmp_path / "link.vtp"
    link.symlink_to(real)
    assert write_single(link, _mesh(1.0)) == link
    assert link.is_symlink() and np.array_equal(pv.read(real).points, _mesh(1.0).points)


def test_write_indexed_names_blocks_in_one_marked_version_folder(tmp_path):
    path = tmp_path / "scene.vtm"
    names = ["a", "b"]
    for shift in (0.0, 5.0):                            # the second replaces the first
        blocks = [(f"{n}.vtp", _mesh(shift + k, 5 + k)) for k, n in enumerate(names)]
        assert write_indexed(path, blocks, lambda files: multiblock_xml(names, files)) == path
    folder = container_of(path)
    assert folder == tmp_path / "scene.vtm.d" and (folder / CONTAINER_MARK).is_file()
    versions = [p for p in folder.iterdir() if p.name.startswith(VERSION_PREFIX)]
    assert len(versions) == 1 and (versions[0] / VERSION_MARK).is_file()
    assert referenced_versions(path, folder) == {versions[0].name}
    back = pv.read(path)
    assert list(back.keys()) == names
    for k, n in enumerate(names):
        assert np.array_equal(back[n].points, _mesh(5.0 + k, 5 + k).points)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.vtm", "scene.vtm.d"]


def test_collection_xml_times_each_file(tmp_path):
    root = ET.fromstring(collection_xml([0.5, 1.0, 1.5], ["d/v/f0.vtp", "d/v/f1.vtp", "d/v/f2.vtp"]))
    ds = [el for el in root.iter() if el.get("file")]
    assert [(float(e.get("timestep")), e.get("file")) for e in ds] == \
        [(0.5, "d/v/f0.vtp"), (1.0, "d/v/f1.vtp"), (1.5, "d/v/f2.vtp")]


def test_referenced_versions_of_a_missing_or_unreadable_index(tmp_path):
    folder = tmp_path / "i.pvd.d"
    assert referenced_versions(tmp_path / "i.pvd", folder) == set()
    (tmp_path / "i.pvd").write_text("<not xml")
    assert referenced_versions(tmp_path / "i.pvd", folder) is None


def test_a_block_folder_stviz_did_not_make_is_refused_and_kept(tmp_path):
    path = tmp_path / "scene.vtm"
    check_block_folder(path)                             # nothing there: fine
    mine = container_of(path)
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(StvizError, match="was not made by stviz"):
        check_block_folder(path)
    with pytest.raises(StvizError, match="was not made by stviz"):
        write_indexed(path, [("a.vtp", _mesh())], lambda f: multiblock_xml(["a"], f))
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"] and not path.exists()
    other = tmp_path / "other.vtm"
    container_of(other).write_text("a file")
    with pytest.raises(StvizError, match="is not a folder"):
        check_block_folder(other)

