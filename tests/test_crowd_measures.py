"""Crowd measures: equal to PedPy run directly on the exported file, and
independent oracles for density and for the speed-density check."""

import numpy as np
import pytest

from conftest import SCENES
from solver.motion import Motion
from solver.post.obstacles import ConvexPolygon
from solver.scene.crowd_measures import (CUTOFF, compare_fundamental_diagrams, crowd_measures,
                                   measurement_area, review_measures)
from solver.io.walkable import walkable_polygon

pedpy = pytest.importorskip("pedpy")
shapely = pytest.importorskip("shapely")


@pytest.fixture(scope="module")
def bumping_result():
    from solver.scene.replay import run_scene
    from solver.scene.document import load_scene
    return run_scene(load_scene(SCENES / "bumping.toml"))


def test_review_measures_equal_pedpy_called_on_the_exported_file(bumping_result, tmp_path):
    edited = bumping_result.motion
    r = review_measures(bumping_result.original, edited)
    mine = r["edited"]
    # PedPy alone, from the JuPedSim file written with the same walkable area
    p = tmp_path / "edited.sqlite"
    from solver.io.jupedsim import write_jupedsim
    write_jupedsim(edited, p, walkable_wkt=r["walkable_wkt"])
    traj = pedpy.load_trajectory_from_jupedsim_sqlite(trajectory_file=p)
    walkable = pedpy.load_walkable_area_from_jupedsim_sqlite(trajectory_file=p)
    area = pedpy.MeasurementArea(r["area"])
    frames = np.arange(0, edited.n_frames, mine["every"])      # the file counts frames from 0
    speed = pedpy.compute_individual_speed(traj_data=traj, frame_step=mine["frame_step"],
                                           speed_calculation=pedpy.SpeedCalculation.BORDER_SINGLE_SIDED)
    sub = pedpy.TrajectoryData(traj.data[traj.data.frame.isin(frames)][["id", "frame", "x", "y"]], 30)
    classic = pedpy.compute_classic_density(traj_data=sub, measurement_area=area)
    mean_speed = pedpy.compute_mean_speed_per_frame(
        traj_data=sub, individual_speed=speed[speed.frame.isin(frames)], measurement_area=area)
    cells = pedpy.compute_individual_voronoi_polygons(
        traj_data=sub, walkable_area=walkable, cut_off=pedpy.Cutoff(radius=CUTOFF, quad_segments=3))
    voronoi, _ = pedpy.compute_voronoi_density(individual_voronoi_data=cells, measurement_area=area)
    at = lambda df, col: df.set_index("frame")[col].reindex(frames).to_numpy()
    assert np.allclose(mine["classic_density"], at(classic, "density"), rtol=1e-12, atol=0)
    assert np.allclose(mine["voronoi_density"], at(voronoi, "density"), rtol=1e-9, atol=1e-12)
    assert np.allclose(mine["speed"], at(mean_speed, "speed"), rtol=1e-9, atol=1e-12)
    assert np.allclose(np.sort(mine["individual_density"]), np.sort(cells.density), rtol=1e-9)


def test_classic_density_counts_people_per_walkable_square_metre():
    # 6 people standing in a 4 m x 4 m area whose left quarter is an obstacle
    pts = np.array([[1.5, 1], [2.5, 1], [3.5, 1], [1.5, 3], [2.5, 3], [3.5, 3]])
    P = np.repeat(pts[None], 20, axis=0)
    m = Motion(P, list(range(1, 7)), 10)
    area = shapely.box(0, 0, 4, 4)
    wall = ConvexPolygon([(0, 0), (1, 0), (1, 4), (0, 4)])
    walk = walkable_polygon([m], [wall])
    out = crowd_measures(m, area=area, walkable=walk)
    assert out["walkable_m2"] == pytest.approx(12.0)
    assert np.allclose(out["classic_density"], 6 / 12.0) and np.all(out["count"] == 6)
    assert np.all(np.isclose(out["speed"], 0.0))


def test_a_motion_compared_with_itself_keeps_the_relation(bumping_result):
    m = bumping_result.original
    area, walk = measurement_area([m]), walkable_polygon([m])
    a = crowd_measures(m, area=area, walkable=walk)
    c = compare_fundamental_diagrams(a, a)
    assert c["kept"] and c["compared"] == 8 and np.nanmax(np.abs(c["shift"])) == 0


def test_walking_30_percent_faster_at_the_same_density_breaks_it(bumping_result):
    """Same paths played 1.3x faster: every individual speed is 1.3x and every
    density is unchanged, so each bin's relative shift is exactly 0.3."""
    m = bumping_result.original
    fast = Motion(m.positions, m.ids, m.fps * 1.3, m.frame0)
    area, walk = measurement_area([m]), walkable_polygon([m])
    a = crowd_measures(m, area=area, walkable=walk)
    # the same frames (every 15th) and the same +-8 frame speed window at 39 fps
    b = crowd_measures(fast, area=area, walkable=walk, sample_dt=15 / 39, speed_window=16 / 39)
    assert a["every"] == b["every"] and a["frame_step"] == b["frame_step"]
    c = compare_fundamental_diagrams(a, b)
    assert not c["kept"] and np.allclose(c["rel_shift"], 0.3)


def test_scene_measures_use_the_scenes_measurement_area(bumping_result):
    from solver.scene.crowd_measures import scene_measures, summary
    import dataclasses
    box = [[0.0, -4.0], [12.0, -4.0], [12.0, 4.0], [0.0, 4.0]]
    res = dataclasses.replace(bumping_result, scene=dataclasses.replace(bumping_result.scene,
                                                                         measurement_area=box))
    r = scene_measures(res)
    assert r["original"]["area_m2"] == pytest.approx(96.0)
    s = summary(r)
    assert s["area_m2"] == pytest.approx(96.0) and isinstance(s["speed_density"]["kept"], bool)


def test_review_measures_report_both_motions_in_one_area(bumping_result):
    r = review_measures(bumping_result.original, bumping_result.motion)
    assert r["original"]["area_m2"] == r["edited"]["area_m2"]
    k = len(r["original"]["frames"])
    assert all(len(r["original"][key]) == k for key in ("time", "count", "classic_density",
                                                           "voronoi_density", "speed", "local_density"))
    assert len(r["original"]["individual_density"]) == len(r["original"]["individual_speed"]) > 0
    assert r["comparison"]["compared"] >= 1
