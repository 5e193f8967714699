"""stviz.commands.movie (`stviz movie SCENE -o OUT`): a .gif of rate x duration
(+1) frames at the asked (even) size; a wrong suffix, a rate or duration out
of range and a bad mode write nothing and exit 2 in one line."""
from __future__ import annotations

import pytest

pytest.importorskip("pyvista")
from PIL import Image  # noqa: E402

from conftest import SCENES  # noqa: E402
from stviz.cli import main  # noqa: E402
from stviz.commands import movie  # noqa: E402,F401  (the module under test: run via main)

FIG3 = str(SCENES / "fig3.toml")
pytestmark = pytest.mark.usefixtures("rendering")


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stviz: error:"), err
    return err[0]


@pytest.mark.parametrize("mode", ["plan", "turn"])
def test_a_gif_has_rate_times_duration_frames_of_the_size(tmp_path, capsys, mode):
    out = tmp_path / "m.gif"
    assert main(["movie", FIG3, "-o", str(out), "--size", "65x49", "--rate", "4", "--duration", "1",
                 "--mode", mode]) == 0
    with Image.open(out) as im:
        assert im.size == (64, 48) and im.n_frames == 5
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(im.convert("RGB").tobytes())
    assert len(set(frames)) > 1                                # the picture moves
    assert capsys.readouterr().out.startswith(f"wrote {out} ({mode}, ")


def test_the_line_says_the_size_written(tmp_path, capsys):
    out = tmp_path / "m.gif"
    assert main(["movie", FIG3, "-o", str(out), "--size", "65x49", "--rate", "2", "--duration", "1"]) == 0
    with Image.open(out) as im:
        w, h = im.size
    assert f"{w}x{h} at 2 frames per second" in capsys.readouterr().out


@pytest.mark.parametrize("extra, words", [
    (["-o", "{d}/m.avi"], "a movie is"),
    (["-o", "{d}/m.gif", "--rate", "0"], "--rate must be > 0"),
    (["-o", "{d}/m.gif", "--duration", "4000"], "--duration must be"),
    (["-o", "{d}/m.gif", "--mode", "spin"], "invalid choice"),
    (["-o", "{d}/m.gif", "--size", "0x0"], "--size"),
])
def test_bad_arguments_write_nothing(tmp_path, capsys, extra, words):
    assert main(["movie", FIG3, *[a.format(d=tmp_path) for a in extra]]) == 2
    assert words in _err_line(capsys)
    assert list(tmp_path.iterdir()) == []
