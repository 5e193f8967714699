"""A pin or drag outside the walkable area: an error naming the individual and
frame, or with --clamp (apply, view) moved to the nearest point a body radius
inside and reported; a drag into a hole then ends on the hole's boundary at
body radius."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from solver.errors import StvizError
from solver.io import read_motion
from solver.io.jupedsim import write_jupedsim
from solver.motion import Motion
from solver.post.walls import WalkableArea
from solver.scene.document import load_scene
from solver.scene.replay import run_scene
from stviz.cli import main

pytest.importorskip("pedpy")

HALL = "POLYGON ((0 0, 20 0, 20 6, 10 6, 10 12, 0 12, 0 0), (4 2, 6 2, 6 4, 4 4, 4 2))"
SCENE = """
[scene]
name = "hall"
threshold = 0.5
sample_every = 5

[[clips]]
name = "hall"
source = "hall.sqlite"

[[constraints]]
op = "pin"
agent = 1
frame = 0

[[constraints]]
op = "drag"
agent = 1
frame = 70
at = [5.2, 3.9]
{post}
"""
POST = """
[[post]]
op = "postprocess"
timewarp = false
"""


@pytest.fixture
def hall(tmp_path):
    P = np.zeros((161, 2, 2))
    P[:, :, 0] = np.linspace(1, 17, 161)[:, None]
    P[:, 0, 1], P[:, 1, 1] = 1.0, 5.0
    write_jupedsim(Motion(P, [1, 2], 10.0), tmp_path / "hall.sqlite", walkable_wkt=HALL)
    (tmp_path / "s.toml").write_text(SCENE.format(post=POST))
    return tmp_path


def test_a_drag_into_the_pillar_is_named(hall):
    with pytest.raises(StvizError, match=r"s\.toml: constraints: the drag of individual 1 at frame 70 "
                                         r"puts it at \(5\.2, 3\.9\), outside the walkable area.*--clamp"):
        run_scene(load_scene(hall / "s.toml"))


def test_clamp_moves_it_to_the_pillars_edge_at_body_radius(hall):
    scene = load_scene(hall / "s.toml")
    scene.clamp = True
    res = run_scene(scene)
    note, = res.stage.notes
    assert "the drag of individual 1 at frame 70 moved from (5.2, 3.9) to (5.2, 4.251)" in note
    m = res.motion
    z = m.positions[70, 0, 0] + 1j * m.positions[70, 0, 1]
    area = WalkableArea(shapely.from_wkt(HALL))
    assert np.isclose(area.signed_distance(np.array([z]))[0], 0.25 + 1e-3, atol=1e-9)   # on the hole's edge + r
    assert np.isclose(z, 5.2 + 4.251j)
    assert res.post[0]["result"].ok and res.post[0]["result"].frames_ok


def test_the_commands_refuse_or_clamp_and_say_so(hall, capsys):
    out = hall / "out.csv"
    assert main(["apply", str(hall / "s.toml"), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the drag of individual 1 at frame 70" in err[0] and not out.exists()
    assert main(["apply", str(hall / "s.toml"), "-o", str(out), "--clamp"]) == 0
    err = capsys.readouterr().err
    assert "--clamp: the drag of individual 1 at frame 70 moved from (5.2, 3.9) to (5.2, 4.251)" in err
    back = read_motion(out, fps=10)
    row = list(range(back.frame0, back.frame0 + back.n_frames)).index(70)
    assert np.allclose(back.positions[row, back.ids.index(1)], [5.2, 4.251], atol=1e-6)


def test_without_post_a_clamped_point_inside_is_left_alone(hall):
    (hall / "s.toml").write_text(SCENE.format(post="").replace("[5.2, 3.9]", "[8.0, 3.0]"))
    scene = load_scene(hall / "s.toml")
    scene.clamp = True
    assert run_scene(scene).stage.notes == []
