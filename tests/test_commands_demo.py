"""stviz.commands.demo (`stviz demo -o DIR`): the edited CSV it writes is the
saved scene's result reopened; the scene holds the first plane's pins and one
drag of 3 m; the screenshot is a PNG; an output that is a file is refused
with nothing written."""
from __future__ import annotations

import numpy as np
import pytest

from solver.io import read_motion
from stviz.app.session import Session
from stviz.cli import main
from stviz.commands import demo  # noqa: F401  (the module under test: run via main)


def test_the_demo_writes_the_edit_it_says(tmp_path, capsys):
    out = tmp_path / "d"
    assert main(["demo", "-o", str(out), "--no-shot"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["edited.csv", "zara.scene.toml"]
    said = capsys.readouterr().out
    assert f"wrote {out / 'edited.csv'} and {out / 'zara.scene.toml'}" in said
    ses = Session.open(out / "zara.scene.toml")
    g = ses.graph
    first = set(int(v) for v in g.vid[0][g.vid[0] >= 0])
    assert set(ses.pinned()) == first and len(ses.dragged()) == 1
    (v,) = ses.dragged()
    assert abs(ses.positions[v] - (g.pos[v] + 3j)) < 1e-6                     # 3 m sideways
    m = ses.motion()
    got = read_motion(out / "edited.csv", fps=m.fps)
    assert np.allclose(got.positions, m.positions, atol=1e-6, equal_nan=True)
    assert f"individual {g.ids[g.vagent[v]]}" in said


def test_the_demo_shot_is_a_png(tmp_path, rendering):
    out = tmp_path / "d"
    assert main(["demo", "-o", str(out)]) == 0
    assert (out / "demo.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_output_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("mine")
    assert main(["demo", "-o", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "taken" in err[0]
    assert f.read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == ["taken"]
