"""solver.io.pedpy_data: PedPy TrajectoryData <-> Motion with the readers' rules
(stride, first-appearance ids, duplicates, NaN, gaps named), and PedPy's errors
and warnings as one line naming the file."""
import logging
import types
import warnings

import numpy as np
import pandas as pd
import pytest

from solver.errors import StvizError
from solver.io.pedpy_data import (MAX_ID, PedPyWarning, check_columns, integer_ids, load_with_pedpy,
                                  motion_from_columns, motion_from_trajectory_data, one_line,
                                  trajectory_data)
from solver.motion import Motion

pytest.importorskip("pedpy")


def traj(rows, fps=10.0):
    return types.SimpleNamespace(data=pd.DataFrame(rows, columns=["id", "frame", "x", "y"]),
                                 frame_rate=fps)


def test_rows_become_a_motion_with_stride_and_first_appearance_ids():
    t = traj([(9, 100, 0, 0), (4, 110, 1, 1), (9, 110, 0.5, 0), (4, 120, 2, 2), (9, 120, 1, 0)], fps=25)
    m = motion_from_trajectory_data(t, "f", "test")
    assert m.ids == [9, 4] and m.fps == 2.5 and m.frame0 == 10 and m.meta["stride"] == 10
    assert m.meta["frame_offset"] == 0 and m.meta["format"] == "test"
    assert np.array_equal(m.positions[:, 0], [[0, 0], [0.5, 0], [1, 0]])
    assert not m.present[0, 1]


def test_round_trip_through_trajectory_data():
    P = np.random.default_rng(1).standard_normal((4, 3, 2))
    P[0, 2] = np.nan
    m = Motion(P, [5, 6, 7], 8.0, frame0=3)
    back = motion_from_trajectory_data(trajectory_data(m), "mem", "pedpy")
    assert back.ids == m.ids and back.frame0 == 3 and back.fps == 8.0
    assert np.array_equal(back.positions, P, equal_nan=True)


def test_named_ids_are_numbered():
    m = Motion(np.zeros((1, 2, 2)), ["a", "b"], 10)
    assert integer_ids(m) == ([1, 2], ["a", "b"])
    assert integer_ids(Motion(np.zeros((1, 2, 2)), [7, 3], 10)) == ([7, 3], None)
    assert trajectory_data(m).data["id"].tolist() == [1, 2]


@pytest.mark.parametrize("rows, kw, msg", [
    ([(1, 0, 0, 0), (1, 0, 1, 1)], {}, "duplicate rows for individual 1 at frame 0"),
    ([(1, 0, 0, 0), (1, 1, np.nan, 1)], {}, "individual 1 frame 1: NaN position"),
    ([(1, 0.5, 0, 0)], {}, r"frame 0\.5 is not an integer \(row 1"),
    ([(1, 0, 0, 0), (1, 1, 0, 0), (1, 3, 0, 0), (2, 2, 0, 0)], {}, "individual 1"),
    ([], {}, "no trajectory rows"),
    ([(1, 0, 0, 0)], {"fps": 25}, "fps=25 given, but the file says 10"),
])
def test_bad_rows_are_named(rows, kw, msg):
    with pytest.raises(StvizError, match=r"f\.x: " + msg):
        motion_from_trajectory_data(traj(rows), "f.x", "test", **kw)


def test_a_gap_is_filled_only_when_asked():
    rows = [(1, 0, 0, 0), (1, 1, 1, 0), (1, 3, 3, 0), (2, 2, 9, 9)]
    m = motion_from_trajectory_data(traj(rows), "f", "t", interpolate=True)
    assert np.allclose(m.positions[2, 0], [2, 0]) and m.meta["interpolated"] == 1


def test_check_columns_names_the_row():
    f = np.array([0.0, 1.0])
    ids = np.array([1.0, 2.0])
    check_columns("f", f, ids, np.zeros((2, 2)))
    with pytest.raises(StvizError, match=r"f: id .* beyond .*\(row 2: id"):
        check_columns("f", f, np.array([1.0, MAX_ID * 2]), np.zeros((2, 2)))
    with pytest.raises(StvizError, match=r"f: row 1: individual 1 frame 0: position \(1000000000000, 0\) beyond"):
        check_columns("f", f, ids, np.array([[1e12, 0], [0, 0]]))


def test_load_with_pedpy_turns_errors_and_warnings_into_lines_naming_the_file(tmp_path):
    p = tmp_path / "data.txt"
    p.write_text("x")

    def fails():
        raise ValueError(f"bad value in {p}.  Please check your trajectory file.")
    with pytest.raises(StvizError, match=r"data\.txt: cannot read thing file: bad value in the file"):
        load_with_pedpy(p, "thing", fails)

    def warns():
        logging.getLogger("pedpy").warning("steps   resampled")
        return "traj"
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        assert load_with_pedpy(p, "thing", warns) == "traj"
    assert [str(x.message) for x in w if x.category is PedPyWarning] == [f"{p}: PedPy: steps resampled"]
    assert one_line(KeyError("col"), "data.txt") == "missing 'col'"
