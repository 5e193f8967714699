"""Walkable areas in scenes: ``[scene] walkable`` (WKT or GeoJSON) and the
source's own geometry (JuPedSim), their precedence, the edit kept inside, and
the geometry written back equal."""
from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from solver.errors import StvizError
from solver.io import write_motion
from solver.io.jupedsim import read_jupedsim, write_jupedsim
from solver.motion import Motion
from solver.post.walls import WalkableArea
from solver.scene.document import load_scene
from solver.scene.replay import run_scene

pytest.importorskip("pedpy")

# an L-shaped hall with a square pillar at (4..6, 2..4)
HALL = ("POLYGON ((0 0, 20 0, 20 6, 10 6, 10 12, 0 12, 0 0), "
        "(4 2, 6 2, 6 4, 4 4, 4 2))")
R = 0.25


def walkers(frames=161, fps=10.0):
    """Two walk +x along y = 1 and y = 5 from x = 1 to x = 17 (clear of the pillar)."""
    P = np.zeros((frames, 2, 2))
    P[:, :, 0] = np.linspace(1, 17, frames)[:, None]
    P[:, 0, 1], P[:, 1, 1] = 1.0, 5.0
    return Motion(P, [1, 2], fps)


def scene_text(source="hall.sqlite", extra_scene="", drag=True, post=True, clip_extra=""):
    text = f"""
[scene]
name = "hall"
threshold = 0.5
sample_every = 5
{extra_scene}

[[clips]]
name = "hall"
source = "{source}"
{clip_extra}
"""
    if drag:   # person 1 at x = 8 (frame 70) lifted to y = 3.5: the frames at the pillar follow it in
        text += """
[[constraints]]
op = "pin"
agent = 1
frame = 0

[[constraints]]
op = "drag"
agent = 1
frame = 70
by = [0.0, 2.5]
"""
    if post:
        text += """
[[post]]
op = "postprocess"
timewarp = false
"""
    return text


@pytest.fixture
def hall(tmp_path):
    write_jupedsim(walkers(), tmp_path / "hall.sqlite", walkable_wkt=HALL)
    return tmp_path


def segments_clear(geom, z, r):
    """(F-1,) bool per individual path z (F,) complex: the segment between two
    frames lies in `geom` and at least r from its boundary (shapely, independently)."""
    ok = ~np.isnan(z[:-1]) & ~np.isnan(z[1:])
    a, b = z[:-1][ok], z[1:][ok]
    segs = shapely.linestrings(np.stack([np.stack([a.real, a.imag], 1), np.stack([b.real, b.imag], 1)], 1))
    return shapely.covered_by(segs, geom) & (shapely.distance(segs, geom.boundary) >= r - 1e-7)


def test_the_jupedsim_geometry_is_read_respected_and_written_back_equal(hall):
    back = read_jupedsim(hall / "hall.sqlite")
    assert shapely.from_wkt(back.meta["jupedsim"]["geometry_wkt"]).equals(shapely.from_wkt(HALL))
    (hall / "s.toml").write_text(scene_text())
    scene = load_scene(hall / "s.toml")
    assert isinstance(scene.walkable, WalkableArea) and scene.obstacles[-1] is scene.walkable
    assert "geometry" in scene.walkable.source and scene.walkable.radius is None
    res = run_scene(scene)
    # the edit alone walks person 1 into the pillar ...
    edited = res.stage.motion().positions
    z1 = edited[:, 0, 0] + 1j * edited[:, 0, 1]
    assert WalkableArea(shapely.from_wkt(HALL), radius=R).depth(z1).max() > 0.5
    # ... the postprocess keeps everyone r inside at every frame and between frames
    out = res.motion.positions
    geom = shapely.from_wkt(HALL)
    for n in range(out.shape[1]):
        z = out[:, n, 0] + 1j * out[:, n, 1]
        assert segments_clear(geom, z, R).all(), n
    pr = res.post[0]["result"]
    assert pr.ok and pr.frames_ok
    # written back: the same area, equal as WKT
    p = write_motion(res.motion, hall / "out.sqlite", obstacles=scene.obstacles)
    wkt = read_jupedsim(p).meta["jupedsim"]["geometry_wkt"]
    assert shapely.equals_exact(shapely.normalize(shapely.from_wkt(wkt)),
                                shapely.normalize(shapely.from_wkt(HALL)), tolerance=0)


def test_the_scene_key_wins_over_the_source_geometry(hall):
    (hall / "s.toml").write_text(scene_text(extra_scene='walkable = "POLYGON ((0 0, 30 0, 30 12, 0 12, 0 0))"',
                                            drag=False, post=False))
    scene = load_scene(hall / "s.toml")
    assert scene.walkable.geometry.equals(shapely.box(0, 0, 30, 12))
    assert scene.walkable.source == "scene WKT"
    assert sum(isinstance(o, WalkableArea) for o in scene.obstacles) == 1


def test_a_geojson_file_beside_the_scene(hall):
    fc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "a"}, "geometry": shapely.geometry.mapping(shapely.box(0, 0, 10, 8))},
        {"type": "Feature", "properties": {"name": "b"}, "geometry": shapely.geometry.mapping(shapely.box(10, 0, 20, 8))}]}
    (hall / "areas").mkdir()
    (hall / "areas" / "floor.geojson").write_text(json.dumps(fc))
    (hall / "s.toml").write_text(scene_text(extra_scene='walkable = "areas/floor.geojson"', drag=False, post=False))
    scene = load_scene(hall / "s.toml")
    assert np.isclose(scene.walkable.geometry.area, 160) and scene.walkable.source.endswith("floor.geojson")


def test_the_source_geometry_moves_with_its_clip(hall):
    (hall / "s.toml").write_text(scene_text(clip_extra="translation = [100.0, 0.0]", drag=False, post=False))
    scene = load_scene(hall / "s.toml")
    assert scene.walkable.geometry.equals(shapely.affinity.translate(shapely.from_wkt(HALL), 100, 0))


@pytest.mark.parametrize("walkable, msg", [
    ('"POLYGON ((0 0, 20 12, 20 0, 0 12, 0 0))"', r"\[scene\] walkable: not a valid polygon"),
    ('"POLYGON EMPTY"', r"\[scene\] walkable: the walkable area is empty"),
    ('"nowhere.geojson"', r"\[scene\] walkable: .*nowhere.geojson: no such GeoJSON file"),
    ('3', r"\[scene\] walkable: must be WKT text or a GeoJSON file name"),
])
def test_bad_scene_keys_are_named(hall, walkable, msg):
    (hall / "s.toml").write_text(scene_text(extra_scene=f"walkable = {walkable}", drag=False, post=False))
    with pytest.raises(StvizError, match=msg):
        load_scene(hall / "s.toml")


def test_an_area_that_leaves_the_starting_positions_outside_is_named(hall):
    # a walkable area away from where the source's people start: their first vertices are held
    (hall / "s.toml").write_text(scene_text(extra_scene='walkable = "POLYGON ((5 -1, 30 -1, 30 12, 5 12, 5 -1))"',
                                            drag=False))
    scene = load_scene(hall / "s.toml")
    with pytest.raises(StvizError, match=r"s.toml: the walkable area does not contain individual 1.s first position \(1, 1\) at frame 0 in the source \(2 individuals"):
        run_scene(scene)
