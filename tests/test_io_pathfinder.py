"""solver.io.pathfinder: Pathfinder occupant CSV (unit line dropped) and JSON
read exactly, the frame rate from the time steps, a bad row or entry named."""
import json

import numpy as np
import pytest

from solver.errors import StvizError
from solver.io.pathfinder import looks_like, read_pathfinder


def test_csv_with_its_unit_line(tmp_path):
    p = tmp_path / "occ.csv"
    p.write_text("id,t,x,y\n,s,m,m\n1,0.0,0,0\n1,0.5,1,0\n1,1.0,2,0.25\n2,0.5,5,5\n2,1.0,5,6\n")
    m = read_pathfinder(p)
    assert m.ids == [1, 2] and m.fps == 2.0 and m.n_frames == 3
    want = np.array([[[0, 0], [np.nan, np.nan]], [[1, 0], [5, 5]], [[2, 0.25], [5, 6]]])
    assert np.array_equal(m.positions, want, equal_nan=True)


def test_json_occupants(tmp_path):
    p = tmp_path / "occ.json"
    doc = {"1": {"0.0": {"position": {"x": 0, "y": 0}}, "0.25": {"position": {"x": 1.5, "y": 2}}},
           "7": {"0.25": {"position": {"x": 3, "y": 3}}}}
    p.write_text(json.dumps(doc))
    m = read_pathfinder(p)
    assert m.ids == [1, 7] and m.fps == 4.0
    assert np.array_equal(m.positions[1], [[1.5, 2], [3, 3]]) and not m.present[0, 1]


@pytest.mark.parametrize("name, text, msg", [
    ("bad.csv", "id,t,x,y\n1,0,0,0\n1,0.5,zz,0\n", r"line 3: unparsable x 'zz' \(individual 1, t 0\.5\)"),
    ("bad.json", '{"1": {"0.0": {"position": {"x": 0}}}}', r"individual 1 time '0\.0': expected"),
    ("bad.json", '{"1": ', ""),
])
def test_bad_input_is_named(tmp_path, name, text, msg):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(StvizError, match=r"bad\.(csv|json)" + (": " + msg if msg else "")):
        read_pathfinder(p)


def test_looks_like():
    assert looks_like("id,t,x,y\n", "a.csv") and looks_like("", "a.JSON")
    assert not looks_like("frame,agent,x,y\n", "a.csv")
