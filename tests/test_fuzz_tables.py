"""Fuzzing the simulators' table readers (crowd:it, Pathfinder CSV, Viswalk,
PedPy text; solver/io/table.py): plausible files with sparse damage give a
Motion or a StvizError -- nothing else -- and the same one whether each block
is read line by line or by pandas' C parser."""
import gzip

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import solver.io.table as tablemod
from solver.errors import StvizError
from solver.io import read_motion

FUZZ = settings(derandomize=True, database=None, max_examples=250, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

NUMBERS = st.one_of(st.floats(-50, 50).map(repr), st.integers(-5, 5).map(str),
                    st.sampled_from(["nan", "-inf", "1_0", "\u0661", "0x1", "+1", "1e17", "1e-1", "",
                                     "1.5", "-0", " 2 ", "7" * 30, "1e400", '"3"', "#", "*"]))
TOKENS = st.one_of(NUMBERS, st.text(max_size=5), st.sampled_from(['"', '"a;b"', "\x1b[31m", "\x00"]))

LAYOUTS = {
    "crowdit": ("pedID,time,posX,posY,posZ\n", ",", ("id", "t", "x", "y", "z"), "run.csv"),
    "pathfinder": ("t,id,name,x,y,z\ns,,,m,m,m\n", ",", ("t", "id", "name", "x", "y", "z"), "run.csv"),
    "viswalk": ("$VISION\n* x\n$PEDESTRIAN:SIMSEC;NO;COORDCENTX;COORDCENTY\n", ";",
                ("t", "id", "x", "y"), "run.att"),
    "pedpy": ("# framerate: 10 fps\n# id frame x/m y/m z/m\n", " ", ("id", "f", "x", "y", "z"), "run.txt"),
}


def _rarely(draw, odds):
    return draw(st.sampled_from([False] * (odds - 1) + [True]))


@st.composite
def table_files(draw):
    fmt = draw(st.sampled_from(sorted(LAYOUTS)))
    header, sep, cols, name = LAYOUTS[fmt]
    ids = draw(st.lists(st.integers(1, 9), min_size=1, max_size=3, unique=True))
    step = draw(st.sampled_from([0.1, 0.04, 1.0]))
    rows = []
    for a in ids:
        lo = draw(st.integers(0, 3))
        for k in range(lo, lo + draw(st.integers(1, 6))):
            value = {"id": str(a), "t": repr(round(k * step, 6)), "f": str(k), "name": f"o{a}",
                     "x": repr(k * 0.25), "y": repr(a * 1.0), "z": "0.0"}
            rows.append((k, [value[c] for c in cols]))
    rows.sort(key=lambda r: r[0])
    lines = []
    for _, parts in rows:
        if _rarely(draw, 10):
            k = draw(st.integers(0, len(parts) - 1))
            how = draw(st.integers(0, 3))
            if how == 0:
                parts.pop(k)
            elif how == 1:
                parts.append(draw(TOKENS))
            elif how == 2:
                parts[k] = draw(TOKENS)
            else:
                lines.append(sep.join(parts))
        lines.append(sep.join(parts))
    end = draw(st.sampled_from(["\n", "\n", "\r\n", "\r"]))
    text = header.replace("\n", end) + end.join(lines) + draw(st.sampled_from(["", end, end + end]))
    data = text.encode("utf-8", "replace")
    if _rarely(draw, 8):
        data = b"\xef\xbb\xbf" + data
    if _rarely(draw, 12):
        data = data[:draw(st.integers(0, len(data)))]
    if _rarely(draw, 6):
        data, name = gzip.compress(data), name + ".gz"
    return fmt, name, data


def _outcome(path, fmt):
    try:
        m = read_motion(path, format=fmt, max_rows=1000)
    except StvizError as e:
        assert "\n" not in str(e)
        return ("error", str(e))
    assert np.isfinite(m.positions[m.present]).all()
    return ("motion", m.positions.tobytes(), m.ids, m.frame0, m.fps)


@FUZZ
@given(table_files())
def test_table_readers_fuzz_only_stviz_errors_and_both_paths_agree(tmp_path, monkeypatch, file):
    fmt, name, data = file
    p = tmp_path / name
    p.write_bytes(data)
    slow = _outcome(p, fmt)
    with monkeypatch.context() as mp:                 # every block through pandas' C parser
        mp.setattr(tablemod, "FAST_BYTES", 1)
        fast = _outcome(p, fmt)
    assert fast == slow
