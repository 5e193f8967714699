"""stviz.commands.apply (`stviz apply SCENE -o OUT`): the written trajectories
read back equal to the scene's replay; a wrong suffix, an output over the
source and an unresolved postprocess write nothing and exit 2 in one line
(--allow-unresolved writes it with a warning)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import SCENES
from solver.dev.synth import two_rows
from solver.io import read_motion, write_csv
from solver.scene.document import load_scene
from solver.scene.replay import run_scene
from stviz.cli import main
from stviz.commands import apply  # noqa: F401  (the module under test: run via main)
from test_view_ops import two_groups

UNRESOLVED = """
[scene]
name = "two groups"
sample_every = 1
threshold = 0.5

[[clips]]
name = "a"
source = "groups.csv"
fps = 5

[[post]]
op = "collisions"
max_iterations = 0
"""


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stviz: error:"), err
    return err[0]


def test_apply_writes_the_scenes_replay(tmp_path, capsys):
    out = tmp_path / "fig3.csv"
    assert main(["apply", str(SCENES / "fig3.toml"), "-o", str(out)]) == 0
    want = run_scene(load_scene(SCENES / "fig3.toml")).motion
    got = read_motion(out, fps=want.fps)
    assert got.positions.shape == want.positions.shape
    assert np.allclose(got.positions, want.positions, atol=1e-6, equal_nan=True)
    said = capsys.readouterr().out
    assert said.startswith(f"wrote {out}: {want.n_agents} individuals, {want.n_frames} frames at 30 fps")


def test_a_wrong_suffix_writes_nothing(tmp_path, capsys):
    for name in ("out.obj", "out.toml", "out"):
        assert main(["apply", str(SCENES / "fig3.toml"), "-o", str(tmp_path / name)]) == 2
        _err_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_a_trajectory_file_is_never_written_over(tmp_path, capsys):
    src = tmp_path / "rows.csv"
    write_csv(two_rows(), src)
    before = src.read_bytes()
    assert main(["apply", str(src), "--fps", "30", "-o", str(src)]) == 2
    assert "rows.csv" in _err_line(capsys) and src.read_bytes() == before
    out = tmp_path / "edited.csv"
    assert main(["apply", str(src), "--fps", "30", "-o", str(out)]) == 0
    assert np.allclose(read_motion(out, fps=30).positions, read_motion(src, fps=30).positions, atol=1e-6)


def test_an_unresolved_postprocess_is_refused_unless_allowed(tmp_path, capsys):
    write_csv(two_groups(), tmp_path / "groups.csv")
    (tmp_path / "s.toml").write_text(UNRESOLVED)
    out = tmp_path / "out.csv"
    assert main(["apply", str(tmp_path / "s.toml"), "-o", str(out)]) == 2
    assert "nothing written" in _err_line(capsys) and not out.exists()
    assert main(["apply", str(tmp_path / "s.toml"), "-o", str(out), "--allow-unresolved"]) == 0
    assert "written anyway" in capsys.readouterr().err and out.exists()
