"""JuPedSim: the committed simulated source motions, and the SQLite trajectory reader
(PedPy's loader behind solver.io.read_jupedsim)."""
import gzip
import hashlib
import json
import lzma
import math
import sqlite3

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from importlib.util import find_spec

from solver.errors import StvizError
from solver.io import read_jupedsim, read_motion

from conftest import SCENES

MOTIONS = SCENES / "motions"

# name -> (individuals, frames); Table 1 of the paper
EXPECTED = {"two_groups_bumping": (30, 450), "battlefield": (50, 3958)}


def sidecar(name):
    return json.loads((MOTIONS / f"{name}.json").read_text())


@pytest.fixture(scope="module")
def committed():
    """name -> (sidecar, Motion), each file read once."""
    out = {}
    for name in EXPECTED:
        meta = sidecar(name)
        out[name] = meta, read_motion(MOTIONS / meta["file"], fps=meta["fps"])
    return out


# ---------------------------------------------------------------------------
# committed motions
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", EXPECTED)
def test_committed_motion_loads_with_table1_counts(committed, name):
    meta, m = committed[name]
    n, f = EXPECTED[name]
    assert meta["fps"] == 30 and m.fps == 30
    assert m.positions.shape == (f, n, 2) == (meta["frames"], meta["individuals"], 2)
    assert m.frame0 == 0 and m.ids == list(range(1, n + 1))
    assert m.present.all()                                   # everyone in every frame
    assert np.isfinite(m.positions).all()
    assert np.array_equal(m.positions, np.round(m.positions, 3))   # 1 mm
    assert meta["simulator"] == "JuPedSim" and meta["seed"] == int(meta["seed"])


@pytest.mark.parametrize("name", EXPECTED)
def test_committed_files_are_small_and_match_their_sidecar(name):
    meta = sidecar(name)
    data = (MOTIONS / meta["file"]).read_bytes()
    assert len(data) < 1_000_000
    assert hashlib.sha256(data).hexdigest() == meta["sha256"]
    text = gzip.decompress(data) if meta["compression"] == "gzip" else lzma.decompress(data)
    assert hashlib.sha256(text).hexdigest() == meta["csv_sha256"]
    assert text.startswith(b"frame,agent,x,y\n")


@pytest.mark.parametrize("name", EXPECTED)
def test_committed_motion_walks_at_human_speeds_without_collisions(committed, name):
    meta, m = committed[name]
    step = np.hypot(*np.diff(m.positions, axis=0).transpose(2, 0, 1)) * m.fps   # (F-1, N) m/s
    per_agent = step.mean(axis=0)
    assert 0.5 < np.median(per_agent) < 2.0
    assert 0.5 < per_agent.min() and per_agent.max() < 2.0
    assert step.max() < 2.5                                  # nobody teleports
    r = meta["agent_parameters"]["radius"]
    closest = min(pdist(m.positions[f]).min() for f in range(0, m.n_frames, 10))
    assert closest > 2 * r - 0.05                            # bodies (nearly) never overlap


def test_two_groups_walk_towards_each_other_and_pass_through(committed):
    meta, m = committed["two_groups_bumping"]
    a = [m.index_of(i) for i in meta["groups"]["A"]]
    b = [m.index_of(i) for i in meta["groups"]["B"]]
    assert len(a) == len(b) == 15
    xa, xb = m.positions[:, a, 0].mean(axis=1), m.positions[:, b, 0].mean(axis=1)
    assert xa[0] < -5 and xb[0] > 5                          # start apart, facing each other
    assert xa[-1] > 3 and xb[-1] < -3                        # and end having passed through
    assert np.all(np.diff(xa) > 0) and np.all(np.diff(xb) < 0)


def _inside(points, polygon):
    """Even-odd rule: (M,) bool, points (M, 2) inside the closed ring polygon (K, 2)."""
    x, y = points[:, 0:1], points[:, 1:2]
    x0, y0 = polygon[:-1, 0], polygon[:-1, 1]
    x1, y1 = polygon[1:, 0], polygon[1:, 1]
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (crosses & (x < xc)).sum(axis=1) % 2 == 1


def test_battlefield_streams_along_the_s_corridor(committed):
    meta, m = committed["battlefield"]
    ring = np.array(meta["walkable"])
    pts = m.positions[::15].reshape(-1, 2)
    assert _inside(pts, ring).all()                          # inside the walkable corridor
    c = m.positions.mean(axis=1)                             # (F, 2) centroid of the stream
    path = np.hypot(*np.diff(c[::30], axis=0).T).sum()
    assert path > 100                                        # streams a long way ...
    assert c[-1, 1] - c[0, 1] > 60                           # ... through both bends of the S
    turn = np.unwrap(np.arctan2(*np.diff(c[::30], axis=0).T[::-1]))
    assert turn.max() - turn.min() > 0.8 * math.pi           # heading swings one way ...
    assert turn[-1] - turn.max() < -0.8 * math.pi or turn[-1] - turn.min() > 0.8 * math.pi  # ... and back
    spread = np.linalg.norm(m.positions - c[:, None], axis=2).max(axis=1)
    assert spread.max() < 40                                 # a dense stream, not scattered


# ---------------------------------------------------------------------------
# compressed text
# ---------------------------------------------------------------------------

CSV = "frame,agent,x,y\n0,1,0.5,1.25\n1,1,0.75,1.5\n"


@pytest.mark.parametrize("pack, suffix", [(lambda b: gzip.compress(b, mtime=0), "gz"),
                                          (lzma.compress, "xz")])
def test_compressed_text_reads_like_the_plain_file(tmp_path, pack, suffix):
    plain = tmp_path / "m.csv"
    plain.write_text(CSV)
    packed = tmp_path / f"m.csv.{suffix}"
    packed.write_bytes(pack(CSV.encode()))
    odd_name = tmp_path / "no_extension"                     # detected by magic, not by name
    odd_name.write_bytes(pack(CSV.encode()))
    ref = read_motion(plain, fps=10)
    for p in (packed, odd_name):
        m = read_motion(p, fps=10)
        assert np.array_equal(m.positions, ref.positions) and m.ids == ref.ids
    eth = tmp_path / f"e.txt.{suffix}"
    eth.write_bytes(pack(b"0 7 0.5 1.25\n10 7 0.75 1.5\n"))
    m = read_motion(eth)
    assert m.meta["format"] == "ethucy" and m.fps == 2.5 and m.ids == [7]
    assert m.positions[:, 0].tolist() == [[0.5, 1.25], [0.75, 1.5]]


def test_corrupt_gzip_is_a_stviz_error_naming_the_file(tmp_path):
    p = tmp_path / "broken.csv.gz"
    p.write_bytes(gzip.compress(CSV.encode())[:-12])
    with pytest.raises(StvizError, match="broken.csv.gz.*gzip"):
        read_motion(p, fps=10)


# ---------------------------------------------------------------------------
# JuPedSim SQLite (schema of jupedsim.SqliteTrajectoryWriter, database version 2),
# read through PedPy (the interop extra)
# ---------------------------------------------------------------------------

needs_pedpy = pytest.mark.skipif(find_spec("pedpy") is None, reason="pedpy (interop extra) not installed")

JPS_SCHEMA = (
    "CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL, "
    "pos_x REAL NOT NULL, pos_y REAL NOT NULL, ori_x REAL NOT NULL, ori_y REAL NOT NULL)",
    "CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE geometry(hash INTEGER NOT NULL, wkt TEXT NOT NULL)",
    "CREATE UNIQUE INDEX geometry_hash on geometry(hash)",
    "CREATE TABLE frame_data(frame INTEGER NOT NULL, geometry_hash INTEGER NOT NULL)",
    "CREATE INDEX frame_id_idx ON trajectory_data(frame, id)",
)
WKT = "POLYGON ((0 0, 10 0, 10 4, 0 4, 0 0))"

# agent 4 from frame 0 to 2, agent 9 from frame 1 to 3; JuPedSim writes the
# frame as iteration / every_nth_frame (a float) into the INTEGER column.
ROWS = [(0.0, 4, 1.0, 2.0), (1.0, 4, 1.125, 2.0), (1.0, 9, 8.0, 3.5), (2.0, 4, 1.25, 2.0625),
        (2.0, 9, 7.875, 3.5), (3.0, 9, 7.75, 3.25)]


def make_db(path, rows=ROWS, meta=(("version", 2), ("fps", 12.5)), schema=JPS_SCHEMA):
    con = sqlite3.connect(path)
    for stmt in schema:
        con.execute(stmt)
    if meta is not None:
        con.executemany("INSERT INTO metadata VALUES(?, ?)", meta)
    if any("geometry(" in s for s in schema):
        con.execute("INSERT INTO geometry VALUES(?, ?)", (123, WKT))
    con.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, 1.0, 0.0)", rows[::-1])
    con.commit()
    con.close()
    return path


@needs_pedpy
def test_sqlite_reader_gives_exact_positions_ids_and_fps(tmp_path):
    db = make_db(tmp_path / "run.sqlite")
    m = read_jupedsim(db)
    assert m.fps == 12.5 and m.frame0 == 0 and m.ids == [4, 9]
    nan = math.nan
    want = [[[1.0, 2.0], [nan, nan]], [[1.125, 2.0], [8.0, 3.5]],
            [[1.25, 2.0625], [7.875, 3.5]], [[nan, nan], [7.75, 3.25]]]
    assert np.array_equal(m.positions, np.array(want), equal_nan=True)
    assert m.meta["format"] == "jupedsim" and m.meta["jupedsim"]["fps"] == 12.5
    import shapely                                            # PedPy normalizes the ring's order
    assert shapely.from_wkt(m.meta["jupedsim"]["geometry_wkt"]).equals(shapely.from_wkt(WKT))
    assert m.source == str(db)


@needs_pedpy
def test_read_motion_dispatches_sqlite_by_magic_or_format(tmp_path):
    db = make_db(tmp_path / "looks_like.csv")                # the name does not matter
    ref = read_jupedsim(db)
    for m in (read_motion(db), read_motion(db, format="jupedsim")):
        assert m.meta["format"] == "jupedsim"
        assert np.array_equal(m.positions, ref.positions, equal_nan=True) and m.ids == ref.ids
    assert read_motion(db, fps=12.5).fps == 12.5             # a given fps must agree with the file
    with pytest.raises(StvizError, match="fps=30 given, but the file says 12.5"):
        read_motion(db, fps=30)


@needs_pedpy
def test_sqlite_frames_need_not_start_at_zero(tmp_path):
    rows = [(f + 5, 1, 0.5 * f, 0.0) for f in range(4)]
    m = read_jupedsim(make_db(tmp_path / "late.sqlite", rows=rows))
    assert m.frame0 == 5 and m.positions[:, 0, 0].tolist() == [0.0, 0.5, 1.0, 1.5]


@needs_pedpy
def test_sqlite_gap_is_an_error_unless_interpolated(tmp_path):
    # agent 2 walks every frame (so the stride is 1); agent 1 misses frame 1
    rows = [(0, 1, 0.0, 0.0), (2, 1, 1.0, 2.0)] + [(f, 2, 5.0, f) for f in range(3)]
    db = make_db(tmp_path / "gap.sqlite", rows=rows)
    with pytest.raises(StvizError, match=r"gap.sqlite.*individual 1 is missing"):
        read_jupedsim(db)
    m = read_motion(db, interpolate=True)
    assert m.positions[1, 0].tolist() == [0.5, 1.0]


@needs_pedpy
# PedPy's own messages (one line, after "cannot read JuPedSim file:"), and ours
@pytest.mark.parametrize("schema, rows, meta, fps, match", [
    (("CREATE TABLE people (a INTEGER)",), [], None, None, "not contain a 'trajectory_data' table"),
    (("CREATE TABLE trajectory_data (frame INTEGER, id INTEGER, x REAL, y REAL, "
      "ori_x REAL, ori_y REAL)", "CREATE TABLE metadata(key TEXT, value TEXT)"),
     ROWS, (("fps", 10),), None, "JuPedSim file: .*'trajectory_data'"),  # no pos_x: PedPy says no table
    (JPS_SCHEMA, [], (("fps", 10),), None, "seems to be empty"),
    (JPS_SCHEMA, ROWS, (("version", 2),), None, "not include a frame rate"),
    (JPS_SCHEMA, ROWS, (("fps", "fast"),), None, "could not convert string to float: 'fast'"),
    (JPS_SCHEMA, ROWS, (("fps", 0),), None, "fps must be > 0"),
    (JPS_SCHEMA, ROWS + [(2, 9, 0.0, 0.0)], (("fps", 10),), None, "duplicate rows for individual 9 at frame 2"),
    (JPS_SCHEMA, [(0.5, 1, 0.0, 0.0)], (("fps", 10),), None, "frame 0.5 is not an integer"),
    (JPS_SCHEMA, ROWS, (("fps", 10),), -1, "fps must be > 0"),
])
def test_bad_sqlite_is_a_stviz_error_naming_the_file(tmp_path, schema, rows, meta, fps, match):
    db = tmp_path / "bad.sqlite"
    con = sqlite3.connect(db)
    for stmt in schema:
        con.execute(stmt)
    if meta is not None:
        con.executemany("INSERT INTO metadata VALUES(?, ?)", meta)
    if rows:
        con.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, 1.0, 0.0)", rows)
    con.commit()
    con.close()
    for read in (lambda: read_jupedsim(db, fps=fps), lambda: read_motion(db, fps=fps)):
        with pytest.raises(StvizError, match=match) as e:
            read()
        assert str(db) in str(e.value) and "\n" not in str(e.value)


@needs_pedpy
def test_non_sqlite_files_are_not_jupedsim_files(tmp_path):
    text = tmp_path / "plain.csv"
    text.write_text(CSV)
    with pytest.raises(StvizError, match="plain.csv.*not an SQLite database"):
        read_jupedsim(text)
    with pytest.raises(StvizError, match="plain.csv.*not an SQLite database"):
        read_motion(text, format="jupedsim")
    fake = tmp_path / "fake.sqlite"
    fake.write_bytes(b"SQLite format 3\x00" + b"\x07" * 200)   # right magic, garbage after
    with pytest.raises(StvizError, match="fake.sqlite"):
        read_motion(fake)
    with pytest.raises(StvizError, match="nowhere.sqlite"):
        read_jupedsim(tmp_path / "nowhere.sqlite")


@needs_pedpy
def test_sqlite_reader_leaves_the_database_untouched(tmp_path):
    db = make_db(tmp_path / "run.sqlite")
    before = db.read_bytes()
    read_motion(db)
    assert db.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.sqlite"]


# ---------------------------------------------------------------------------
# a real JuPedSim run (skipped without jupedsim)
# ---------------------------------------------------------------------------

@needs_pedpy
def test_real_jupedsim_trajectory_file_reads_back(tmp_path):
    jps = pytest.importorskip("jupedsim")
    from shapely import Polygon

    db = tmp_path / "tiny.sqlite"
    writer = jps.SqliteTrajectoryWriter(output_file=db, every_nth_frame=10)
    sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), dt=0.01, trajectory_writer=writer,
                         geometry=Polygon([(0, 0), (12, 0), (12, 4), (0, 4)]))
    exit_ = sim.add_exit_stage([(11, 1), (11.9, 1), (11.9, 3), (11, 3)])
    journey = sim.add_journey(jps.JourneyDescription([exit_]))
    ids = [sim.add_agent(jps.CollisionFreeSpeedModelAgentParameters(
        position=pos, journey_id=journey, stage_id=exit_, desired_speed=1.2))
        for pos in [(1.0, 1.0), (1.0, 2.0), (2.0, 3.0), (2.5, 1.5)]]
    sim.iterate(300)                                          # 3 s, written at 10 fps
    writer.close()

    m = read_motion(db)
    assert m.fps == pytest.approx(10.0) and m.meta["format"] == "jupedsim"
    assert m.positions.shape == (31, 4, 2) and sorted(m.ids) == sorted(ids)
    assert m.present.all()
    rec = jps.Recording(str(db))
    for f in (0, 17, 30):
        for agent in rec.frame(f).agents:
            assert tuple(m.positions[f, m.index_of(agent.id)]) == agent.position
    rec.db.close()
    speed = np.hypot(*np.diff(m.positions, axis=0).transpose(2, 0, 1)) * m.fps
    assert 0.5 < np.median(speed[10:]) < 2.0
