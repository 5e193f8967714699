"""Every format PedPy reads, through read_motion: the hand-made fixtures
(tests/data/pedpy_formats) read back to the positions of truth.csv; errors are
one line naming the file."""
import sqlite3
import warnings

import numpy as np
import pytest

from conftest import ROOT
from solver.errors import StvizError
from solver.io import PedPyWarning, detect_format, read_motion

pytest.importorskip("pedpy")

FIXTURES = ROOT / "tests" / "data" / "pedpy_formats"      # made by make_fixtures.py there

FIXTURE_FORMATS = [("vadere_postvis.traj", "vadere"), ("viswalk.att", "viswalk"),
                   ("pathfinder.csv", "pathfinder"), ("pathfinder.json", "pathfinder"),
                   ("crowdit.csv", "crowdit"), ("pedpy.txt", "pedpy"), ("pda.h5", "pda"),
                   ("jupedsim.sqlite", "jupedsim")]


@pytest.fixture(scope="module")
def truth():
    return read_motion(FIXTURES / "truth.csv", fps=10)


@pytest.mark.parametrize("name, fmt", FIXTURE_FORMATS)
def test_each_fixture_reads_to_the_positions_of_its_truth(truth, name, fmt):
    fps = 10 if fmt == "vadere" else None                   # Vadere is event-driven
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PedPyWarning)
        warnings.simplefilter("ignore", UserWarning)          # Vadere's ResampleWarning
        m = read_motion(FIXTURES / name, fps=fps)
    assert m.meta["format"] == fmt and m.fps == 10.0 and m.frame0 == 0
    assert m.ids == truth.ids                               # order of first appearance
    assert np.array_equal(m.present, truth.present)         # 2 leaves, 3 enters
    assert np.nanmax(np.abs(m.positions - truth.positions)) < 1e-9


@pytest.mark.parametrize("name, fmt", FIXTURE_FORMATS)
def test_format_is_detected_from_content_or_suffix(name, fmt, tmp_path):
    assert detect_format(FIXTURES / name) == fmt
    if fmt in ("viswalk", "crowdit", "pda", "jupedsim", "pedpy"):     # content alone decides
        renamed = tmp_path / "data.bin"
        renamed.write_bytes((FIXTURES / name).read_bytes())
        assert detect_format(renamed) == fmt


def test_plain_csv_and_ethucy_are_still_detected_as_before(tmp_path):
    assert detect_format(FIXTURES / "truth.csv") == "csv"
    assert read_motion(FIXTURES / "truth.csv", fps=10).meta["format"] == "csv"
    eth = tmp_path / "eth.txt"                       # no '#' header: ETH/UCY, frame person x y
    eth.write_text("0 1 0.5 1.0\n10 1 0.75 1.5\n")
    assert detect_format(eth) == "ethucy" and read_motion(eth).fps == 2.5


def test_vadere_needs_the_rate_to_sample_it_at():
    with pytest.raises(StvizError, match="vadere_postvis.traj.*event-driven.*pass fps"):
        read_motion(FIXTURES / "vadere_postvis.traj")


def test_vadere_resampling_warning_names_the_file():
    from solver.io.vadere import ResampleWarning
    with pytest.warns(ResampleWarning, match="vadere_postvis.traj: sampled at 10 fps, positions "
                                             "may deviate up to 0.12 m"):
        read_motion(FIXTURES / "vadere_postvis.traj", fps=10)


@pytest.mark.parametrize("name", ["viswalk.att", "pedpy.txt", "pda.h5", "jupedsim.sqlite"])
def test_a_given_fps_must_agree_with_the_file(name):
    assert read_motion(FIXTURES / name, fps=10).fps == 10
    with pytest.raises(StvizError, match=f"{name}.*(30|differ)"):
        read_motion(FIXTURES / name, fps=30)


def crowdit(tmp_path, rows, name="run.csv"):
    p = tmp_path / name
    p.write_text("pedID,time,posX,posY\n" + "".join(f"{a},{t},{x},{y}\n" for a, t, x, y in rows))
    return p


def test_gap_is_an_error_naming_agent_and_frames_unless_interpolated(tmp_path):
    p = tmp_path / "gap.txt"
    p.write_text("# framerate: 10 fps\n# x/m\n"
                 + "".join(f"1 {f} {0.1 * f} 0.0\n" for f in range(6) if f not in (2, 3))
                 + "".join(f"2 {f} 5.0 {0.1 * f}\n" for f in range(6)))
    with pytest.raises(StvizError, match=r"gap.txt: individual 1 is missing at frames 2..3"):
        read_motion(p)
    m = read_motion(p, interpolate=True)
    assert m.meta["interpolated"] == 2
    assert np.allclose(m.positions[:, 0, 0], np.arange(6) * 0.1)


def test_gap_in_a_time_column_is_explained(tmp_path):
    """PedPy derives a time-based file's fps from the mean step: a gap skews it
    and two times round onto one frame; the error says so."""
    rows = [(1, t / 10, t * 0.1, 0.0) for t in range(6) if t not in (2, 3)]
    rows += [(2, t / 10, 5.0, t * 0.1) for t in range(6)]
    with pytest.raises(StvizError, match=r"run.csv: duplicate rows .* at 8 fps, the rounded inverse"):
        read_motion(crowdit(tmp_path, rows))


def test_frame_stride_is_divided_out(tmp_path):
    p = tmp_path / "every_other.txt"
    p.write_text("# framerate: 25 fps\n# id frame x/m y/m\n"
                 + "".join(f"{a} {f} {0.1 * f} {a}\n" for f in range(100, 120, 2) for a in (1, 2)))
    m = read_motion(p)
    assert m.meta["stride"] == 2 and m.fps == 12.5 and m.frame0 == 50
    assert m.positions.shape == (10, 2, 2) and m.present.all()


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def h5_without_trajectory(tmp_path):
    import h5py
    p = tmp_path / "empty.h5"
    with h5py.File(p, "w") as h:
        h.create_dataset("other", data=np.zeros(3))
    return p


def sqlite_without_metadata(tmp_path):
    p = tmp_path / "nometa.sqlite"
    con = sqlite3.connect(p)
    con.execute("CREATE TABLE trajectory_data (frame INTEGER, id INTEGER, pos_x REAL, pos_y REAL, "
                "ori_x REAL, ori_y REAL)")
    con.execute("INSERT INTO trajectory_data VALUES (0, 1, 0.0, 0.0, 1.0, 0.0)")
    con.commit()
    con.close()
    return p


BAD = [
    ("viswalk", lambda d: write(d, "v.att", "$VISION\n$PEDESTRIAN:NO;SIMSEC;COORDCENTX\n1;0.0;1.0\n"),
     "cannot read Viswalk file.*Missing columns: COORDCENTY"),
    ("crowdit", lambda d: write(d, "c.csv", "pedID,time,posX\n1,0.0,1.0\n"),
     "cannot read crowd:it file.*Missing columns: posY"),
    ("pathfinder", lambda d: write(d, "p.csv", "id,x,y\n1,0.0,1.0\n"), "cannot read Pathfinder CSV file.*Missing columns: t"),
    ("pathfinder", lambda d: write(d, "p.json", "{\"1\": [1, 2"), "cannot read Pathfinder JSON file"),
    ("pda", h5_without_trajectory, "does not contain a 'trajectory' dataset"),
    ("pedpy", lambda d: write(d, "t.txt", "# id frame x/m y/m\n1 0 0.0 0.0\n"), "Frame rate is needed"),
    ("pedpy", lambda d: write(d, "t.txt", "# framerate: 10\n# x/m\n1 0 zero 0.0\n"), r"line 3: unparsable x .zero."),
    ("jupedsim", sqlite_without_metadata, "cannot read JuPedSim file.*metadata"),
    ("jupedsim", lambda d: write(d, "j.sqlite", "not a database"), "not an SQLite database"),
    ("crowdit", lambda d: write(d, "c.csv", "pedID,time,posX,posY\n1,0.0,1.0,2.0\n"), "frame rate"),
]


@pytest.mark.parametrize("fmt, make, match", BAD)
def test_bad_files_are_one_line_errors_naming_the_file(tmp_path, fmt, make, match):
    p = make(tmp_path)
    with pytest.raises(StvizError, match=match) as e:
        read_motion(p, format=fmt)
    msg = str(e.value)
    assert msg.startswith(str(p)) and "\n" not in msg


def test_missing_file_is_named(tmp_path):
    with pytest.raises(StvizError, match="nowhere.traj"):
        read_motion(tmp_path / "nowhere.traj", fps=10)
