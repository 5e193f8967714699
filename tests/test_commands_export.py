"""stviz.commands.export (`stviz export SCENE -o OUT`): the result in the
format of OUT's suffix reads back equal to the replay (CSV, the .vtp
vertices, the .pvd frames); --original writes the sources; options that do
not fit the output and a wrong suffix write nothing and exit 2; the helpers
renumber and resample as documented."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from conftest import SCENES  # noqa: E402
from solver.dev.synth import two_rows  # noqa: E402
from solver.io import read_motion, write_csv  # noqa: E402
from solver.scene.document import load_scene  # noqa: E402
from solver.scene.replay import run_scene  # noqa: E402
from stviz.cli import main  # noqa: E402
from stviz.commands.export import renumbered, resampled  # noqa: E402

FIG3 = str(SCENES / "fig3.toml")


@pytest.fixture(scope="module")
def replay():
    return run_scene(load_scene(SCENES / "fig3.toml"))


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stviz: error:"), err
    return err[0]


def test_csv_and_original(tmp_path, replay):
    assert main(["export", FIG3, "-o", str(tmp_path / "e.csv")]) == 0
    assert main(["export", FIG3, "-o", str(tmp_path / "o.csv"), "--original"]) == 0
    m = replay.motion
    e = read_motion(tmp_path / "e.csv", fps=m.fps)
    o = read_motion(tmp_path / "o.csv", fps=m.fps)
    assert np.allclose(e.positions, m.positions, atol=1e-6, equal_nan=True)
    raw = read_motion(SCENES / "motions" / "fig3.csv.gz", fps=m.fps)
    assert np.allclose(o.positions, raw.positions, atol=1e-6, equal_nan=True)
    assert not np.allclose(e.positions, o.positions, equal_nan=True)        # the edit shows


def test_vtp_vertices_are_the_edited_positions(tmp_path, capsys):
    from stviz.app.session import Session
    ses = Session.open(FIG3)
    out = tmp_path / "s.vtp"
    assert main(["export", FIG3, "-o", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: edited_trajectories")
    back = pv.read(out)
    k = list(back.field_data["part_names"]).index("vertices")
    v = back.extract_cells(np.nonzero(back.cell_data["part"] == k)[0])
    g = ses.graph
    xy = v.points[:, 0] + 1j * v.points[:, 1]
    order = np.lexsort((v.point_data["agent_index"], v.point_data["time_s"]))
    want = np.lexsort((g.vagent, g.times[g.vsample]))
    assert len(xy) == g.V and np.allclose(xy[order], ses.positions[want], atol=1e-5)


def test_pvd_frames_are_the_result(tmp_path, replay):
    src = tmp_path / "rows.csv"
    write_csv(two_rows(), src)
    out = tmp_path / "rows.pvd"
    assert main(["export", str(src), "--fps", "30", "-o", str(out)]) == 0
    m = read_motion(src, fps=30)
    r = pv.get_reader(out)
    assert len(r.time_values) == m.n_frames
    r.set_active_time_value(r.time_values[7])
    assert np.allclose(r.read()[0].points[:, :2], m.positions[7], atol=1e-9)


@pytest.mark.parametrize("extra, words", [
    (["-o", "{d}/x.obj"], ".obj"),
    (["-o", "{d}/x.csv", "--up-axis", "y"], "--up-axis is for USD output"),
    (["-o", "{d}/x.vtp", "--output-fps", "10"], "--output-fps resamples a motion"),
    (["-o", "{d}/x.csv", "--fps", "10"], "--fps is the frame rate of a trajectory file"),
])
def test_options_that_do_not_fit_write_nothing(tmp_path, capsys, extra, words):
    args = [a.format(d=tmp_path) for a in extra]
    assert main(["export", FIG3, *args]) == 2
    assert words in _err_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_renumbered_and_resampled(replay):
    m = replay.motion
    r = renumbered(m, 500)
    assert r.frame0 == 500 and np.array_equal(r.positions, m.positions, equal_nan=True)
    half = resampled(m, m.fps / 2)
    assert half.fps == m.fps / 2
    assert (half.n_frames - 1) / half.fps == pytest.approx((m.n_frames - 1) / m.fps, abs=1 / half.fps)
    assert np.allclose(half.positions[1], m.positions[2], atol=1e-9, equal_nan=True)
