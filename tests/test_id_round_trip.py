"""Every id survives write then read, byte for byte, in each text format stviz
writes (CSV, PedPy's text layout): quotes, commas, CR, LF, tabs, Unicode,
leading and trailing spaces, names that look like integers ("7", "007")."""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solver.io import read_motion, write_motion
from solver.motion import Motion

SETTINGS = settings(derandomize=True, database=None, max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])

AWKWARD = st.sampled_from(['"', ",", "\r", "\n", "\r\n", "\t", " ", "é", "\u2028", "#", ";",
                           "\x00", "\x1b", "7", "0", "+", "-", ".", "e", "\ufeff", "a"])
IDS = st.one_of(st.lists(AWKWARD, min_size=1, max_size=8).map("".join),
                st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=6),
                st.sampled_from(["7", "007", "+8", " 7", "7 ", '"', '""', "3.0", "nan"]))


def motion_of(ids, n_frames=3):
    P = np.zeros((n_frames, len(ids), 2))
    P[..., 0] = np.arange(n_frames)[:, None] * 0.5
    P[..., 1] = np.arange(len(ids))[None, :] / 3
    return Motion(P, list(ids), 10.0, 0, None, {})


@SETTINGS
@given(st.lists(IDS, min_size=1, max_size=5, unique=True), st.sampled_from([".csv", ".txt"]))
def test_string_ids_round_trip_exactly(tmp_path, ids, suffix):
    m = motion_of(ids)
    out = tmp_path / f"ids{suffix}"
    out.unlink(missing_ok=True)
    write_motion(m, out)
    back = read_motion(out, fps=10)
    assert back.ids == ids and all(type(a) is str for a in back.ids)
    assert np.array_equal(back.positions, m.positions)


@SETTINGS
@given(st.lists(st.integers(-2 ** 63 + 1, 2 ** 63 - 1), min_size=1, max_size=5, unique=True),
       st.sampled_from([".csv", ".txt"]))
def test_integer_ids_round_trip_as_integers(tmp_path, ids, suffix):
    m = motion_of(ids)
    out = tmp_path / f"ints{suffix}"
    out.unlink(missing_ok=True)
    write_motion(m, out)
    back = read_motion(out, fps=10)
    # PedPy's text layout: ids in order of first appearance by frame, then id
    assert back.ids == (ids if suffix == ".csv" else sorted(ids))
    assert all(type(a) is int for a in back.ids)
    for k, a in enumerate(ids):
        assert np.array_equal(back.positions[:, back.ids.index(a)], m.positions[:, k])


def test_the_quoted_carriage_return_of_the_issue(tmp_path):
    p = tmp_path / "cr.csv"
    p.write_bytes(b'frame,agent,x,y\r\n0,"cr\rx",0,0\r\n1,"cr\rx",1,0\r\n')
    assert read_motion(p, fps=10).ids == ["cr\rx"]
