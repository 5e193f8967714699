"""The walkable area a source carries: a Vadere topography (the ``*.scenario``
Vadere writes beside ``postvis.traj``), a PDA file's wkt_geometry, a JuPedSim
geometry of several pieces; a broken topography is warned about by name."""
import json

import numpy as np
import pytest
import shapely

from solver.io.vadere import TopographyWarning, read_vadere
from solver.post.walls import source_walkable

pytest.importorskip("pedpy")

TRAJ = """#IDXSTART=1
pedestrianId simTime endTime-PID1 startX-PID1 startY-PID1 endX-PID1 endY-PID1
1 0.0 0.4 1.0 1.0 1.4 1.0
1 0.4 0.8 1.4 1.0 1.8 1.0
"""


def scenario(obstacles):
    return {"scenario": {"topography": {
        "attributes": {"bounds": {"x": 0.0, "y": 0.0, "width": 10.0, "height": 6.0},
                       "boundingBoxWidth": 0.5},
        "obstacles": obstacles}}}


PILLAR = {"id": 7, "shape": {"type": "RECTANGLE", "x": 4.0, "y": 2.0, "width": 1.0, "height": 2.0}}


@pytest.mark.filterwarnings("ignore::solver.io.vadere.ResampleWarning")
def test_a_vadere_topography_beside_the_trajectories_is_the_walkable_area(tmp_path):
    (tmp_path / "postvis.traj").write_text(TRAJ)
    (tmp_path / "hall.scenario").write_text(json.dumps(scenario([PILLAR])))
    m = read_vadere(tmp_path / "postvis.traj", fps=10)
    area = source_walkable(m, "vadere")
    expect = shapely.box(0.5, 0.5, 9.5, 5.5).difference(shapely.box(4, 2, 5, 4))
    assert area.geometry.equals(expect) and len(area.geometry.interiors) == 1


@pytest.mark.filterwarnings("ignore::solver.io.vadere.ResampleWarning")
def test_no_scenario_or_a_broken_one(tmp_path):
    (tmp_path / "postvis.traj").write_text(TRAJ)
    assert source_walkable(read_vadere(tmp_path / "postvis.traj", fps=10)) is None
    (tmp_path / "broken.scenario").write_text('{"scenario": {}}')
    with pytest.warns(TopographyWarning, match=r"broken\.scenario: its topography is not used"):
        m = read_vadere(tmp_path / "postvis.traj", fps=10)
    assert source_walkable(m) is None
    assert m.n_frames == 5                                     # the trajectories are read anyway


def test_a_jupedsim_geometry_of_two_pieces_is_kept(tmp_path):
    from solver.io.jupedsim import read_jupedsim, write_jupedsim
    from solver.motion import Motion
    two = "MULTIPOLYGON (((0 0, 5 0, 5 5, 0 5, 0 0)), ((6 0, 11 0, 11 5, 6 5, 6 0)))"
    P = np.array([[[1.0, 1.0], [7.0, 1.0]], [[1.5, 1.0], [7.5, 1.0]]])
    p = write_jupedsim(Motion(P, [1, 2], 10.0), tmp_path / "two.sqlite", walkable_wkt=two)
    area = source_walkable(read_jupedsim(p), "two.sqlite")
    assert area.geometry.geom_type == "MultiPolygon" and area.geometry.equals(shapely.from_wkt(two))


def test_a_pda_walkable_area_is_taken():
    from solver.motion import Motion
    m = Motion(np.zeros((2, 1, 2)), [1], 10.0, meta={"walkable_wkt": "POLYGON ((-1 -1, 1 -1, 1 1, -1 1, -1 -1))"})
    assert np.isclose(source_walkable(m).geometry.area, 4)
