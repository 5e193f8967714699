"""The review's rule "nobody outside the walkable area": measured on the final
motion (frames and the steps between them) against the scene's area, with the
frames nearer a wall than the body radius in its note."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from solver.io.jupedsim import write_jupedsim
from solver.motion import Motion
from solver.scene.document import load_scene
from solver.scene.measures import walkable_measures
from solver.scene.replay import run_scene
from stviz.review.checks import judge

pytest.importorskip("pedpy")

SCENE = """
[scene]
name = "room"
threshold = 0.5
sample_every = 5
walkable = "{wkt}"

[[clips]]
name = "room"
source = "room.sqlite"
"""


def room(tmp_path, y=1.0, wkt="POLYGON ((0 0, 20 0, 20 6, 0 6, 0 0))"):
    P = np.zeros((41, 1, 2))
    P[:, 0, 0] = np.linspace(1, 17, 41)
    P[:, 0, 1] = y
    write_jupedsim(Motion(P, [1], 10.0), tmp_path / "room.sqlite")
    (tmp_path / "s.toml").write_text(SCENE.format(wkt=wkt))
    return load_scene(tmp_path / "s.toml")


def test_someone_walking_through_a_wall_fails_the_rule(tmp_path):
    # a wall across the room at x = 9.9 .. 10.1, from y = 0.5 up: the walker at y = 1 crosses it
    # between two frames (x = 9.8 -> 10.2), without a frame inside the wall
    wall = shapely.box(0, 0, 20, 6).difference(shapely.box(9.9, 0.5, 10.1, 6))
    scene = room(tmp_path, wkt=wall.wkt)
    res = run_scene(scene)
    w = walkable_measures(scene, res.composed.motion(), res.motion)
    assert w["outside_frames"] == 1 and w["first_outside"] == 22    # the step 22 -> 23 crosses
    assert w["source_outside_frames"] == 1
    rule = next(r for r in judge(_metrics(res), scene)[0] if r["name"] == "walkable")
    assert rule["passed"] is False and rule["value"] == 1 and "first at frame 22" in rule["note"]


def test_a_walk_near_the_wall_passes_and_is_noted(tmp_path):
    scene = room(tmp_path, y=0.2)                                   # 0.2 m from the wall, inside
    res = run_scene(scene)
    rule = next(r for r in judge(_metrics(res), scene)[0] if r["name"] == "walkable")
    assert rule["passed"] is True and rule["value"] == 0
    assert "41 frames have someone closer than the body radius 0.25 m" in rule["note"]
    assert not [r for r in judge(_metrics(res), scene)[0] if r["name"] == "obstacles"]


def _metrics(res):
    from solver.scene.measures import scene_metrics
    return scene_metrics(res)
