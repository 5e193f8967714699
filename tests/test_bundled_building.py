"""The bundled building scene (issue 20, guide curves): a JuPedSim simulation
made by scenes/generate.py, committed as its SQLite file with the walls in its
geometry table; scenes/building.toml leads the group through room B along a
drawn spline, keeping its speed.  Measured: the source file's walkable area
(rooms, corridor, doors, a column), the path followed at the planes, each
follower's mean speed, the walls kept (samples and segments), the replay."""
import hashlib
import json
from importlib.util import find_spec

import numpy as np
import pytest

shapely = pytest.importorskip("shapely")

from solver.io import read_motion  # noqa: E402
from solver.scene.document import load_scene  # noqa: E402
from solver.scene.path import Curve  # noqa: E402
from solver.scene.replay import run_scene  # noqa: E402

from conftest import SCENES  # noqa: E402

SQLITE = SCENES / "motions" / "building.sqlite"


@pytest.fixture(scope="module")
def result():
    return run_scene(load_scene(SCENES / "building.toml"))


@pytest.fixture(scope="module")
def walkable():
    wkt = read_motion(SQLITE).meta["jupedsim"]["geometry_wkt"]
    return shapely.from_wkt(wkt)


def test_the_source_is_a_jupedsim_file_with_rooms_a_corridor_doors_and_a_column(walkable):
    meta = json.loads((SCENES / "motions" / "building.json").read_text())
    data = SQLITE.read_bytes()
    assert data.startswith(b"SQLite format 3") and len(data) < 300_000
    assert hashlib.sha256(data).hexdigest() == meta["sha256"]
    assert meta["simulator"] == "JuPedSim" and meta["format"] == "jupedsim"
    # two holes: the column, and the wall between room B's two doors
    assert walkable.geom_type == "Polygon" and len(walkable.interiors) == 2
    assert walkable.convex_hull.area > 1.25 * walkable.area                    # far from convex
    assert shapely.from_wkt(meta["walkable_wkt"]).equals(walkable)
    m = read_motion(SQLITE)
    assert m.fps == 10 and m.ids == list(range(1, 9)) and m.present.all()
    # the source walks room A -> its door -> the corridor, never into room B
    assert (m.positions[0, :, 0] < 10).all() and (m.positions[-1, :, 0] > 38).all()
    out_of_a = m.positions[..., 0] > 10.3
    assert out_of_a.any() and m.positions[..., 1][out_of_a].max() < 3.5


def test_the_group_follows_the_drawn_curve_within_0_1_m_at_every_plane(result):
    op = next(c for c in result.scene.constraints if c["op"] == "path")
    curve = Curve(op["points"], op["curve"])
    rec = result.post[-1]
    g, pr = rec["graph"], rec["result"]
    f = g.sample_frames + g.motion.frame0
    s = np.nonzero((f >= op["frames"][0]) & (f <= op["frames"][1]))[0]
    z = g.to_array(pr.positions)[s].mean(axis=1)            # after the postprocess
    assert len(s) == 35 and curve.distance(z[:, 0] + 1j * z[:, 1]).max() < 0.1
    # and in the written frames at the re-timed planes' times
    t = pr.times[s] * result.motion.fps - result.motion.frame0
    P = result.motion.positions
    k = np.clip(np.round(t).astype(int), 0, len(P) - 1)
    on = np.abs(t - k) < 1e-6                                # planes that fall on a frame
    c = P[k[on]].mean(axis=1)
    assert on.sum() >= 2 and curve.distance(c[:, 0] + 1j * c[:, 1]).max() < 0.1


def test_each_follower_keeps_its_mean_speed_within_5_percent_and_the_walk_takes_longer(result):
    rec = result.post[-1]
    g, pr = rec["graph"], rec["result"]
    src = result.composed.motion()
    s = np.arange(20, 55)                                    # the path's planes (frames 100..270)

    def speed(P, t):
        return np.hypot(*np.diff(P, axis=0).transpose(2, 0, 1)).sum(axis=0) / (t[-1] - t[0])

    new = speed(g.to_array(pr.positions)[s], pr.times[s])
    old = speed(src.positions[g.sample_frames[s]], g.times[s])
    assert np.abs(new / old - 1).max() < 0.05, new / old
    assert pr.times[54] - pr.times[20] > 1.2 * (g.times[54] - g.times[20])
    assert result.motion.n_frames > src.n_frames + 30


def test_nobody_comes_within_body_radius_of_a_wall_or_crosses_one(result, walkable):
    P = result.motion.positions
    r = result.scene.threshold / 2
    pts = shapely.points(P.reshape(-1, 2))
    assert shapely.within(pts, walkable).all()
    assert shapely.distance(pts, walkable.boundary).min() >= r
    seg = shapely.linestrings(np.stack([P[:-1], P[1:]], axis=2).reshape(-1, 2, 2))
    assert shapely.within(seg, walkable.buffer(-r + 1e-6)).all()          # segments, not samples


def test_the_building_scene_replays_bit_for_bit(result):
    again = run_scene(load_scene(SCENES / "building.toml"))
    assert np.array_equal(again.motion.positions, result.motion.positions)


@pytest.mark.skipif(find_spec("jupedsim") is None, reason="JuPedSim not installed (pip install 'stviz[sim]')")
def test_generate_writes_the_committed_bytes_again(tmp_path):
    import importlib.util
    spec = importlib.util.spec_from_file_location("stviz_generate", SCENES / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    import sys
    sys.modules["stviz_generate"] = gen                 # its dataclasses look their module up
    try:
        spec.loader.exec_module(gen)
    finally:
        sys.modules.pop("stviz_generate", None)
    r = gen.generate(gen.SCENES["building"], tmp_path)
    assert (tmp_path / "building.sqlite").read_bytes() == SQLITE.read_bytes(), r
