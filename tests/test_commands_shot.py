"""stviz.commands.shot (`stviz shot SCENE -o OUT.png`): a PNG of the asked size
(with alpha when --transparent), a time outside the scene, a bad size and a
suffix other than .png write nothing and exit 2 in one line."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyvista")
from PIL import Image  # noqa: E402

from conftest import SCENES  # noqa: E402
from stviz.cli import main  # noqa: E402
from stviz.commands import shot  # noqa: E402,F401  (the module under test: run via main)

FIG3 = str(SCENES / "fig3.toml")
pytestmark = pytest.mark.usefixtures("rendering")


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stviz: error:"), err
    return err[0]


def test_a_shot_is_a_png_of_the_size_asked(tmp_path, capsys):
    out = tmp_path / "a.png"
    assert main(["shot", FIG3, "-o", str(out), "--size", "120x90", "--preset", "top"]) == 0
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (120, 90)
        px = np.asarray(im.convert("RGB"))
    assert len(np.unique(px.reshape(-1, 3), axis=0)) > 10            # something drawn
    assert capsys.readouterr().out.startswith(f"wrote {out} (120x90, top view of 5 individuals, 11 planes)")
    see = tmp_path / "t.png"
    assert main(["shot", FIG3, "-o", str(see), "--size", "64x48", "--transparent"]) == 0
    with Image.open(see) as im:
        a = np.asarray(im.convert("RGBA"))[..., 3]
    assert a.min() == 0 and a.max() == 255


@pytest.mark.parametrize("extra, words", [
    (["-o", "{d}/a.jpg"], ".jpg"),
    (["-o", "{d}/a.png", "--size", "12by9"], "--size must be WIDTHxHEIGHT"),
    (["-o", "{d}/a.png", "--size", "4x4"], "8..8192 pixels"),
    (["-o", "{d}/a.png", "--time", "999"], "outside the scene"),
    (["-o", "{d}/a.png", "--preset", "fisheye"], "invalid choice"),
])
def test_bad_arguments_write_nothing(tmp_path, capsys, extra, words):
    assert main(["shot", FIG3, *[a.format(d=tmp_path) for a in extra]]) == 2
    assert words in _err_line(capsys)
    assert list(tmp_path.iterdir()) == []
